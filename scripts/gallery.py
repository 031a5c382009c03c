"""Render one frame of each task, mid-demonstration, into one small PNG (the README's gallery).

    MUJOCO_GL=egl python scripts/gallery.py --out docs/gallery.png

Each tile is the task's default variant on the Jaco, ``--steps`` control steps into its teacher's first
demonstration (seed 0), from the env's ``front`` camera.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import gymnasium as gym
import numpy as np

import force_envs  # noqa: F401
from demos.teachers import record

os.environ.setdefault("MPLBACKEND", "Agg")

#: tile title -> (teacher task, control steps into the demonstration when the frame is taken)
TILES = {
    "Polish-v0": ("polish", 300),
    "PegInHole-v0": ("peg_in_hole", 300),
    "Button-v0": ("button", 400),
    "Door-v0 push bar": ("door_push_bar", 250),
    "Door-v0 lever handle": ("door_lever_handle", 250),
    "Iron-v0": ("iron", 600),
    "Glue-v0": ("glue", 2500),
    "BoxPick-v0": ("box_pick", 900),
}


class _Snapshot(gym.Wrapper):
    """Renders the frame after ``at`` steps of the first episode, then ends the recording run."""

    class Done(Exception):
        pass

    def __init__(self, env: gym.Env, at: int) -> None:
        super().__init__(env)
        self.at, self.steps, self.frame = at, 0, None

    def step(self, action):
        out = self.env.step(action)
        self.steps += 1
        if self.steps >= self.at or out[2] or out[3]:
            self.frame = self.env.render()
            raise _Snapshot.Done
        return out


def frame(task: str, steps: int, size: tuple[int, int]) -> np.ndarray:
    """The ``front`` camera image (H, W, 3) ``steps`` control steps into ``task``'s first demonstration."""
    run, env, _ = record(task, "jaco", 1, 0, {"render_mode": "rgb_array", "width": size[1], "height": size[0]})
    snap = _Snapshot(env, steps)
    try:
        run(snap)
    except _Snapshot.Done:
        pass
    finally:
        env.close()
    if snap.frame is None:
        raise RuntimeError(f"the {task} teacher ended before any step")
    return snap.frame


def main(argv: list[str] | None = None) -> str:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="docs/gallery.png", help="PNG to write")
    p.add_argument("--tile", type=int, nargs=2, default=(180, 240), metavar=("H", "W"), help="tile size (px)")
    args = p.parse_args(argv)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(4 * args.tile[1] / 100, 2 * (args.tile[0] + 22) / 100), dpi=100)
    for ax, (title, (task, steps)) in zip(axes.ravel(), TILES.items(), strict=True):
        ax.imshow(frame(task, steps, tuple(args.tile)))
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.subplots_adjust(left=0.005, right=0.995, bottom=0.005, top=0.93, wspace=0.02, hspace=0.15)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    print(f"wrote {out}")
    return str(out)


if __name__ == "__main__":
    main()
