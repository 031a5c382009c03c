"""The interface every teacher module provides, and the pieces its ``record`` functions are built from.

A teacher module ``demos/<name>_teacher.py`` declares :data:`demos.teachers.TEACHERS`'s entries itself::

    ORDER = 7  # where its entries come in demos.teachers.TEACHERS: the next number when a task is added
    TEACHERS = (TeacherInfo("my_task", "force_envs/my_task/teacher-v0", "force_envs/MyTask-v0", 5, "seed ..."),)

and, for each entry, a function (:attr:`TeacherInfo.function`, ``record`` unless it names another)::

    def record(robot: str, episodes: int, seed: int, env_kwargs: dict | None = None, **options) -> Recording

``Recording.run(recording_env)`` runs the paper's demonstration protocol for ``episodes`` demonstrations (episode
``i`` uses env seed ``seed + i`` unless the module documents otherwise), stepping ``recording_env`` (a wrapped
``Recording.env``) through each demonstration that goes into the dataset, and appends each one's success (the
task's own ``is_success`` at its end) to ``Recording.successes``. ``env_kwargs`` are extra ``gym.make`` keywords
(task variants). ``force-envs record`` writes the recording to Minari; ``force-envs bench --task`` times it.

A ``record`` function checks its counts (:func:`at_least`), makes its envs (:func:`teacher_env`) and returns
:func:`recording` of the env it records, with a generator of the demonstrations' successes (:func:`succeeded`).

What the teacher feels (docs/design.md, "Sensing and randomisation"): teachers feel force only through the F/T
observation, and that observation is zeroed before each demonstration, as a teaching setup zeroes its wrist sensor
in free space first (:class:`FeltWrench`, on every env :func:`teacher_env` makes and on the env :func:`recording`
hands the demonstrations). Without it a teacher on a biased sensor (``ft_noise="paper"``) pushed with the wrong force
from the first step: the Polish worker's force in band fell from 0.95 to 0.35 on 6 episodes. The zeroing is a
perfect one (it removes the episode's bias, :attr:`force_envs.ft_sensor.FTSensor.bias`, read from the env): the
sensor's noise, drift and filter reach the teacher as they are. With the ideal sensor nothing changes (the bias is
zero). Only the teacher's view is zeroed: the datasets hold the raw readings, as the papers' logs did, and the
policies tare their own sensor (:mod:`policies.models.tare`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from force_envs.sim.rotations import quat_to_mat

#: ``gym.make`` keywords a teacher sets itself (the robot is its argument; the paper's protocol fixes the action
#: mode and rate; datasets hold only what a robot logs), so ``env_kwargs`` may not.
TEACHER_KEYWORDS = frozenset({"robot", "control", "control_hz", "privileged"})


class Recording(NamedTuple):
    """What a teacher's ``record`` returns (see the module docstring); unpacks as ``run, env, successes``."""

    run: Callable[[gym.Env], None]
    env: gym.Env
    successes: list[bool]


@dataclass(frozen=True)
class TeacherInfo:
    """A task's teacher: its key, the Minari dataset id it records to, and the paper's number of demos.

    ``module`` is left out where a teacher module declares its entries: :data:`demos.teachers.TEACHERS` fills in the
    declaring module.
    """

    key: str
    dataset_id: str
    env_id: str
    paper_episodes: int
    description: str
    function: str = "record"  # the module's record function
    env_kwargs: tuple[tuple[str, object], ...] = ()  # the variant's gym.make keywords (hashable pairs)
    module: str = ""  # the declaring module (demos.teachers.TEACHERS sets it)


def at_least(minimum: int, **counts: int) -> None:
    """``ValueError`` naming the first of ``counts`` (name=value) below ``minimum``."""
    for name, value in counts.items():
        if value < minimum:
            raise ValueError(f"{name} must be >= {minimum}, got {value}")


def check_env_kwargs(env_kwargs: Mapping[str, Any] | None, teacher: str) -> None:
    """``ValueError`` when ``env_kwargs`` sets one of :data:`TEACHER_KEYWORDS` (``teacher`` names who sets them)."""
    fixed = sorted(set(env_kwargs or {}) & TEACHER_KEYWORDS)
    if fixed:
        raise ValueError(
            f"env_kwargs must not set {fixed}: the {teacher} teacher sets {sorted(TEACHER_KEYWORDS)} itself "
            "(robot is record()'s own argument)"
        )


class FeltWrench(gym.Wrapper):
    """The teacher's view of an env: ``wrench`` (sensor frame) and ``wrench_world`` (base frame) without the
    sensor's per-episode bias (module docstring, "What the teacher feels"). The compensated sensor-frame reading
    carries the raw bias ``b`` as ``-b``, the base-frame one as ``-R(tcp_quat) b`` per three axes (the sensor shares
    the TCP's orientation). The env underneath, and so a recorder between the two, sees the raw readings."""

    def reset(self, **kwargs: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._bias = self.env.unwrapped.sensor.bias
        return self._felt(obs), info

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._felt(obs), reward, terminated, truncated, info

    def _felt(self, obs: dict[str, Any]) -> dict[str, Any]:
        if not self._bias.any():  # the ideal sensor: the observation itself, bit for bit
            return obs
        rot = quat_to_mat(obs["tcp_quat"])
        world = np.r_[rot @ self._bias[:3], rot @ self._bias[3:]]
        return {**obs, "wrench": obs["wrench"] + self._bias, "wrench_world": obs["wrench_world"] + world}


def teacher_env(env_id: str, env_kwargs: Mapping[str, Any] | None, **keywords: Any) -> gym.Env:
    """``gym.make(env_id)`` with the teacher's ``keywords`` (in their order; ``control``, ``robot``, ``control_hz``
    and the defaults of its variant keywords), then ``env_kwargs``, which override those defaults but may not set
    :data:`TEACHER_KEYWORDS` (:func:`check_env_kwargs`), seen through :class:`FeltWrench`."""
    check_env_kwargs(env_kwargs, env_id)
    return FeltWrench(gym.make(env_id, **{**keywords, **(env_kwargs or {})}))


def succeeded(info: Mapping[str, Any]) -> bool:
    """The task's own verdict on a demonstration: ``is_success`` in its last ``info``."""
    return bool(info.get("is_success", False))


def recording(env: gym.Env, demonstrations: Callable[[gym.Env], Iterable[bool]]) -> Recording:
    """The :class:`Recording` of ``env`` (a :func:`teacher_env`; the recording gets the raw env beneath its
    :class:`FeltWrench`): its ``run(recording_env)`` iterates ``demonstrations(FeltWrench(recording_env))`` (each
    item: one recorded demonstration's success) and appends each success as it comes."""
    successes: list[bool] = []

    def run(recording_env: gym.Env) -> None:
        for success in demonstrations(FeltWrench(recording_env)):
            successes.append(bool(success))

    return Recording(run, env.env if isinstance(env, FeltWrench) else env, successes)
