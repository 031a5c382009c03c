"""What a teacher feels (demos.teaching.FeltWrench): the observation without the sensor's per-episode bias."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import force_envs  # noqa: F401  (registers the envs)
from demos.teaching import FeltWrench, recording, teacher_env
from force_envs.ft_sensor import FTNoise

BIAS_ONLY = FTNoise(bias_std=(2.0, 2.0, 2.0, 0.1, 0.1, 0.1))  # a large bias, no noise, drift or filter


def _wrenches(env: gym.Env, steps: int = 30) -> np.ndarray:
    obs, _ = env.reset(seed=4)
    out = [np.r_[obs["wrench"], obs["wrench_world"]]]
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        out.append(np.r_[obs["wrench"], obs["wrench_world"]])
    return np.asarray(out)


def test_the_teacher_feels_the_ideal_sensors_reading_through_a_biased_one():
    kw = {"robot": "floating", "control": "kinesthetic", "control_hz": 100.0}
    ideal = _wrenches(gym.make("force_envs/Button-v0", **kw))
    biased = gym.make("force_envs/Button-v0", ft_noise=BIAS_ONLY, **kw)
    raw = _wrenches(biased)
    felt = _wrenches(FeltWrench(biased))
    assert np.abs(raw - ideal).max() > 0.5  # the bias is there in the observation
    np.testing.assert_allclose(felt, ideal, atol=1e-9)  # and gone from what the teacher feels


def test_the_ideal_sensor_is_felt_as_it_is_and_recordings_stay_raw():
    env = teacher_env("force_envs/Button-v0", None, robot="floating", control="kinesthetic", control_hz=100.0)
    assert isinstance(env, FeltWrench)
    obs, _ = env.reset(seed=0)
    raw, _ = env.env.reset(seed=0)
    assert obs is not raw and all(np.array_equal(obs[k], raw[k]) for k in ("wrench", "wrench_world"))
    seen = []
    rec = recording(env, lambda e: seen.append(e) or [True])
    assert not isinstance(rec.env, FeltWrench)  # the recorder wraps the raw env
    rec.run(rec.env)
    assert isinstance(seen[0], FeltWrench) and rec.successes == [True]
