"""``button_table2``: seed 003 sec. IV-B, Table II and Figs. 7-8 on Button-v0.

Protocol (paper): D = 4 demonstrations, an N = 10 HSMM; Conditions 1-3 on the demonstrated button, 4a / 4b with
it 2 cm lower / higher (unobserved). Each row averages 10 seeded reproductions (env seeds ``seed + 1000 + i``)
measured against the 4 demonstrations (:mod:`policies.skills.hsmm_contact_stiffness.reproduction`); success is the
task's own (clicked once, released, retracted: read by the env from the simulator, metrics only). Conditions 2-4 share
one HSMM with force, Condition 1 has its own without force. The full run also fits N = 5 and 15 and reports the N
that BIC picks. ``--quick``: 2 demonstrations, 1 reproduction per row, no BIC.

Each row also reports, from the policy's own trace (public pose and F/T force, its commanded pose and stiffness;
:func:`spring_evidence`), ``spring_force_in_contact_n``: the mean vertical pull ``k_z (z* - z)`` of the impedance
spring on the pen while the F/T reads contact (> 1 N up; positive = upward, against the push), and
``peak_force_while_stiff_n``: the largest contact force read while ``k_z`` > 1000 N/m (half of ``k_max``).

Where Table II does not come out (issue 26; numbers from ``button_table2`` with 10 reproductions per row):

* **Conditions 1 > 2 > 3 and Condition 2 failing.** Seed 003 sec. IV-B puts Condition 2's failure on "an offset of
  approximately 20 N ... due to the compliance of the Cartesian impedance controller" (Fig. 8b). With eq. 14 the
  measured force is ``F = F_cmd + k_c (x_cmd - x)``; a reproduction whose commanded pose is the demonstrated pose
  ``x_d`` in the same scene has ``F = F_d`` at ``x = x_d`` for *any* ``k_c`` (the button, tip and arm see what they
  saw in the demonstration), so a constant stiffness can only cost 20 N if the pen sits ~1 cm (20 N / 2000 N/m)
  below its commanded pose while pushing. Ours follows the demonstrated depth (the demonstrations press 10.5-11 mm
  below the cap top at 28-30 N; the commanded path reaches 8-8.5 mm below it), the spring's mean pull in contact is
  3.8 N upward in Condition 2 (``spring_force_in_contact_n``; the paper's ~20 N), and Condition 2 clicks on its
  feed-forward force as Condition 3 does (the HSMM's post-click states command 25 N, the click needs 21.8 N).
  Teacher or button changes cannot separate them: a snap button clicks only past the peak of its force-travel curve,
  so the demonstrations (and the states the reproduction blends) must push past the click force, where the commanded
  pose is deeper than the click pose and a constant stiffness helps rather than hinders. What the paper saw needs a
  commanded pose that does not follow the demonstrated press depth (eq. 12 read literally, ``x*_{t+1} = x_t + tau
  xdot*`` from the *measured* pose, would do that, but on our impedance it moves the arm at ~40 % of the
  demonstrated speed and stalls it 5 cm above the button: position RMSE 0.048 m in all conditions, no click; see
  :mod:`policies.skills.hsmm_contact_stiffness.policy`).
* **Condition 4b.** The belief is on the pose only (eqs. 6-8), so the raised button cannot lower the stiffness
  before the duration model brings the belief to the first contact state: the pen meets the cap at ~3.0 s, 0.9-1.8
  s before the demonstrations touched theirs (3.9-4.8 s); the pose (stopped 2 cm above the demonstrated path) keeps
  the belief in the last approach state ~0.6 s longer than in Condition 3, as eqs. 6-8 make it (``k_z`` falls below
  1000 N/m at ~5.1 s against ~4.5 s), and meanwhile the commanded pose (eq. 12) runs on down the demonstrated
  approach at 1.2-1.8 cm/s: at ``k_max`` = 2000 N/m (in series with the 5000 N/m tip) the spring presses ~25 N and
  clicks the button during the approach (``peak_force_while_stiff_n`` 26 N). Those ~2 stiff seconds alone are 7.7-8.1
  N of the row's force RMSE (measured on 3 reproductions: the error summed over the stiff steps only), more than the
  paper's 4.48 N for the whole row: with the paper's ``k_max`` and a pose-only belief the paper's Condition 4b
  cannot come out unless its commanded pose stopped with the pen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from policies.experiments import Context, Experiment, Row
from policies.skills.hsmm_contact_stiffness import fit as hsmm_fit
from policies.skills.hsmm_contact_stiffness.data import demonstration_sequences
from policies.skills.hsmm_contact_stiffness.reproduction import (
    PolicyTrace,
    plot_tool_z,
    reference_of,
    table_row,
    variant,
)

TASK = "button"
#: m: the pose floor of hsmm_contact_stiffness.fit.regularise_pose (the 2 cm of Conditions 4a/4b).
POS_STD = 0.02
N_STATES = 10
DEMOS = 4
REPRODUCTIONS = 10
EVAL_SEED_OFFSET = 1000
BIC_CANDIDATES = (5, 10, 15)
#: N: an F/T reading above this (upward) counts as in contact for :func:`spring_evidence` (the teacher's touch).
CONTACT_FORCE = 1.0


@dataclass(frozen=True)
class Condition:
    """One reproduction condition of seed 003 sec. IV-B and its Table II figures (the paper's text adds that
    Conditions 1 and 2 failed to push the button; Table II prints no success rate, so ``paper`` has none)."""

    name: str
    description: str
    with_force: bool
    select_stiffness: bool
    env_kwargs: tuple[tuple[str, Any], ...]
    paper: dict[str, float]


CONDITIONS = (
    Condition(
        "condition_1",
        "Condition 1: forceless, constant stiffness",
        False,
        False,
        (),
        {"rmse_pos_m": 0.015, "rmse_rot_deg": 0.543, "rmse_force_n": 10.769},
    ),
    Condition(
        "condition_2",
        "Condition 2: force feed-forward, constant stiffness",
        True,
        False,
        (),
        {"rmse_pos_m": 0.015, "rmse_rot_deg": 0.555, "rmse_force_n": 8.301},
    ),
    Condition(
        "condition_3",
        "Condition 3: force feed-forward, stiffness selection",
        True,
        True,
        (),
        {"rmse_pos_m": 0.015, "rmse_rot_deg": 0.613, "rmse_force_n": 4.737},
    ),
    Condition(
        "condition_4a",
        "Condition 4a: Condition 3, button 2 cm lower",
        True,
        True,
        (("button_offset", 0.02),),
        {"rmse_pos_m": 0.021, "rmse_rot_deg": 0.534, "rmse_force_n": 5.316},
    ),
    Condition(
        "condition_4b",
        "Condition 4b: Condition 3, button 2 cm higher",
        True,
        True,
        (("button_offset", -0.02),),
        {"rmse_pos_m": 0.016, "rmse_rot_deg": 0.547, "rmse_force_n": 4.483},
    ),
)


def spring_evidence(trace: PolicyTrace) -> dict[str, float]:
    """``spring_force_in_contact_n`` and ``peak_force_while_stiff_n`` (module docstring), means over the traced
    episodes (NaN where an episode has no such step)."""
    pull, peak = [], []
    for i in range(len(trace.episodes)):
        a = trace.arrays(i)
        k, f = a["stiffness"][:, 2], a["force"][:, 2]
        spring = k * (a["cmd_pos"][:, 2] - a["pos"][:, 2])
        contact, stiff = f > CONTACT_FORCE, k > 0.5 * hsmm_fit.K_MAX_POS
        pull.append(float(spring[contact].mean()) if contact.any() else float("nan"))
        peak.append(float(f[stiff].max()) if stiff.any() else float("nan"))
    return {"spring_force_in_contact_n": float(np.nanmean(pull)), "peak_force_while_stiff_n": float(np.nanmean(peak))}


def run(context: Context) -> list[Row]:
    from policies.tasks.registry import card

    specs = card(TASK).policies
    dataset = context.dataset(TASK, 2 if context.quick else DEMOS)
    reference = reference_of(dataset)
    forceless, _ = demonstration_sequences(dataset.iterate_episodes(), with_force=False)
    sequences, reference_quat = demonstration_sequences(dataset.iterate_episodes())
    models = {
        False: hsmm_fit.fit_model(forceless, N_STATES, context.seed),
        True: hsmm_fit.fit_model(sequences, N_STATES, context.seed),
    }
    episodes = 1 if context.quick else REPRODUCTIONS
    rows, traces = [], []
    for spec, c in zip(specs, CONDITIONS, strict=True):
        seqs = sequences if c.with_force else forceless
        policy = hsmm_fit.skill_policy(models[c.with_force], seqs, reference_quat, c.select_stiffness, POS_STD)
        ours, trace = table_row(spec, policy, reference, episodes, context, context.seed + EVAL_SEED_OFFSET)
        rows.append(Row(c.name, context.variant(variant(spec)), episodes, ours, dict(c.paper), spring_evidence(trace)))
        traces.append((c.name, trace.arrays(0)))
    if not context.quick:
        scores = {N_STATES: hsmm_fit.bic(models[True], sequences)}
        scores |= hsmm_fit.bic_by_n_states(sequences, [n for n in BIC_CANDIDATES if n != N_STATES], context.seed)
        best = min(scores, key=scores.get)
        rows[2] = Row(
            rows[2].label,
            rows[2].variant,
            rows[2].episodes,
            rows[2].ours,
            rows[2].paper,
            {
                **rows[2].extra,
                "bic": {str(n): scores[n] for n in sorted(scores)},
                "n_states": N_STATES,
                "n_states_bic": best,
            },
        )
    path = context.plot("button_table2_tool_z.png")
    if path is not None:
        plot_tool_z(path, traces, reference, 1.0 / specs[0].control_hz)
    return rows


TABLE_2 = Experiment(
    name="button_table2",
    task=TASK,
    seed_paper="003",
    source="sec. IV-B, Table II, Figs. 7-8",
    description="HSMM-GMR button pushing, Conditions 1-4: RMSE of pose and force against the demonstrations",
    run=run,
)
