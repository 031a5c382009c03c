"""Every registered task policy keeps the TaskPolicy contract: it acts in its declared mode and rate, reads no
``priv_*`` key, never sees the simulator, and survives a save/load round trip."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from observations import KeyLog

import policies
from demos.teachers import TEACHERS
from policies.experiments import cached_dataset
from policies.protocol import TaskPolicy
from policies.tasks.registry import all_policies, get_policy, policies_of, registered_tasks

STEPS = 40  # control steps per policy: enough to leave every policy's first phase


@pytest.fixture(scope="module")
def data_root(shared_datasets):
    return shared_datasets


@pytest.mark.parametrize("spec", all_policies(), ids=lambda s: s.key)
def test_registered_policy_acts_on_public_observations_only(spec, data_root, tmp_path):
    datasets = {
        d: cached_dataset(
            data_root, d, "floating", spec.quick_episodes, 0, None, True, **dict(spec.quick_teacher_options)
        )
        for d in spec.datasets
    }
    policy = spec.fit_from(datasets, seed=0)
    assert isinstance(policy, TaskPolicy)
    assert policy.control == spec.control and policy.control_hz == pytest.approx(spec.control_hz, rel=1e-9)
    # A wrapped env with privileged state on: the policy gets only the guarded public view, never the env.
    env = gym.wrappers.RecordEpisodeStatistics(
        gym.make(spec.task_env_id, privileged=True, **spec.gym_kwargs("floating"))
    )
    options = spec.reset_options(0) if spec.reset_options is not None else None
    obs, _ = env.reset(seed=3, options=options)
    assert any(k.startswith("priv_") for k in obs), "the env should expose privileged keys in this test"
    policy.reset(3)
    reloaded = policies.load(policies.save(policy, tmp_path / "policy", label=spec.key))
    reloaded.reset(3)
    state = state2 = None
    for k in range(STEPS):
        public = {key: value.copy() for key, value in obs.items() if not key.startswith("priv_")}
        guarded = KeyLog(public)
        action, state = policy.predict(guarded, state=state, episode_start=k == 0)
        action2, state2 = reloaded.predict(KeyLog(public), state=state2, episode_start=k == 0)
        asked = sorted(key for key in guarded.seen if key.startswith("priv_"))
        assert not asked, f"{spec.key} asked for {asked}"
        assert env.action_space.contains(np.asarray(action, dtype=np.float32)), f"{spec.key} step {k}"
        np.testing.assert_array_equal(action, action2)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    env.close()


def test_every_task_with_policies_is_a_teacher_task_and_names_are_unique():
    keys = [s.key for s in all_policies()]
    assert len(keys) == len(set(keys))
    for task in registered_tasks():
        specs = policies_of(task)
        assert specs, f"{task} is registered without a policy"
        assert {s.task for s in specs.values()} == {task}, f"{task} registers another task's policies"
    # Every teacher feeds a registered policy, as its task or as a dataset one reads: a task whose policies the
    # registry lost (a package or card it does not find, a key no teacher has) leaves its teacher here.
    fed = set(registered_tasks()) | {d for s in all_policies() for d in s.datasets}
    assert fed == set(TEACHERS), f"teachers no registered policy learns from: {sorted(set(TEACHERS) - fed)}"


def test_unknown_task_or_policy_is_a_clear_error():
    with pytest.raises(KeyError, match="polish"):
        get_policy("no_such_task")
    with pytest.raises(KeyError, match="registered: .*lfd"):
        get_policy("polish", "no_such_policy")


def test_table_names_rows_that_share_a_label_by_their_differing_variant():
    """A table run at two settings (peg_table2 at clearance 4 and 1) prints which row is which."""
    from policies.experiments import Experiment, Row, format_table

    exp = Experiment("t", "peg_in_hole", "000", "Table 2", "two scales", lambda context: [])
    rows = [
        Row("C", {"fit": "peg1_hole1", "clearance_scale": 4.0}, 25, {"success_rate": 0.96}, {"success_rate": 0.88}),
        Row("C", {"fit": "peg1_hole1", "clearance_scale": 1.0}, 25, {"success_rate": 1.0}, {"success_rate": 0.88}),
        Row("D", {"fit": "peg1_hole1", "clearance_scale": 4.0}, 25, {"success_rate": 0.8}, {"success_rate": 0.4}),
    ]
    lines = format_table(exp, rows).splitlines()[3:]
    assert [line.split("  ")[0].strip() for line in lines] == ["C clearance_scale=4.0", "C clearance_scale=1.0", "D"]
    assert "0.96 | 0.88" in lines[0] and "1 | 0.88" in lines[1]
