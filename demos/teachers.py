"""Which scripted-human teacher records which task, and the one interface every teacher module provides.

Each teacher module (``demos/<task>_teacher.py``) defines::

    def record(robot: str, episodes: int, seed: int, env_kwargs: dict | None = None, **options) -> Recording

(door's two mechanisms have ``record_push_bar`` and ``record_lever_handle``; :attr:`TeacherInfo.function`)

``Recording.run(recording_env)`` runs the paper's demonstration protocol for ``episodes`` demonstrations (episode
``i`` uses env seed ``seed + i`` unless the module documents otherwise), stepping ``recording_env`` (a wrapped
``Recording.env``) through each demonstration that goes into the dataset, and appends each one's success (the
task's own ``is_success`` at its end) to ``Recording.successes``. ``env_kwargs`` are extra ``gym.make`` keywords
(task variants). ``force-envs record`` writes the recording to Minari; ``force-envs bench --task`` times it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import gymnasium as gym


class Recording(NamedTuple):
    """What a teacher's ``record`` returns (see the module docstring); unpacks as ``run, env, successes``."""

    run: Callable[[gym.Env], None]
    env: gym.Env
    successes: list[bool]


@dataclass(frozen=True)
class TeacherInfo:
    """A task's teacher: its module, the Minari dataset id it records to, and the paper's number of demos."""

    module: str
    dataset_id: str
    env_id: str
    paper_episodes: int
    description: str
    function: str = "record"  # the module's record function
    env_kwargs: tuple[tuple[str, object], ...] = ()  # the variant's gym.make keywords (hashable pairs)


TEACHERS: dict[str, TeacherInfo] = {
    "polish": TeacherInfo(
        "demos.polish_teacher",
        "force_envs/polish/teacher-v0",
        "force_envs/Polish-v0",
        5,
        "seed 000 sec. 4.1 polishing: kinesthetic teaching, replay recorded (episodes = demos per path)",
    ),
    "peg_in_hole": TeacherInfo(
        "demos.peg_teacher",
        "force_envs/peg_in_hole/teacher-v0",
        "force_envs/PegInHole-v0",
        20,
        "seed 000 sec. 4.2.1 peg-in-hole: spiral search, then torque-guided insertion by a person",
    ),
    "button": TeacherInfo(
        "demos.button_teacher",
        "force_envs/button/teacher-v0",
        "force_envs/Button-v0",
        4,
        "seed 003 sec. IV-B push button: simultaneous kinesthetic pose and force demonstrations",
    ),
    "door_push_bar": TeacherInfo(
        "demos.door_teacher",
        "force_envs/door_push_bar/teacher-v0",
        "force_envs/Door-v0",
        5,
        "seed 001 sec. 3.4 push-bar door: kinesthetic positions, then haptic force input during replay",
        function="record_push_bar",
        env_kwargs=(("mechanism", "push_bar"),),
    ),
    "door_push_bar_positional": TeacherInfo(
        "demos.door_teacher",
        "force_envs/door_push_bar/positional-v0",
        "force_envs/Door-v0",
        5,
        "seed 001 sec. 3.4 push-bar door, phase 1 only: the kinesthetic positional demonstrations",
        function="record_push_bar_positional",
        env_kwargs=(("mechanism", "push_bar"),),
    ),
    "door_lever_handle": TeacherInfo(
        "demos.door_teacher",
        "force_envs/door_lever_handle/teacher-v0",
        "force_envs/Door-v0",
        10,
        "seed 003 sec. IV-A door lever handle: simultaneous kinesthetic pose and force demonstrations",
        function="record_lever_handle",
        env_kwargs=(("mechanism", "lever_handle"),),
    ),
    "iron": TeacherInfo(
        "demos.iron_teacher",
        "force_envs/iron/teacher-v0",
        "force_envs/Iron-v0",
        3,
        "seed 001 secs. 3.2-3.3 ironing: 6 kinesthetic positional demos, then force demos during replay",
    ),
    "iron_positional": TeacherInfo(
        "demos.iron_teacher",
        "force_envs/iron/positional-v0",
        "force_envs/Iron-v0",
        6,
        "seed 001 sec. 3.1 ironing, phase 1 only: the 6 kinesthetic positional demonstrations",
        function="record_positional",
    ),
    "glue": TeacherInfo(
        "demos.glue_teacher",
        "force_envs/glue/teacher-v0",
        "force_envs/Glue-v0",
        1,
        "seed 002 gluing: one kinesthetic demonstration through the adaptive admittance controller",
    ),
    "box_pick": TeacherInfo(
        "demos.box_pick_teacher",
        "force_envs/box_pick/teacher-v0",
        "force_envs/BoxPick-v0",
        2,
        "seed 004 sec. V box picking by touch: two demonstrations, gripper pedal",
    ),
}


#: ``gym.make`` keywords a teacher sets itself (the robot is its argument; the paper's protocol fixes the action
#: mode and rate; datasets hold only what a robot logs), so ``env_kwargs`` may not.
TEACHER_KEYWORDS = frozenset({"robot", "control", "control_hz", "privileged"})


def record(task: str, robot: str, episodes: int, seed: int, env_kwargs: dict | None = None, **options) -> Recording:
    """Call ``task``'s teacher (a key of :data:`TEACHERS`) with the variant's keywords merged into ``env_kwargs``.

    ``env_kwargs`` must be a dict of ``gym.make`` keywords other than :data:`TEACHER_KEYWORDS` (``ValueError``).
    """
    if task not in TEACHERS:
        raise ValueError(f"task must be one of {sorted(TEACHERS)}, got {task!r}")
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise TypeError(f"env_kwargs must be a dict of gym.make keywords, got {env_kwargs!r}")
    fixed = sorted(set(env_kwargs or {}) & TEACHER_KEYWORDS)
    if fixed:
        raise ValueError(
            f"env_kwargs must not set {fixed}: the {task} teacher sets {sorted(TEACHER_KEYWORDS)} itself "
            "(robot is record()'s own argument)"
        )
    info = TEACHERS[task]
    fn: Callable[..., Recording] = getattr(importlib.import_module(info.module), info.function)
    return fn(robot, episodes, seed, env_kwargs={**dict(info.env_kwargs), **(env_kwargs or {})}, **options)
