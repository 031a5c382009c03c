"""``door_handle_table1``: seed 003 sec. IV-A, Table I and Figs. 4-6 on Door-v0's lever handle.

Protocol (paper): D = 10 simultaneous pose-and-force demonstrations, an N = 15 HSMM, reproductions at 100 Hz with
``k_max`` 2000 N/m / 200 N m/rad and ``k_min`` 0; RMSE of position, orientation and force against the non-aligned
demonstrations (:mod:`policies.skills.hsmm_contact_stiffness.reproduction`). We average 10 seeded reproductions (env
seeds ``seed + 1000 + i``: start poses and spring scales the demonstrations did not have) and report the task's success
(the latch released, read by the env from the simulator: metrics only). The full run also fits N = 10 and 20 and
reports the N that BIC picks among 10, 15, 20 (the paper chose N by hand and names BIC as the alternative), and adds,
as ``extra``, the same reproductions with ``k_min`` = 200 N/m (not the paper's setting: with ``k_min`` = 0 the lever
often stalls, see :mod:`policies.skills.hsmm_contact_stiffness.policy`). ``--quick``: 2 demonstrations, 1 reproduction,
no BIC.
"""

from __future__ import annotations

from policies.experiments import Context, Experiment, Row
from policies.skills.hsmm_contact_stiffness import fit as hsmm_fit
from policies.skills.hsmm_contact_stiffness.data import demonstration_sequences
from policies.skills.hsmm_contact_stiffness.reproduction import plot_reproduction, reference_of, table_row, variant

TASK = "door_lever_handle"
#: m: the pose floor of hsmm_contact_stiffness.fit.regularise_pose.
POS_STD = 0.003
N_STATES = 15
DEMOS = 10
REPRODUCTIONS = 10
EVAL_SEED_OFFSET = 1000
BIC_CANDIDATES = (10, 15, 20)
K_MIN_SENSITIVITY = 200.0
#: Seed 003 Table I.
PAPER = {"rmse_pos_m": 0.023, "rmse_rot_deg": 2.874, "rmse_force_n": 6.547}


def run(context: Context) -> list[Row]:
    from policies.tasks.registry import get_policy

    spec = get_policy(TASK, "hsmm")
    dataset = context.dataset(TASK, 2 if context.quick else DEMOS)
    reference = reference_of(dataset)
    sequences, reference_quat = demonstration_sequences(dataset.iterate_episodes())
    model = hsmm_fit.fit_model(sequences, N_STATES, context.seed)
    policy = hsmm_fit.skill_policy(model, sequences, reference_quat, True, POS_STD)
    episodes = 1 if context.quick else REPRODUCTIONS
    ours, trace = table_row(spec, policy, reference, episodes, context, context.seed + EVAL_SEED_OFFSET)
    extra = {}
    if not context.quick:
        # Sensitivity, not the paper's setting: the same model with k_min = 200 N/m (the stiffness our impedance
        # mode's damping assumes for a softer axis, force_envs.control.impedance.K_FLOOR_POS).
        stiff = hsmm_fit.skill_policy(model, sequences, reference_quat, True, POS_STD, K_MIN_SENSITIVITY)
        extra["k_min_200_n_per_m"], _ = table_row(
            spec, stiff, reference, episodes, context, context.seed + EVAL_SEED_OFFSET
        )
        scores = {N_STATES: hsmm_fit.bic(model, sequences)}
        scores |= hsmm_fit.bic_by_n_states(sequences, [n for n in BIC_CANDIDATES if n != N_STATES], context.seed)
        extra |= {
            "bic": {str(n): scores[n] for n in sorted(scores)},
            "n_states": N_STATES,
            "n_states_bic": min(scores, key=scores.get),
        }
    path = context.plot("door_handle_table1_reproduction.png")
    if path is not None:
        plot_reproduction(
            path,
            trace.arrays(0),
            reference,
            1.0 / spec.control_hz,
            policy.stiffness.eta > 0.5,
            "seed 003 Figs. 4-6: lever handle, reproduction (blue), commanded (red), demos (grey)",
        )
    return [Row("hsmm", context.variant(variant(spec)), episodes, ours, dict(PAPER), extra)]


TABLE_1 = Experiment(
    name="door_handle_table1",
    task=TASK,
    seed_paper="003",
    source="sec. IV-A, Table I, Figs. 4-6",
    description="HSMM-GMR lever-handle pulling: RMSE of pose and force against the demonstrations",
    run=run,
)
