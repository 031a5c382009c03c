"""Named F/T sensor profiles (issue 24): a held-still sensor measures each profile's noise, bias, drift, bandwidth,
output step and range; ``ft_noise="paper"`` resolves per task; the scale, the replay, the spec and Minari round
trips, and clear errors on bad input.

The held-still sensor is an :class:`FTSensor` on a static model (the floating robot's Polish scene at rest, never
stepped), so the true wrench is exactly constant and every change of the reading is the sensor model's. Each
statistical check isolates one term (the others set to zero) and states its tolerance next to the sample size.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec

import force_envs
from demos.recorder import recorded_keywords, write_dataset
from force_envs.env import ForceEnv
from force_envs.ft_sensor import FTNoise, FTSensor
from force_envs.sensor_profiles import PROFILES, SensorProfile, profile
from force_envs.tasks.polish import PolishTask

#: Every maker's profile (the ideal one has nothing to measure).
NAMES = sorted(n for n in PROFILES if n != "ideal")
#: Profiles with an output step.
QUANTISED = [n for n in NAMES if any(PROFILES[n].noise.resolution)]
#: The paper sensor of each env (docs/design.md, "Sensing and randomisation"; seed 004's is its JR3, sec. V).
PAPER = {
    "Polish": "optoforce_hex70",
    "PegInHole": "optoforce_hex70",
    "Iron": "ati_mini45",
    "Door": "ati_mini45",
    "Button": "ati_mini45",
    "Glue": "ur10e",
    "BoxPick": "jr3_85m35a3",
}
OFF = (0.0,) * 6


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return gym.make("force_envs/Polish-v0", robot="floating").unwrapped.model


def _still(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return data


def _only(p: SensorProfile, *terms: str) -> FTNoise:
    """``p``'s imperfections with every term but ``terms`` (of noise_std, bias_std, drift_std, resolution) off; the
    filter is kept."""
    off = {t: OFF for t in ("noise_std", "bias_std", "drift_std", "resolution") if t not in terms}
    return dataclasses.replace(p.noise, **off)


def _readings(model, noise: FTNoise, n: int, dt: float, seed: int = 0) -> np.ndarray:
    """(n + 1, 6) raw readings of a held-still sensor: at its reset, then one per sample of period ``dt`` (s)."""
    data = _still(model)
    sensor = FTSensor(model, data, noise, dt)
    rng = np.random.default_rng(seed)
    sensor.reset(data, rng)
    out = np.empty((n + 1, 6))
    out[0] = sensor.raw
    for k in range(1, n + 1):
        sensor.update(data, rng)
        out[k] = sensor.raw
    return out


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dt", [0.008, 0.004])
def test_noise_std_and_bandwidth_match_the_profile_at_any_rate(model, name, dt):
    """Output noise std = ``noise_std`` at 125 and 250 Hz (6 %: 12000 samples, at least 2900 effective ones behind
    the slowest filter, a 1.3 % standard error), and the filtered noise's lag-1 autocorrelation is 1 - a,
    a = 1 - exp(-2 pi f_c dt) (+-0.04, 4 standard errors; unfiltered: 0)."""
    p = PROFILES[name]
    x = _readings(model, _only(p, "noise_std"), 12000, dt)[200:]  # past the filter's noise-free start
    x = x - x.mean(axis=0)
    np.testing.assert_allclose(x.std(axis=0), p.noise.noise_std, rtol=0.06)
    a = 1.0 - np.exp(-2 * np.pi * p.noise.lowpass_hz * dt) if p.noise.lowpass_hz else 1.0
    rho = (x[1:] * x[:-1]).mean(axis=0) / x.var(axis=0)
    np.testing.assert_allclose(rho, 1.0 - a, atol=0.04)


@pytest.mark.parametrize("name", NAMES)
def test_step_response_is_the_first_order_filter(model, name):
    """A step of the true wrench reaches 1 - exp(-2 pi f_c t) of its height after t (closed form); unfiltered
    profiles pass it in one sample."""
    p, dt = PROFILES[name], 0.002
    data = _still(model)
    sensor = FTSensor(model, data, _only(p), dt)
    sensor.reset(data, np.random.default_rng(0))
    before = sensor.raw.copy()
    data.sensordata[sensor._adr] += (5.0, -5.0, 5.0, 0.5, -0.5, 0.5)
    after = data.sensordata[sensor._adr].copy()
    fc = p.noise.lowpass_hz
    for k in range(1, 40):
        sensor.update(data, None)
        left = np.exp(-2 * np.pi * fc * k * dt) if fc else 0.0
        np.testing.assert_allclose(sensor.raw, after + left * (before - after), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_bias_spreads_across_episodes_and_holds_within_one(model, name):
    """The reading's offset at reset has ``bias_std`` across 500 seeds (15 %: 4.7 standard errors); it stays put
    within the episode."""
    p = PROFILES[name]
    data = _still(model)
    sensor = FTSensor(model, data, _only(p, "bias_std"), 0.01)
    true = data.sensordata[sensor._adr].copy()
    offsets = []
    for seed in range(500):
        rng = np.random.default_rng(seed)
        sensor.reset(data, rng)
        offsets.append(sensor.raw - true)
    np.testing.assert_allclose(np.std(offsets, axis=0), p.noise.bias_std, rtol=0.15)
    held = sensor.raw.copy()
    for _ in range(10):
        sensor.update(data, rng)
    np.testing.assert_array_equal(sensor.raw, held)


@pytest.mark.parametrize("name", NAMES)
def test_drift_is_a_random_walk_at_the_profile_rate(model, name):
    """Drift alone: increments over 1 s have std ``drift_std`` (15 %, 500 windows: 5 standard errors) and over 10 s
    ``drift_std * sqrt(10)`` (35 %, 50 windows): a random walk, not white noise."""
    p, dt = PROFILES[name], 0.05
    x = _readings(model, _only(p, "drift_std"), 10000, dt)
    for seconds, rtol in ((1, 0.15), (10, 0.35)):
        windows = x[:: int(round(seconds / dt))]
        np.testing.assert_allclose(
            np.diff(windows, axis=0).std(axis=0), np.multiply(p.noise.drift_std, seconds**0.5), rtol=rtol
        )


def test_drift_steps_are_the_rngs_draws(model):
    """Unfiltered drift only: each sample's change is exactly the next N(0, drift_std^2 dt) draw of the env's RNG
    (closed form: nothing else draws)."""
    noise = FTNoise(drift_std=(0.1, 0.2, 0.3, 0.01, 0.02, 0.03))
    dt, n = 0.01, 50
    x = _readings(model, noise, n, dt, seed=4)
    steps = np.random.default_rng(4).normal(0.0, np.multiply(noise.drift_std, dt**0.5), size=(n, 6))
    np.testing.assert_allclose(np.diff(x, axis=0), steps, atol=1e-12)


@pytest.mark.parametrize("name", QUANTISED)
def test_readings_come_in_the_profiles_steps(model, name):
    """Every raw channel with a step is a whole number of steps; the noise dithers across them, so the reading moves
    and its std is sqrt(noise_std^2 + step^2 / 12) (Sheppard, 5 %)."""
    p = PROFILES[name]
    step = np.asarray(p.noise.resolution)
    on = step > 0
    counts = _readings(model, p.noise, 3000, 0.01)[:, on] / step[on]
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
    x = _readings(model, _only(p, "noise_std", "resolution"), 6000, 0.01)[200:]
    assert (np.ptp(x, axis=0) >= step).all()
    np.testing.assert_allclose(x.std(axis=0), np.sqrt(np.square(p.noise.noise_std) + step**2 / 12), rtol=0.05)


@pytest.mark.parametrize("name", NAMES)
def test_reading_saturates_at_the_profiles_range(model, name):
    p = PROFILES[name]
    data = _still(model)
    sensor = FTSensor(model, data, _only(p, "resolution"), 0.01, p.wrench_range)
    rng = np.random.default_rng(0)
    for sign in (1.0, -1.0):
        data.sensordata[sensor._adr] = sign * 2.0 * np.asarray(p.wrench_range)
        sensor.reset(data, rng)
        sensor.update(data, rng)
        assert sensor.saturated
        np.testing.assert_allclose(sensor.raw, sign * np.asarray(p.wrench_range), rtol=1e-12)
    data.sensordata[sensor._adr] = 0.5 * np.asarray(p.wrench_range)
    sensor.update(data, rng)
    assert not sensor.saturated


@pytest.mark.parametrize("name", NAMES)
def test_reset_seed_replays_bit_for_bit_with_a_profile(name):
    env = gym.make("force_envs/Polish-v0", robot="floating", ft_noise=name)
    assert env.unwrapped.sensor.noise == PROFILES[name].noise
    assert env.unwrapped.sensor._range.tolist() == list(PROFILES[name].wrench_range)
    action = np.zeros(env.action_space.shape, dtype=np.float32)

    def rollout(seed: int) -> list[np.ndarray]:
        obs, _ = env.reset(seed=seed)
        return [obs["wrench_raw"]] + [env.step(action)[0]["wrench_raw"] for _ in range(15)]

    a, b, c = rollout(5), rollout(5), rollout(6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[-1], c[-1])


def test_the_ideal_sensor_draws_nothing(model):
    """An ideal sensor leaves the RNG stream as it found it (so a default env's draws are unchanged)."""
    data = _still(model)
    sensor = FTSensor(model, data, FTNoise(), 0.01)
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    sensor.reset(data, rng)
    for _ in range(5):
        sensor.update(data, rng)
    assert rng.bit_generator.state == state


@pytest.mark.parametrize("task", sorted(force_envs.TASKS))
def test_paper_resolves_to_each_tasks_own_sensor(task):
    assert force_envs.task_class(task).paper_sensor == PAPER[task]
    sensor = gym.make(f"force_envs/{task}-v0", robot="floating", ft_noise="paper").unwrapped.sensor
    expected = PROFILES[PAPER[task]]
    assert sensor.noise == expected.noise
    assert sensor._range.tolist() == list(expected.wrench_range)


def test_scale_multiplies_noise_bias_and_drift_only():
    base = PROFILES["ati_mini45"]
    env = gym.make(
        "force_envs/Door-v0", robot="floating", mechanism="lever_handle", ft_noise="paper", ft_noise_scale=2.0
    )
    noise = env.unwrapped.sensor.noise
    for name in ("noise_std", "bias_std", "drift_std"):
        np.testing.assert_array_equal(getattr(noise, name), 2.0 * np.asarray(getattr(base.noise, name)))
    assert (noise.lowpass_hz, noise.resolution) == (base.noise.lowpass_hz, base.noise.resolution)
    assert env.unwrapped.sensor._range.tolist() == list(base.wrench_range)
    assert base.noise.scaled(1.0) is base.noise
    assert not any(base.noise.scaled(0.0).noise_std)


def test_explicit_range_wins_over_the_profiles():
    env = gym.make("force_envs/Glue-v0", robot="floating", ft_noise="paper", ft_range=(50.0,) * 3 + (5.0,) * 3)
    assert env.unwrapped.sensor._range.tolist() == [50.0] * 3 + [5.0] * 3
    assert np.isinf(
        gym.make("force_envs/Glue-v0", robot="floating", ft_noise="ur10e", ft_range=None).unwrapped.sensor._range
    ).all()


@pytest.mark.parametrize(
    "ft_noise",
    ["paper", "jr3_85m35a3", FTNoise(noise_std=(0.1,) * 6, drift_std=(0.01,) * 6, resolution=(0.05,) * 6)],
)
def test_spec_json_round_trip_keeps_the_sensor(ft_noise):
    env = gym.make("force_envs/BoxPick-v0", robot="floating", ft_noise=ft_noise, ft_noise_scale=1.5)
    again = gym.make(EnvSpec.from_json(env.spec.to_json()))
    assert again.unwrapped.sensor.noise == env.unwrapped.sensor.noise
    assert again.unwrapped.sensor._range.tolist() == env.unwrapped.sensor._range.tolist()
    a, _ = env.reset(seed=2)
    b, _ = again.reset(seed=2)
    np.testing.assert_array_equal(a["wrench_raw"], b["wrench_raw"])


def test_minari_round_trip_rebuilds_the_profiled_env(tmp_path):
    env = gym.make(
        "force_envs/Polish-v0", robot="floating", ft_noise="paper", ft_noise_scale=2.0, max_episode_seconds=0.2
    )

    def run(wrapped: gym.Env) -> None:
        wrapped.reset(seed=0)
        for _ in range(4):
            wrapped.step(np.zeros(wrapped.action_space.shape, dtype=np.float32))

    ds = write_dataset(env, run, "force_envs/polish/profile-v0", tmp_path, description="test")
    kwargs = recorded_keywords(ds)
    assert (kwargs["ft_noise"], kwargs["ft_noise_scale"], kwargs["ft_range"]) == ("paper", 2.0, "profile")
    again = ds.recover_environment()
    assert again.unwrapped.sensor.noise == env.unwrapped.sensor.noise
    first = next(iter(ds.iterate_episodes()))
    obs, _ = again.reset(seed=0)
    np.testing.assert_array_equal(obs["wrench_raw"], first.observations["wrench_raw"][0])


def test_unknown_profile_names_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown F/T sensor profile 'ati_mini54'; known profiles: \['ati_mini45'"):
        profile("ati_mini54")
    with pytest.raises(ValueError, match=r"ft_noise: unknown F/T sensor profile 'optoforce'.*'ur10e'\], or 'paper'"):
        gym.make("force_envs/Polish-v0", robot="floating", ft_noise="optoforce")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"ft_noise_scale": -1.0}, ValueError, r"ft_noise_scale must be a finite number in \[0.0, inf\]"),
        ({"ft_noise_scale": float("nan")}, ValueError, "ft_noise_scale must be a finite number"),
        ({"ft_noise_scale": "2"}, TypeError, "ft_noise_scale must be a finite number"),
        ({"ft_noise_scale": True}, TypeError, "ft_noise_scale must be a finite number"),
        ({"ft_noise": 3}, TypeError, "ft_noise must be None, a sensor profile name"),
        ({"ft_range": "mini45"}, ValueError, "ft_range must be 6 positive limits .* 'profile'"),
        ({"ft_noise": {"drift_std": [float("nan")] * 6}}, ValueError, "FTNoise.drift_std must be 6 finite"),
        ({"ft_noise": {"resolution": [-0.1] * 6}}, ValueError, "FTNoise.resolution must be 6 finite numbers >= 0"),
        ({"ft_noise": {"lowpass_hz": float("nan")}}, ValueError, r"FTNoise.lowpass_hz \(or None\) must be"),
        ({"ft_noise": {"lowpass_hz": "15"}}, TypeError, r"FTNoise.lowpass_hz \(or None\) must be"),
    ],
)
def test_bad_sensor_keyword_is_a_clear_error(kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make("force_envs/Polish-v0", robot="floating", **kwargs)


def test_paper_is_refused_for_a_task_without_a_paper_sensor():
    task = PolishTask()
    task.paper_sensor = None
    with pytest.raises(ValueError, match=r"ft_noise='paper': PolishTask names no paper sensor"):
        ForceEnv(task, robot="floating", ft_noise="paper")
