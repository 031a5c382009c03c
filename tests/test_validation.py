"""Bad env keywords and reset options raise one clear error naming what is accepted (issue 16), before any work."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec

import force_envs
from demos.teachers import record
from force_envs.ft_sensor import FTNoise

#: One reset option each task accepts (for the unknown-key test: the error must name it).
ACCEPTED = {
    "Polish": "path_angle",
    "PegInHole": "hole_offset",
    "Button": "reference",
    "Door": "reference",
    "Iron": "reference",
    "Glue": "offset",
    "BoxPick": "arrangement",
}


def _make(task: str = "Polish", **kwargs) -> gym.Env:
    return gym.make(f"force_envs/{task}-v0", robot="floating", **kwargs)


@pytest.mark.parametrize("task", sorted(force_envs.TASKS))
def test_unknown_reset_option_names_the_accepted_ones(task):
    env = _make(task)
    with pytest.raises(ValueError, match=rf"unknown reset option\(s\) \['path_angel'\].*{ACCEPTED[task]}"):
        env.reset(seed=0, options={"path_angel": 30})


@pytest.mark.parametrize(
    ("task", "options"),
    [
        ("Polish", {"path_angle": float("nan")}),
        ("Polish", {"path_angle": "30"}),
        ("Glue", {"offset": (float("nan"), float("nan"))}),
        ("Glue", {"offset": (0.3, 0.0)}),
        ("PegInHole", {"hole_offset": (float("nan"), 0.0)}),
        ("PegInHole", {"hole_offset": (0.5, 0.5)}),
        ("PegInHole", {"hole_tilt": (90.0, 0.0)}),
    ],
)
def test_nan_or_out_of_range_reset_option_is_refused(task, options):
    env = _make(task)
    key = next(iter(options))
    with pytest.raises((ValueError, TypeError), match=rf"options\['{key}'\] must be"):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize("keyword", ["privileged", "randomize_joints", "protective_stop"])
def test_bool_keywords_must_be_bools(keyword):
    with pytest.raises(TypeError, match=rf"{keyword} must be True or False, got 'no'"):
        _make(**{keyword: "no"})


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"max_episode_seconds": 0}, ValueError, r"max_episode_seconds must be a finite number in \(0.0"),
        ({"max_episode_seconds": -1}, ValueError, "max_episode_seconds must be"),
        ({"max_episode_seconds": float("nan")}, ValueError, "max_episode_seconds must be"),
        ({"max_episode_seconds": 0.01}, ValueError, "shorter than one control period"),
        ({"control_hz": 0}, ValueError, "control_hz must be"),
        ({"control_hz": "20"}, TypeError, "control_hz must be"),
        ({"control_hz": 7}, ValueError, "must divide the physics rate"),
        ({"ft_noise": "x"}, ValueError, r"ft_noise: unknown F/T sensor profile 'x'; known profiles: \['ati_mini45'"),
        ({"ft_noise": 1.0}, TypeError, "ft_noise must be None, a sensor profile name .*, 'paper', an FTNoise"),
        ({"ft_noise": {"noise": 1}}, TypeError, r"unknown FTNoise field\(s\) \['noise'\]"),
        ({"ft_range": (580.0, 580.0, 0.0, 20.0, 20.0, 20.0)}, ValueError, "ft_range must be 6 positive"),
        ({"workpiece": "x"}, TypeError, "workpiece must be a force_envs.sim.heightfield.Workpiece"),
        ({"wrokpiece": "x"}, TypeError, r"unknown keyword\(s\) \['wrokpiece'\].*task keywords: \[.*'workpiece'\]"),
    ],
)
def test_bad_env_keyword_is_a_clear_error(kwargs, error, match):
    with pytest.raises(error, match=match):
        _make(**kwargs)


@pytest.mark.parametrize(
    ("task", "kwargs", "error"),
    [
        ("Glue", {"process_force": "5"}, TypeError),
        ("Glue", {"process_force": float("nan")}, ValueError),
        ("Button", {"button_offset": "x"}, TypeError),
        ("Iron", {"table_offset": True}, TypeError),
        ("PegInHole", {"clearance_scale": 0}, ValueError),
        ("BoxPick", {"box_mass": "0.2"}, TypeError),
    ],
)
def test_bad_task_keyword_names_itself(task, kwargs, error):
    with pytest.raises(error, match=f"{next(iter(kwargs))}.* must be a finite number"):
        _make(task, **kwargs)


def test_ft_noise_round_trips_through_the_env_spec():
    """A dataset's stored spec (JSON) must rebuild an env with the same sensor noise."""
    noise = FTNoise(noise_std=(0.1,) * 6, bias_std=(0.2,) * 6, lowpass_hz=20.0)
    env = _make(ft_noise=noise)
    again = gym.make(EnvSpec.from_json(env.spec.to_json()))
    assert again.unwrapped.sensor.noise == noise
    a, _ = env.reset(seed=3)
    b, _ = again.reset(seed=3)
    np.testing.assert_array_equal(a["wrench_raw"], b["wrench_raw"])


def test_teacher_refuses_env_kwargs_it_sets_itself():
    with pytest.raises(ValueError, match=r"env_kwargs must not set \['control'\]"):
        record("button", "floating", 1, 0, {"control": "impedance"})
    with pytest.raises(TypeError, match="env_kwargs must be a dict"):
        record("button", "floating", 1, 0, ["control"])
