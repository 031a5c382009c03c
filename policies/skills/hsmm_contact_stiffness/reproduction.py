"""Seed 003 Tables I-II and Figs. 4-8: evaluate a skill policy against its demonstrations, and plot a reproduction.

The RMSE of position (m), orientation (deg) and force (N) is the env's own (:mod:`force_envs.reference`): the
reproduction against the *non-aligned* demonstrations, by time from the episode start, averaged over the
demonstrations (seed 003 sec. IV-A). The env computes it from the public TCP pose and F/T force it logs each step;
the experiment hands it the training demonstrations through ``env.reset(options={"reference": ...})``.

For the figures, :class:`PolicyTrace` wraps a policy and keeps what it commanded (pose, stiffness, desired force,
belief) beside what it observed, per episode: no privileged data is plotted.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from demos.teachers import TEACHERS
from force_envs.reference import DemoReference, reference_from_episodes
from policies.evaluation import evaluate_policy
from policies.experiments import Context
from policies.models import quaternion
from policies.protocol import Observation
from policies.rl.resample import agent_stride
from policies.skills.hsmm_contact_stiffness.policy import HSMMSkillPolicy, SkillState
from policies.tasks.card import PolicySpec

#: Tables I-II's metrics: the docs/design.md result key -> the env's episode metric (Button's and the lever-handle
#: Door's cards report these).
TABLE_METRICS = {"rmse_force_n": "force_rmse_demo", "rmse_pos_m": "pos_rmse", "rmse_rot_deg": "rot_rmse_deg"}


class PolicyTrace:
    """A :class:`HSMMSkillPolicy` that also records, per episode, each observation's public pose and force and the
    :class:`SkillState` it answered with (``episodes[i]`` a dict of ``(T, ...)`` arrays)."""

    def __init__(self, policy: HSMMSkillPolicy) -> None:
        self.policy = policy
        self.control, self.control_hz = policy.control, policy.control_hz
        self.episodes: list[dict[str, list[np.ndarray]]] = []

    def reset(self, seed: int | None = None) -> None:
        self.policy.reset(seed)
        self.episodes.append(
            {k: [] for k in ("pos", "quat", "force", "cmd_pos", "cmd_quat", "stiffness", "cmd_force", "belief")}
        )

    def predict(
        self, observation: Observation, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, SkillState]:
        action, new = self.policy.predict(observation, state, episode_start, deterministic)
        log = self.episodes[-1]
        for key, value in (
            ("pos", observation["tcp_pos"]),
            ("quat", observation["tcp_quat"]),
            ("force", observation["wrench_world"][:3]),
            ("cmd_pos", new.pos),
            ("cmd_quat", new.quat),
            ("stiffness", new.stiffness),
            ("cmd_force", new.force),
            ("belief", new.belief),
        ):
            log[key].append(np.array(value, dtype=float))
        return action, new

    def to_arrays(self) -> dict[str, np.ndarray]:
        return self.policy.to_arrays()

    def arrays(self, episode: int = 0) -> dict[str, np.ndarray]:
        """Episode ``episode``'s trace as stacked arrays."""
        return {k: np.asarray(v) for k, v in self.episodes[episode].items()}


def table_row(
    spec: PolicySpec, policy: HSMMSkillPolicy, reference: DemoReference, episodes: int, context: Context, seed: int
) -> tuple[dict[str, float], PolicyTrace]:
    """``{rmse_pos_m, rmse_rot_deg, rmse_force_n, success_rate}`` of ``episodes`` seeded reproductions (env seeds
    ``seed + i``, under the run's condition) measured against ``reference``, and the trace of every episode."""
    traced = PolicyTrace(policy)
    evaluated = dataclasses.replace(spec, reset_options=lambda i: {"reference": reference})
    ev, _ = evaluate_policy(
        evaluated, traced, episodes, seed=seed, robot=context.robot, env_kwargs=context.variant(), quiet=context.quiet
    )
    ours = {key: float(ev.metrics[source]) for key, source in TABLE_METRICS.items()}
    ours["success_rate"] = ev.success_rate
    return ours, traced


def variant(spec: PolicySpec) -> dict[str, Any]:
    """The ``gym.make`` keywords of ``spec``'s evaluation env beyond robot and control (the result's ``variant``)."""
    return {**dict(TEACHERS[spec.task].env_kwargs), **dict(spec.env_kwargs)}


def reference_of(dataset: Any) -> DemoReference:
    """The demonstrations of a Minari dataset as the env's RMSE reference."""
    return reference_from_episodes(dataset.iterate_episodes())


def demo_reference(dataset: Any, control_hz: float) -> dict[str, Any]:
    """Seed 003 Tables I-II's reference (the demos) sampled at ``control_hz``, as the ``reference`` reset option
    of Button-v0 and Door-v0 (an RL agent acting at ``control_hz`` is measured against the same demonstrations).

    A reference row ``k`` is the state after control step ``k + 1`` (:mod:`force_envs.reference`); at ``r`` demo
    steps per control step that is demo row ``(k + 1) r - 1``.
    """
    full = reference_of(dataset)
    r = agent_stride(1.0 / dataset.recover_environment().unwrapped.dt, control_hz)
    pick = lambda arrays: tuple(a[r - 1 :: r] for a in arrays)  # noqa: E731
    return {"reference": DemoReference(pick(full.pos), pick(full.quat), pick(full.force))}


def tool_frame(quat: np.ndarray, world: np.ndarray) -> np.ndarray:
    """Vectors ``world (T, 3)`` in the tool frames ``quat (T, 4)`` (w-first): ``R^T v``."""
    return np.einsum("tji,tj->ti", quaternion.to_matrix(np.asarray(quat)), np.asarray(world))


def _demo_time(n: int, dt: float) -> np.ndarray:
    return (np.arange(n) + 1) * dt


def plot_reproduction(
    path: Path, trace: dict[str, np.ndarray], reference: DemoReference, dt: float, contact: np.ndarray, title: str
) -> None:
    """Figs. 4-6 of seed 003: TCP position and orientation angle, force, and stiffness per base axis of one
    reproduction (measured and commanded) over the demonstrations, the times whose most likely state is a contact
    state of that axis (``contact (N, 3)`` bool, e.g. eta > 0.5) shaded (Fig. 6 shows the x axis)."""
    import matplotlib.pyplot as plt

    t = _demo_time(len(trace["pos"]), dt)
    in_contact = contact[np.argmax(trace["belief"], axis=1)]
    fig, axes = plt.subplots(4, 3, figsize=(12, 10), sharex=True)
    for j, name in enumerate("xyz"):
        for p, f in zip(reference.pos, reference.force, strict=True):
            axes[0, j].plot(_demo_time(len(p), dt), p[:, j], color="0.75", lw=0.8)
            axes[2, j].plot(_demo_time(len(f), dt), f[:, j], color="0.75", lw=0.8)
        axes[0, j].plot(t, trace["pos"][:, j], "b", lw=1.2, label="reproduction")
        axes[0, j].plot(t, trace["cmd_pos"][:, j], "r--", lw=1.0, label="commanded (eqs. 12-13)")
        axes[0, j].set_ylabel(f"{name} (m)")
        axes[2, j].plot(t, trace["force"][:, j], "b", lw=1.2)
        axes[2, j].plot(t, trace["cmd_force"][:, j], "r--", lw=1.0)
        axes[2, j].set_ylabel(f"f_{name} (N)")
    ref_q = reference.quat[0][0]
    for j, (label, comp) in enumerate((("roll", 0), ("pitch", 1), ("yaw", 2))):
        for q in reference.quat:
            axes[1, j].plot(_demo_time(len(q), dt), _angles(q, ref_q)[:, comp], color="0.75", lw=0.8)
        axes[1, j].plot(t, _angles(trace["quat"], ref_q)[:, comp], "b", lw=1.2)
        axes[1, j].plot(t, _angles(trace["cmd_quat"], ref_q)[:, comp], "r--", lw=1.0)
        axes[1, j].set_ylabel(f"{label} from start (deg)")
    for j, name in enumerate("xyz"):
        ax = axes[3, j]
        ax.plot(t, trace["stiffness"][:, j], "k", lw=1.2)
        ax.fill_between(
            t,
            0,
            1,
            where=in_contact[:, j],
            transform=ax.get_xaxis_transform(),
            color="orange",
            alpha=0.3,
            label="contact state (eta > 0.5)",
        )
        ax.set_ylabel(f"k_{name} (N/m)")
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=7)
    axes[3, 0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _angles(quat: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Rotation vector (deg, world frame) of each ``quat (T, 4)`` relative to ``ref (4,)``."""
    rel = quaternion.multiply(np.asarray(quat), quaternion.conjugate(ref)[None])
    return np.rad2deg(2.0 * quaternion.log(rel))


def plot_tool_z(
    path: Path, traces: Sequence[tuple[str, dict[str, np.ndarray]]], reference: DemoReference, dt: float
) -> None:
    """Figs. 7-8 of seed 003: the TCP height z and the force along tool z of one reproduction per condition over
    the demonstrations."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(traces), figsize=(3.2 * len(traces), 6), sharex=True, squeeze=False)
    for c, (label, trace) in enumerate(traces):
        t = _demo_time(len(trace["pos"]), dt)
        for p, q, f in zip(reference.pos, reference.quat, reference.force, strict=True):
            td = _demo_time(len(p), dt)
            axes[0, c].plot(td, p[:, 2], color="0.75", lw=0.8)
            axes[1, c].plot(td, tool_frame(q, f)[:, 2], color="0.75", lw=0.8)
        axes[0, c].plot(t, trace["pos"][:, 2], "b", lw=1.2)
        axes[0, c].plot(t, trace["cmd_pos"][:, 2], "r--", lw=1.0)
        axes[1, c].plot(t, tool_frame(trace["quat"], trace["force"])[:, 2], "b", lw=1.2)
        axes[1, c].plot(t, tool_frame(trace["quat"], trace["cmd_force"])[:, 2], "r--", lw=1.0)
        axes[0, c].set_title(label)
        axes[1, c].set_xlabel("t (s)")
    axes[0, 0].set_ylabel("z (m)")
    axes[1, 0].set_ylabel("force along tool z (N)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
