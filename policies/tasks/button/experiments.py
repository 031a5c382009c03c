"""``button_table2``: seed 003 sec. IV-B, Table II and Figs. 7-8 on Button-v0.

Protocol (paper): D = 4 demonstrations, an N = 10 HSMM; Conditions 1-3 on the demonstrated button, 4a / 4b with
it 2 cm lower / higher (unobserved). Each row averages 10 seeded reproductions (env seeds ``seed + 1000 + i``)
measured against the 4 demonstrations (:mod:`policies.skills.hsmm_contact_stiffness.reproduction`); success is the
task's own (clicked once, released, retracted: read by the env from the simulator, metrics only). Conditions 2-4 share
one HSMM with force, Condition 1 has its own without force. The full run also fits N = 5 and 15 and reports the N
that BIC picks. ``--quick``: 2 demonstrations, 1 reproduction per row, no BIC.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from policies.experiments import Context, Experiment, Row
from policies.skills.hsmm_contact_stiffness import fit as hsmm_fit
from policies.skills.hsmm_contact_stiffness.data import demonstration_sequences
from policies.skills.hsmm_contact_stiffness.reproduction import plot_tool_z, reference_of, table_row, variant

TASK = "button"
#: m: the pose floor of hsmm_contact_stiffness.fit.regularise_pose (the 2 cm of Conditions 4a/4b).
POS_STD = 0.02
N_STATES = 10
DEMOS = 4
REPRODUCTIONS = 10
EVAL_SEED_OFFSET = 1000
BIC_CANDIDATES = (5, 10, 15)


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
        rows.append(Row(c.name, variant(spec), episodes, ours, dict(c.paper)))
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
            {"bic": {str(n): scores[n] for n in sorted(scores)}, "n_states": N_STATES, "n_states_bic": best},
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
