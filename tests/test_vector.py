"""Vector-env factories (force_envs.vector): picklable, validated, and pinning only worker processes."""

from __future__ import annotations

import multiprocessing
import os
import pickle

import pytest

import force_envs  # noqa: F401
from force_envs.vector import env_fns

ENV = "force_envs/Polish-v0"


def _affinity_of_worker(fn, queue) -> None:
    env = fn()
    queue.put((sorted(os.sched_getaffinity(0)), env.unwrapped.spec.id))
    env.close()


def test_factories_make_the_env_with_its_keywords_and_pickle():
    fns = env_fns(ENV, 2, control="delta_pose", control_hz=20.0)
    assert len(fns) == 2
    env = pickle.loads(pickle.dumps(fns[1]))()
    assert env.unwrapped.dt == pytest.approx(0.05) and env.action_space.shape == (6,)
    env.close()


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="Linux only")
def test_pinning_factories_pin_each_worker_to_one_cpu_and_never_the_main_process():
    allowed = sorted(os.sched_getaffinity(0))
    fns = env_fns(ENV, 3, pin_cpus=True)
    fns[1]().close()  # as AsyncVectorEnv builds its space-reading env in the main process
    assert sorted(os.sched_getaffinity(0)) == allowed
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    workers = [ctx.Process(target=_affinity_of_worker, args=(fn, queue)) for fn in fns]
    for w in workers:
        w.start()
    for w in workers:
        w.join(60)
    seen = sorted(queue.get(timeout=5) for _ in workers)
    expected = sorted(([allowed[i % len(allowed)]], ENV) for i in range(3))
    assert seen == expected


@pytest.mark.parametrize("num_envs", [0, -1, 1.5, True])
def test_bad_counts_and_unknown_ids_are_refused(num_envs):
    with pytest.raises(ValueError, match="num_envs"):
        env_fns(ENV, num_envs)
    with pytest.raises(Exception, match="Plish"):
        env_fns("force_envs/Plish-v0", 1)
