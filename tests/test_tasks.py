"""Checks every registered task passes: Gymnasium's env checker, seeded determinism, hidden state kept hidden.

Task-specific behaviour (teachers, variants, metrics) is tested in each task's own test file.
"""

from __future__ import annotations

import contextlib

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import force_envs
from demos.teachers import TEACHERS, record

VARIANTS = [
    ("Polish", {}),
    ("PegInHole", {}),
    ("Button", {}),
    ("Door", {"mechanism": "push_bar"}),
    ("Door", {"mechanism": "lever_handle"}),
    ("Iron", {}),
    ("Glue", {}),
    ("BoxPick", {}),
]
IDS = [f"{name}-{'-'.join(map(str, kw.values())) or 'default'}" for name, kw in VARIANTS]


def test_every_task_has_a_variant_here():
    assert {name for name, _ in VARIANTS} == set(force_envs.TASKS)


def _make(name: str, kwargs: dict, **extra) -> gym.Env:
    return gym.make(f"force_envs/{name}-v0", **kwargs, **extra)


@pytest.mark.parametrize(("name", "kwargs"), VARIANTS, ids=IDS)
def test_check_env(name, kwargs):
    check_env(_make(name, kwargs, robot="floating").unwrapped, skip_render_check=True)


@pytest.mark.parametrize(("name", "kwargs"), VARIANTS, ids=IDS)
def test_seeded_rollouts_repeat_exactly(name, kwargs):
    def rollout():
        env = _make(name, kwargs, randomize_joints=True)
        obs, _ = env.reset(seed=7)
        rng = np.random.default_rng(0)
        out = [obs]
        for _ in range(15):
            out.append(env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))[0])
        return out

    for a, b in zip(rollout(), rollout(), strict=True):
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize(("name", "kwargs"), VARIANTS, ids=IDS)
def test_hidden_state_only_with_privileged(name, kwargs):
    env = _make(name, kwargs)
    obs, _ = env.reset(seed=3)
    assert not [k for k in obs if k.startswith("priv_")]
    priv_env = _make(name, kwargs, privileged=True)
    priv, _ = priv_env.reset(seed=3)
    assert [k for k in priv if k.startswith("priv_")], "a task must expose its hidden state under priv_* keys"
    assert priv_env.observation_space.contains(priv)
    assert {k: v for k, v in priv.items() if not k.startswith("priv_")}.keys() == obs.keys()


#: ``gym.make`` keywords that change only a task's fixed hidden state (what no seed draws): the leak checks below
#: build each task with and without them.
HIDDEN_KWARGS = {
    "Button": {"button_offset": 0.01},  # the true cap height; the nominal one is public
    "PegInHole": {"clearance_scale": 1.0},  # the true clearance
    "Iron": {"table_offset": -0.05},  # the true surface height
}
#: ``reset`` options that change only hidden state (the env draws the same random numbers with them).
HIDDEN_OPTIONS = {
    "PegInHole": {"hole_offset": (0.004, -0.003), "hole_tilt": (5.0, -3.0)},  # the true hole pose
}
#: Hidden keys that never vary in a variant (documented as such): nothing to leak; checked to stay constant.
CONSTANT = {("Door", "lever_handle"): {"priv_door_angle"}}  # the lever handle has no door
#: Hidden values that a public key shows by design (each task's docstring says so): (task, hidden key) -> public keys.
SHOWN = {("Glue", "priv_workpiece_offset"): {"path_points"}}  # the public path moves with the workpiece
TEACHER_STEPS = 2000  # at most this many steps of the task's teacher (it stops once every hidden key has varied)


def _split(obs) -> tuple[dict, dict]:
    public = {k: np.array(v, dtype=float) for k, v in obs.items() if not k.startswith("priv_")}
    return public, {k: np.array(v, dtype=float) for k, v in obs.items() if k.startswith("priv_")}


class _Enough(Exception):
    """Raised by :class:`_Capture` to end the teacher's run early."""


class _Capture(gym.Wrapper):
    """Logs (public, hidden) observations of the teacher's env; the hidden ones as ``privileged=True`` shows them."""

    def __init__(self, env: gym.Env, wanted: set[str]) -> None:
        super().__init__(env)
        self.samples: list[tuple[dict, dict]] = []
        self.wanted = set(wanted)

    def _log(self, obs) -> None:
        u = self.env.unwrapped
        hidden = {k: np.array(v, dtype=float) for k, v in u.task.privileged_obs(u.step_state).items()}
        if self.samples:
            self.wanted -= {k for k, v in hidden.items() if not np.array_equal(v, self.samples[0][1][k])}
        self.samples.append((_split(obs)[0], hidden))
        if not self.wanted or len(self.samples) >= TEACHER_STEPS:
            raise _Enough

    def reset(self, **kwargs):
        obs, info = super().reset(**kwargs)
        self._log(obs)
        return obs, info

    def step(self, action):
        out = super().step(action)
        self._log(out[0])
        return out


def _teacher_key(name: str, kwargs: dict) -> str:
    return next(k for k, t in TEACHERS.items() if t.env_id == f"force_envs/{name}-v0" and dict(t.env_kwargs) == kwargs)


def _varying(samples: list[tuple[dict, dict]], key: str) -> tuple[np.ndarray, np.ndarray]:
    """``key``'s values (samples x components) and which components take more than one value."""
    values = np.stack([np.ravel(hidden[key]) for _, hidden in samples])
    return values, np.ptp(values, axis=0) > 0


@pytest.mark.parametrize(("name", "kwargs"), VARIANTS, ids=IDS)
def test_no_hidden_value_is_copied_into_the_public_observation(name, kwargs):
    """Every hidden value, whatever its size: over resets at several seeds and hidden settings and the first steps of
    the task's teacher (contact, pressing, opening: the hidden state changes), no public component equals a hidden
    component at every sample. Every hidden key must vary over the samples, so none is left unchecked."""
    samples = []
    for extra in [{}] + ([HIDDEN_KWARGS[name]] if name in HIDDEN_KWARGS else []):
        env = _make(name, kwargs, robot="floating", privileged=True, **extra)
        samples += [_split(env.reset(seed=seed)[0]) for seed in range(4)]
        env.close()
    constant = CONSTANT.get((name, kwargs.get("mechanism")), set())
    run, teacher_env, _ = record(_teacher_key(name, kwargs), "floating", 1, seed=0)
    capture = _Capture(teacher_env, {k for k in samples[0][1] if not _varying(samples, k)[1].any()} - constant)
    with contextlib.suppress(_Enough):
        run(capture)
    teacher_env.close()
    samples += capture.samples
    public = np.stack([np.concatenate([np.ravel(v) for v in pub.values()]) for pub, _ in samples])
    names = [(k, f"{k}[{i}]") for k, v in samples[0][0].items() for i in range(np.size(v))]
    for key in samples[0][1]:
        values, varies = _varying(samples, key)
        if key in constant:
            assert not varies.any(), f"{key} varies: take it out of CONSTANT"
            continue
        assert varies.any(), f"{key} never varies over the samples: add a hidden setting to HIDDEN_KWARGS"
        for j in np.flatnonzero(varies):
            same = np.isclose(public, values[:, j : j + 1], rtol=1e-9, atol=1e-12).all(axis=0)
            shown = [n for (k, n), s in zip(names, same, strict=True) if s and k not in SHOWN.get((name, key), ())]
            assert not shown, f"{key}[{j}] is visible as {shown}"


@pytest.mark.parametrize(("name", "kwargs"), VARIANTS, ids=IDS)
def test_public_observation_does_not_depend_on_hidden_settings(name, kwargs):
    """The same seed with another hidden setting (``HIDDEN_KWARGS``, ``HIDDEN_OPTIONS``): the hidden keys change,
    the public observation at reset does not, not one bit."""
    cases = [(HIDDEN_KWARGS[name], None)] if name in HIDDEN_KWARGS else []
    cases += [({}, HIDDEN_OPTIONS[name])] if name in HIDDEN_OPTIONS else []
    if not cases:
        pytest.skip(f"{name}'s hidden state is drawn with its public inputs from the seed (checked by value above)")
    base_public, base_hidden = _split(_make(name, kwargs, privileged=True).reset(seed=3)[0])
    for extra, options in cases:
        public, hidden = _split(_make(name, kwargs, privileged=True, **extra).reset(seed=3, options=options)[0])
        changed = [k for k in hidden if not np.array_equal(hidden[k], base_hidden[k])]
        assert changed, f"{extra or options} changes no hidden key"
        for k in public:
            np.testing.assert_array_equal(public[k], base_public[k], err_msg=f"{k} shows {changed} ({extra, options})")
