"""``glue_execution``: seed 002 sec. 5.2 (Figs. 14-15, PCB) and sec. 5.1.3 (Figs. 8-9, L-membrane) executed from one
demonstration, with an ideal and a UR-like noisy sensor, a goal-modulation sweep and a moved PCB.

Rows (docs/design.md): ``pcb``, ``membrane`` (the workpiece where the demonstration was taught, as in the paper),
``pcb_noisy``, ``membrane_noisy`` (:data:`UR_LIKE_NOISE`), ``pcb_moved`` (the PCB moved 1 cm from where it was
taught, in evenly spread directions, clipped to the env's +-10 mm offset range; the policy sees only the moved CAD
path, never the offset). Episode ``i`` of a row uses env seed ``context.seed + i``, which also draws the Jaco's
joint armature and friction (:data:`EVALUATION_KWARGS`).

Metrics, per episode then averaged; the *true* contact quantities come from the simulator (the task's contact
sensor, its analytic surface normal and offset) in the experiment's ``on_step``, for metrics only; the policy
never sees them:

* ``impact_force_n`` / ``impact_tangential_n``: peak normal / tangential true contact force within the env's impact
  window (0.25 s) after the first contact (paper: ~9 N and ~2.5 N, Fig. 14).
* ``process_force_mean_n`` / ``process_force_std_n`` / ``process_in_band_fraction``: true normal force over the
  policy's ``process`` stage (after the ramp, before the retraction; 0 where the tip lifts off): mean, standard
  deviation and the fraction within +-1 N of the process force (paper: 5 N held after the ramp).
* ``path_error_mm``: the env's mean distance of the contact point from the glue path.
* ``normal_error_flat_deg`` / ``_edge_deg`` / ``_curved_deg``: angle between the encoded normal the policy applies
  and the true surface normal at the contact point, over the process contact steps, on the flat part (mean; paper
  Fig. 9 "~6 deg maintained along the planar quadrant"), within :data:`EDGE_ZONE` of the flat quadrant's edge
  (max; "a discontinuous jump in the error up to ~12 deg") and on the curved part beyond it (max; "a maximum angular
  error of ~16 deg"). The PCB is flat everywhere: it reports the flat part only.
* ``success_rate``: the env's ``is_success`` (path glued and retracted, coverage >= 0.9, force RMSE <= 1 N, impact
  <= 10 N, no component touched); ``execution_time_s``: episode length.

The sweep runs the PCB at :data:`SWEEP_SPEEDS` goal-modulation speeds (:data:`SWEEP_EPISODES` episodes each; the
policy's default speed is the ``pcb`` row itself) (impact force against execution time, the
trade-off of sec. 4.4.1), plotted to ``glue_modulation_sweep.png`` and stored in the ``pcb`` row as
``"modulation_sweep"``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from force_envs.ft_sensor import FTNoise
from force_envs.tasks.glue import CENTER, IMPACT_WINDOW, GlueTask
from policies.experiments import Context, Experiment, Row
from policies.protocol import rollout
from policies.tasks.glue.fit import fit
from policies.tasks.glue.policy import GluePolicy

#: A UR e-series-like wrist sensor (seed 002 Fig. 14 shows its noise "even before impact ... in free air"):
#: white noise of 1 N / 0.02 N m std per axis and a per-episode bias of 1 N / 0.02 N m std, no filtering.
UR_LIKE_NOISE = FTNoise(noise_std=(1.0,) * 3 + (0.02,) * 3, bias_std=(1.0,) * 3 + (0.02,) * 3)
#: m on either side of the membrane's flat-quadrant edge counted as the "edge" part (the estimator needs ~1 s,
#: 1-2 cm of path, to converge after the jump, Fig. 9).
EDGE_ZONE = 0.01
#: N: a touch reported with less force has no meaningful contact point (MuJoCo's centroid of a zero-force contact).
MIN_CONTACT_FORCE = 0.05
#: m the PCB is moved in ``pcb_moved``.
MOVE = 0.01
#: Seeded executions per row and per sweep speed (the issue's protocol: 10 per row), and with ``--quick``.
EPISODES, SWEEP_EPISODES, QUICK_EPISODES, QUICK_SWEEP_EPISODES = 10, 3, 2, 1
#: Every row's ``gym.make`` keywords: each seeded execution draws the Jaco's joint armature and friction (with the
#: workpiece where it was taught and an ideal sensor nothing else would differ between the seeds).
EVALUATION_KWARGS = {"randomize_joints": True}
#: Goal-modulation speeds of the sweep (m/s); the middle one is the policy's default.
SWEEP_SPEEDS = (0.002, 0.005, 0.01)
#: docs/design.md's row labels, in its order.
ROWS = ("pcb", "membrane", "pcb_noisy", "membrane_noisy", "pcb_moved")
PAPER_PCB = {"impact_force_n": 9.0, "impact_tangential_n": 2.5, "process_force_mean_n": 5.0}
PAPER_MEMBRANE = {"normal_error_flat_deg": 6.0, "normal_error_edge_deg": 12.0, "normal_error_curved_deg": 16.0}


@dataclass
class _Step:
    """What the experiment logs per control step (true quantities from the simulator, and the policy's stage)."""

    stage: str
    in_contact: bool
    force_n: float  # true normal contact force (N)
    force_t: float  # true tangential contact force (N)
    normal_error_deg: float  # encoded vs true normal at the contact point (NaN out of contact)
    part: str  # "flat" | "edge" | "curved" | "" (no contact)


def membrane_part(task: GlueTask, xy: np.ndarray) -> str:
    """Which part of the workpiece ``xy`` (m, base frame) lies over: the flat quadrant (local u > 0, v < 0), its
    edge (within :data:`EDGE_ZONE` of the quadrant's boundary, either side) or the curved rest; "flat" on the PCB."""
    if task.workpiece == "pcb":
        return "flat"
    u, v = np.asarray(xy) - np.asarray(CENTER) - task.offset
    inside = u > 0 and v < 0
    d = min(u, -v) if inside else float(np.hypot(max(-u, 0.0), max(v, 0.0)))
    return "edge" if d <= EDGE_ZONE else ("flat" if inside else "curved")


def _logger(env: gym.Env, policy: GluePolicy) -> Callable[[Any, dict], _Step]:
    task: GlueTask = env.unwrapped.task

    def on_step(obs: Any, info: dict) -> _Step:
        touching, force, centroid = task.true_contact(env.unwrapped.data)
        if not touching or float(force @ force) < MIN_CONTACT_FORCE**2:
            return _Step(policy.stage, False, 0.0, 0.0, float("nan"), "")
        n_true = task.surface_normal(centroid[:2])
        f_n = float(force @ n_true)
        f_t = float(np.linalg.norm(force - f_n * n_true))
        cos = float(np.clip(-policy.normal @ n_true, -1.0, 1.0))
        return _Step(policy.stage, True, f_n, f_t, float(np.degrees(np.arccos(cos))), membrane_part(task, centroid[:2]))

    return on_step


def episode_metrics(trace: Sequence[_Step], info: dict, dt: float, process_force: float) -> dict[str, float]:
    """One episode's row metrics (module docstring) from its step log and final ``info``."""
    contact = np.array([s.in_contact for s in trace])
    first = int(np.argmax(contact)) if contact.any() else len(trace)
    window = trace[first : first + int(round(IMPACT_WINDOW / dt)) + 1]
    process = np.array([s.force_n for s in trace if s.stage == "process"])
    out = {
        "impact_force_n": max((s.force_n for s in window), default=0.0),
        "impact_tangential_n": max((s.force_t for s in window), default=0.0),
        "process_force_mean_n": float(process.mean()) if len(process) else float("nan"),
        "process_force_std_n": float(process.std()) if len(process) else float("nan"),
        "process_in_band_fraction": float(np.mean(np.abs(process - process_force) <= 1.0)) if len(process) else 0.0,
        "path_error_mm": 1000.0 * float(info["path_error"]),
        "success_rate": float(bool(info["is_success"])),
        "execution_time_s": len(trace) * dt,
    }
    in_process = [s for s in trace if s.stage in ("ramp", "process") and s.in_contact]
    for part, reduce in (("flat", np.mean), ("edge", np.max), ("curved", np.max)):
        errors = [s.normal_error_deg for s in in_process if s.part == part]
        if errors:
            out[f"normal_error_{part}_deg"] = float(reduce(errors))
    return out


def execute(
    policy: GluePolicy,
    context: Context,
    env_kwargs: dict[str, Any],
    seeds: Sequence[int],
    offsets: Sequence[np.ndarray],
) -> list[dict[str, float]]:
    """Run ``policy`` once per (seed, workpiece offset) on Glue-v0 at its rate, with the row's ``env_kwargs`` under
    the run's condition (``context``, also the robot); per-episode metrics."""
    env = gym.make(
        "force_envs/Glue-v0",
        robot=context.robot,
        control=policy.control,
        control_hz=policy.control_hz,
        **context.variant(env_kwargs),
    )
    process_force = policy.params.process_force
    rows = []
    try:
        for seed, offset in zip(seeds, offsets, strict=True):
            episode = rollout(env, policy, seed=seed, options={"offset": tuple(offset)}, on_step=_logger(env, policy))
            rows.append(episode_metrics(episode.trace, episode.info, env.unwrapped.dt, process_force))
    finally:
        env.close()
    return rows


def mean_rows(rows: Sequence[dict[str, float]]) -> dict[str, float]:
    """Per metric, the mean over the episodes that report it."""
    keys = [k for k in rows[0]] + [k for r in rows for k in r if k not in rows[0]]
    return {k: float(np.mean([r[k] for r in rows if k in r])) for k in dict.fromkeys(keys)}


def demo_offset(policy: GluePolicy, workpiece: str) -> np.ndarray:
    """The workpiece offset (m, (2,)) the demonstration was taught at: its CAD path start against the nominal one."""
    nominal = GlueTask(workpiece).path()[0][0]
    return policy.path_start[:2] - nominal[:2]


def moved_offsets(base: np.ndarray, n: int) -> list[np.ndarray]:
    """``n`` offsets :data:`MOVE` from ``base`` in evenly spread directions, clipped to the env's +-10 mm range."""
    angles = 2.0 * np.pi * np.arange(n) / n
    return [np.clip(base + MOVE * np.array([np.cos(a), np.sin(a)]), -0.01, 0.01) for a in angles]


def _plot(path: Any, sweep: list[dict[str, float]]) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3.5))
    t = [s["execution_time_s"] for s in sweep]
    f = [s["impact_force_n"] for s in sweep]
    ax.plot(t, f, "o-")
    for s in sweep:
        ax.annotate(f"{1000 * s['modulation_speed']:.0f} mm/s", (s["execution_time_s"], s["impact_force_n"]))
    ax.axhline(9.0, ls="--", c="gray", label="seed 002 Fig. 14 impact (~9 N)")
    ax.set_xlabel("execution time (s)")
    ax.set_ylabel("impact force, normal (N)")
    ax.set_title("Goal modulation speed (PCB)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_execution(context: Context) -> list[Row]:
    """The ``glue_execution`` experiment (module docstring)."""
    episodes = QUICK_EPISODES if context.quick else EPISODES
    sweep_episodes = QUICK_SWEEP_EPISODES if context.quick else SWEEP_EPISODES
    seeds = [context.seed + i for i in range(episodes)]
    rows: list[Row] = []
    sweep: list[dict[str, float]] = []
    for workpiece in ("pcb", "membrane"):
        policy = fit({"glue": context.dataset("glue", 1, {"workpiece": workpiece})})
        home = demo_offset(policy, workpiece)
        variants = [(workpiece, False, [home] * episodes), (f"{workpiece}_noisy", True, [home] * episodes)]
        if workpiece == "pcb":
            variants.append(("pcb_moved", False, moved_offsets(home, episodes)))
        for label, noisy, offsets in variants:
            own = {"workpiece": workpiece, **EVALUATION_KWARGS}
            variant = context.variant(own, **({"ft_noise": "UR_LIKE_NOISE"} if noisy else {}))
            kwargs = {**own, **({"ft_noise": UR_LIKE_NOISE} if noisy else {})}  # the row's own sensor wins
            per_episode = execute(policy, context, kwargs, seeds, offsets)
            paper = {
                **(PAPER_PCB if label in ("pcb", "pcb_noisy") else {}),
                **(PAPER_MEMBRANE if workpiece == "membrane" else {}),
            }
            extra = (
                {"moved_mm": float(np.mean([1000 * np.linalg.norm(o - home) for o in offsets]))}
                if (label == "pcb_moved")
                else {}
            )
            rows.append(Row(label, variant, episodes, mean_rows(per_episode), paper, extra))
        if workpiece == "pcb":
            for speed in SWEEP_SPEEDS:
                if speed == policy.params.modulation_speed:  # the pcb row itself
                    sweep.append({"modulation_speed": speed, **rows[0].ours})
                    continue
                per_episode = execute(
                    policy.with_params(modulation_speed=speed),
                    context,
                    {"workpiece": "pcb", **EVALUATION_KWARGS},
                    seeds[:sweep_episodes],
                    [home] * sweep_episodes,
                )
                sweep.append({"modulation_speed": speed, **mean_rows(per_episode)})
    pcb = rows[0]
    rows[0] = Row(
        pcb.label,
        pcb.variant,
        pcb.episodes,
        pcb.ours,
        pcb.paper,
        {
            "modulation_sweep": [
                {
                    "modulation_speed_m_s": s["modulation_speed"],
                    "impact_force_n": s["impact_force_n"],
                    "execution_time_s": s["execution_time_s"],
                    "success_rate": s["success_rate"],
                }
                for s in sweep
            ]
        },
    )
    path = context.plot("glue_modulation_sweep.png")
    if path is not None:
        _plot(path, sweep)
    return sorted(rows, key=lambda row: ROWS.index(row.label))


#: Glue-v0's metrics: result key -> the env's episode metric (the card's mapping; the experiment's own
#: ``impact_force_n`` and process force come from the recorded trace, see the module docstring).
METRICS = {
    "force_rmse_n": "force_rmse",
    "path_error_m": "path_error",
    "glue_coverage_fraction": "glue_coverage",
    "env_impact_force_n": "impact_force",
}

EXECUTION = Experiment(
    name="glue_execution",
    task="glue",
    seed_paper="002",
    source="secs. 4.4, 5.1.3, 5.2; Figs. 8-9, 14-15",
    description="one-demo gluing: approach/process DMPs, goal modulation, CUSUM contact, parallel force/position PI",
    run=run_execution,
)
