"""The bench's Polish workload (``force-envs bench``): a stroke in contact along the path at a given control rate."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from force_envs.control.command import ImpedanceCommand, impedance_action

#: m: how far the stroke's TCP targets lie inside the surface, along its normal (the pad presses ~11 N sliding).
PRESS_DEPTH = 0.004
#: N: the feed-forward push along the surface normal.
PUSH = 5.0
#: N/m: the stroke's translational stiffness.
STIFFNESS = 1500.0


def stroke(robot: str, control_hz: float, steps: int) -> tuple[gym.Env, list[np.ndarray]]:
    """Polish-v0 in impedance mode at ``control_hz``, settled one second into contact at the start of the path at
    0 deg, and the ``steps`` impedance actions that slide the pad along that path (targets :data:`PRESS_DEPTH` into
    the surface plus a :data:`PUSH` along its normal)."""
    env = gym.make(
        "force_envs/Polish-v0", robot=robot, control="impedance", control_hz=control_hz, max_episode_seconds=1e6
    )
    obs, _ = env.reset(seed=0, options={"path_angle": 0.0})
    task = env.unwrapped.task
    pts, normals = task.path(0.0, n=steps)
    up = np.array([0.0, 0.0, 1.0])
    # sphere pad: the TCP p + r (n - z) puts the pad's surface point at p
    actions = [
        impedance_action(
            ImpedanceCommand(
                pos=p + task.pad_radius * (n - up) - PRESS_DEPTH * n,
                quat=obs["tcp_quat"],
                stiffness_pos=[STIFFNESS] * 3,
                wrench=np.r_[-PUSH * n, 0, 0, 0],
            )
        )
        for p, n in zip(pts, normals, strict=True)
    ]
    for _ in range(int(control_hz)):  # one second to settle into contact at the path start
        env.step(actions[0])
    return env, actions
