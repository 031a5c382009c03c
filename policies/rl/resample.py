"""Teacher demonstrations re-expressed in an RL action mode at the agent's rate.

Teachers record at 100-500 Hz in kinesthetic or impedance mode; an RL agent acts at one slower rate (25 Hz by
default, :data:`AGENT_HZ`) in ``delta_pose`` or ``variable_impedance`` mode
(:mod:`force_envs.control.action_modes`). Two things must carry over: the motion and the force.

* **Force-equivalent target.** A kinesthetic teacher has no target at all, and an impedance replay at 50 kN/m puts
  its target a fraction of a millimetre below the surface: at the agent's 1500 N/m the same target presses 30x
  less. So the target we encode is the one that, at the agent's stiffness ``K``, balances the force the robot was
  measured to exert (quasi-static servo balance ``K (x_d - x) + F_ext = 0``)::

      x_d(t) = x(t) - K^-1 F_ext(t)

  with ``x`` the TCP position and ``F_ext`` the compensated external force on the tool in the base frame
  (``wrench_world[:3]``: what the env pushes on the tool). Orientation targets are the TCP's own orientation: the
  rotational servo is not re-expressed against contact torques (on these tasks < 1 N m, i.e. < 1.5 deg at the
  agent's 40 N m/rad).
* **Rate.** With ``r = record_hz / agent_hz`` (an integer, else :class:`ValueError`), agent step ``k`` moves the
  target from where it is to ``x_d((k + 1) r)``: the ``r`` demo deltas summed. The action is encoded against the
  target the agent's mode will actually hold (the mode's own update, clipping included, run alongside), so a clipped
  step is caught up on the next one instead of drifting. ``variable_impedance`` keeps the demonstrated stiffness:
  the normalised log-stiffness stored at the window's last step, which is also the ``K`` of the target above.
  A gripper's pedal is the window's last value.

The result is checked by replaying it in the agent's env (:func:`policies.rl.demos.replay_demos`;
``tests/test_rl.py`` bounds the TCP tracking error).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from force_envs.control.action_modes import ActionMode, ModeLimits, make_mode

#: The default agent rate (Hz): divides every teacher's rate (125 / 5, 100 / 4, 500 / 20), docs/design.md.
AGENT_HZ = 25.0
#: The RL action modes demos can be re-expressed in.
RL_MODES = ("delta_pose", "variable_impedance")


def agent_stride(record_hz: float, agent_hz: float) -> int:
    """Demo steps per agent step, ``record_hz / agent_hz``; a ``ValueError`` unless it is a positive integer."""
    ratio = record_hz / agent_hz
    stride = int(round(ratio))
    if stride < 1 or abs(ratio - stride) > 1e-6:
        raise ValueError(f"the agent rate {agent_hz} Hz must divide the demos' {record_hz} Hz")
    return stride


def force_equivalent_target(tcp_pos: np.ndarray, force_world: np.ndarray, k_pos: np.ndarray) -> np.ndarray:
    """``x - K^-1 F_ext`` (m, base frame) for TCP positions ``(..., 3)``, external forces on the tool ``(..., 3)``
    (N, base frame) and translational stiffness ``k_pos`` (N/m, per base axis, broadcastable)."""
    return np.asarray(tcp_pos, dtype=float) - np.asarray(force_world, dtype=float) / np.asarray(k_pos, dtype=float)


def resample_actions(
    observations: Mapping[str, np.ndarray],
    infos: Mapping[str, np.ndarray],
    control: str,
    record_hz: float,
    agent_hz: float = AGENT_HZ,
    limits: ModeLimits | None = None,
) -> np.ndarray:
    """One demo episode's actions in mode ``control`` at ``agent_hz`` (see the module docstring).

    Args:
        observations: the episode's observations, ``T + 1`` rows per key (``tcp_pos``, ``tcp_quat``,
            ``wrench_world``), the first the reset's.
        infos: the recorder's per-step infos (``action_variable_impedance``; ``pedal`` with a gripper), ``T + 1``.
        control: ``"delta_pose"`` or ``"variable_impedance"``.
        record_hz: the demo's control rate (Hz).
        agent_hz: the agent's rate (Hz); must divide ``record_hz``.
        limits: the agent env's mode limits (default :class:`ModeLimits`).

    Returns:
        ``(ceil(T / r), A)`` float32 actions in [-1, 1]; the last step covers what is left of the episode.
    """
    if control not in RL_MODES:
        raise ValueError(f"demonstrations can be re-expressed in {list(RL_MODES)}, not {control!r}")
    stride = agent_stride(record_hz, agent_hz)
    mode: ActionMode = make_mode(control, 1.0 / agent_hz, limits)
    pos, quat = np.asarray(observations["tcp_pos"], float), np.asarray(observations["tcp_quat"], float)
    force = np.asarray(observations["wrench_world"], float)[:, :3]
    n_steps = len(pos) - 1
    if n_steps < 1:
        raise ValueError("an episode needs at least one step to resample")
    vices = np.asarray(infos["action_variable_impedance"], dtype=float)
    pedal = np.asarray(infos["pedal"], dtype=float) if "pedal" in infos else None
    mode.reset(pos[0], quat[0])
    actions = []
    for start in range(0, n_steps, stride):
        end = min(start + stride, n_steps)
        if control == "variable_impedance":
            k_norm = vices[end, 6:12]
            k_pos = mode.stiffness(k_norm)[0]
        else:
            k_pos = np.full(3, mode.limits.stiffness_pos)
        goal = force_equivalent_target(pos[end], force[end], k_pos)
        delta = mode.encode_delta(mode.target_pos, mode.target_quat, goal, quat[end])
        action = delta if control == "delta_pose" else np.r_[delta, k_norm]
        mode.command(action, pos[start], quat[start])  # advance the mode's target as the env will
        actions.append(action if pedal is None else np.r_[action, pedal[end, 0]])
    return np.asarray(actions, dtype=np.float32)
