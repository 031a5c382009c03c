"""One episode of a task policy as an MP4: the camera view beside the sensed force/torque trace.

Frames are rendered offscreen (``MUJOCO_GL=egl``, or ``osmesa`` in software, ~170 ms a frame) at ``fps`` and encoded
with the ffmpeg binary that the ``imageio-ffmpeg`` wheel ships (the optional ``[video]`` extra).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from policies.protocol import TaskPolicy, public_observation
from policies.tasks.card import PolicySpec


def _trace_figure(times: np.ndarray, wrench: np.ndarray, size_px: tuple[int, int]):
    """A matplotlib figure of the compensated sensor-frame wrench over the episode, with a moving cursor."""
    import matplotlib.pyplot as plt

    h, w = size_px
    fig, (ax_f, ax_t) = plt.subplots(2, 1, figsize=(w / 100, h / 100), dpi=100, sharex=True)
    for j, name in enumerate("xyz"):
        ax_f.plot(times, wrench[:, j], lw=1, label=f"F{name}")
        ax_t.plot(times, wrench[:, 3 + j], lw=1, label=f"T{name}")
    ax_f.set_ylabel("force (N)")
    ax_t.set(ylabel="torque (N m)", xlabel="time (s)")
    for ax in (ax_f, ax_t):
        ax.legend(fontsize=7, loc="upper right", ncol=3)
        ax.grid(alpha=0.3)
    cursors = [ax.axvline(0.0, color="k", lw=0.8) for ax in (ax_f, ax_t)]
    fig.suptitle("wrist F/T sensor (compensated, sensor frame)", fontsize=9)
    fig.tight_layout()
    return fig, cursors


def record_video(
    spec: PolicySpec,
    policy: TaskPolicy,
    out: str | os.PathLike[str],
    seed: int,
    robot: str = "jaco",
    env_kwargs: Mapping[str, Any] | None = None,
    fps: float = 20.0,
) -> str:
    """Run episode ``seed`` of ``policy`` (as :func:`policies.evaluation.evaluate_policy` runs episode 0) and
    write it to ``out`` (MP4) at ``fps``; returns the path written."""
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise SystemExit("--video needs the optional extra: pip install 'force_envs[video]'") from exc
    env = gym.make(spec.task_env_id, render_mode="rgb_array", **spec.gym_kwargs(robot, env_kwargs))
    every = max(1, round(spec.control_hz / fps))
    options = spec.reset_options(0) if spec.reset_options is not None else None
    obs, _ = env.reset(seed=seed, options=options)
    policy.reset(seed)
    frames, times, wrench = [env.render()], [float(obs["time"][0])], [obs["wrench"].copy()]
    frame_times, state, start, k = [times[0]], None, True, 0
    while True:
        action, state = policy.predict(public_observation(obs), state=state, episode_start=start)
        start = False
        obs, _, terminated, truncated, _ = env.step(action)
        k += 1
        times.append(float(obs["time"][0]))
        wrench.append(obs["wrench"].copy())
        if k % every == 0:
            frames.append(env.render())
            frame_times.append(times[-1])
        if terminated or truncated:
            break
    env.close()
    h, w = frames[0].shape[:2]
    fig, cursors = _trace_figure(np.asarray(times), np.asarray(wrench), (h, w))
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = imageio_ffmpeg.write_frames(str(path), (2 * w, h), fps=fps, macro_block_size=1, quality=7)
    writer.send(None)
    try:
        for frame, t in zip(frames, frame_times, strict=True):
            for c in cursors:
                c.set_xdata([t, t])
            fig.canvas.draw()
            plot = np.asarray(fig.canvas.buffer_rgba())[:h, :w, :3]
            writer.send(np.ascontiguousarray(np.concatenate([frame, plot], axis=1)))
    finally:
        writer.close()
        import matplotlib.pyplot as plt

        plt.close(fig)
    return str(path)
