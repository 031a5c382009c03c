"""Evaluate the seed 000 polishing policy on held-out paths, beside the constant-force baseline and the teacher.

    python scripts/evaluate.py --task polish --policy results/polish_policy.npz --paths 18 --plots results \
        [--data datasets]

Held-out paths lie halfway between the ``--paths`` demonstrated ones. Metrics come from the simulator's true contact
force (never shown to the policies): force in band (|F_n - F*| <= 1.5 N), force RMSE against F*, and, as the paper
measures it, the fraction of time inside the model's 3-sigma band around its planned force F_hat. Writes the
figures of seed 000 Fig. 12b (force tracking with the 3-sigma band), Fig. 10b (the learned force map) and, with
``--data``, Fig. 9 (GMM/GMR of one demonstrated path; ``fit.py`` writes it too).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import force_envs  # noqa: E402,F401
import policies  # noqa: E402
from demos.polish_teacher import RATE_HZ, PolishTeacherParams, replay_actions, teach  # noqa: E402
from demos.recorder import load_dataset  # noqa: E402
from policies.polish import demos_from_episodes, fit_path_model, group_by_path  # noqa: E402
from scripts import polish_figures as figures  # noqa: E402
from scripts._common import write_json  # noqa: E402
from scripts.record_demos import DATASET_IDS  # noqa: E402

PAPER = {"in_3sigma_band": 0.903, "force_rmse": 1.58}


def run_policy(env, policy, angle: float, seed: int) -> dict:
    obs, _ = env.reset(seed=seed, options={"path_angle": angle})
    plan = policy.plan(obs["path_points"], obs["path_normals"])
    state, start, trace, info = None, True, [], {}
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start)
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        if info["in_contact"]:
            s, _ = env.unwrapped.task.project(obs["tcp_pos"])
            _, f_hat, sigma = plan.at(s)
            trace.append((obs["time"][0], info["contact_force_true"], info["force_target"], f_hat, sigma))
        if terminated or truncated:
            break
    return _summary(info, np.asarray(trace))


def run_teacher(kin: gym.Env, rep: gym.Env, angle: float, seed: int) -> dict:
    """Teach on ``kin`` (kinesthetic) and replay on ``rep`` (impedance), as the recorder does."""
    taught = teach(kin, np.random.default_rng(seed), PolishTeacherParams(), seed=seed, path_angle=angle)
    rep.reset(seed=seed, options={"path_angle": angle})
    trace, info = [], {}
    for a in replay_actions(taught):
        obs, _, terminated, truncated, info = rep.step(a)
        if info["in_contact"]:
            trace.append((obs["time"][0], info["contact_force_true"], info["force_target"], np.nan, np.nan))
        if terminated or truncated:
            break
    return _summary(info, np.asarray(trace))


def _summary(info: dict, trace: np.ndarray) -> dict:
    out = {k: float(info.get(k, np.nan)) for k in ("force_in_band", "force_rmse", "progress", "path_error")}
    out["is_success"] = bool(info.get("is_success", False))
    if len(trace) and np.isfinite(trace[:, 4]).all():
        out["in_3sigma_band"] = float(np.mean(np.abs(trace[:, 1] - trace[:, 3]) <= 3 * trace[:, 4]))
    else:
        out["in_3sigma_band"] = float("nan")
    out["trace"] = trace
    return out


def _mean(values: list[float]) -> float:
    finite = [float(v) for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=("polish",), default="polish")
    parser.add_argument("--policy", default="results/polish_policy.npz")
    parser.add_argument("--robot", choices=("jaco", "floating"), default="jaco")
    parser.add_argument("--paths", type=int, default=18, help="demonstrated paths; held-out ones lie halfway")
    parser.add_argument("--held-out", type=int, default=6, help="how many held-out paths to run")
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument("--plots", default="results")
    parser.add_argument(
        "--data", default=None, help="datasets root: also draw Fig. 9 (GMM/GMR of one demonstrated path)"
    )
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    policy = policies.load(args.policy)
    baseline = policy.as_constant_force()
    env = gym.make("force_envs/Polish-v0", robot=args.robot, control="impedance", control_hz=RATE_HZ)
    kin = gym.make("force_envs/Polish-v0", robot=args.robot, control="kinesthetic", control_hz=RATE_HZ)
    step = 360.0 / args.paths
    angles = [(i * step * max(1, args.paths // args.held_out) + step / 2) % 360 for i in range(args.held_out)]
    rows: dict[str, list[dict]] = {"lfd": [], "constant": [], "teacher": []}
    for i, a in enumerate(angles):
        rows["lfd"].append(run_policy(env, policy, a, args.seed + i))
        rows["constant"].append(run_policy(env, baseline, a, args.seed + i))
        rows["teacher"].append(run_teacher(kin, env, a, args.seed + i))
    keys = ("in_3sigma_band", "force_in_band", "force_rmse", "progress", "is_success")
    table = {name: {k: _mean([r[k] for r in rs]) for k in keys} for name, rs in rows.items()}
    print(f"held-out paths (deg): {[round(a, 1) for a in angles]}   robot: {args.robot}")
    print(
        f"{'':18s} {'in 3-sigma band':>15s} {'F in +-1.5 N':>12s} {'F RMSE (N)':>10s} {'progress':>8s} {'success':>7s}"
    )
    paper = f"{100 * PAPER['in_3sigma_band']:14.1f}% {'-':>12s} {PAPER['force_rmse']:10.2f} {'-':>8s} {'-':>7s}"
    print(f"{'paper (seed 000)':18s} {paper}")
    for name, label in (("lfd", "LfD (GMR + GP)"), ("constant", "constant force"), ("teacher", "teacher")):
        r = table[name]
        band = "-" if np.isnan(r["in_3sigma_band"]) else f"{100 * r['in_3sigma_band']:.1f}%"
        print(
            f"{label:18s} {band:>15s} {100 * r['force_in_band']:11.1f}% {r['force_rmse']:10.2f} "
            f"{r['progress']:8.2f} {100 * r['is_success']:6.0f}%"
        )
    files = []
    if len(rows["lfd"][0]["trace"]):
        files = [
            figures.force_tracking(rows["lfd"][0]["trace"], Path(args.plots) / "polish_force_tracking.png"),
            figures.force_map(policy, Path(args.plots) / "polish_force_map.png"),
        ]
    if args.data:
        demos = demos_from_episodes(load_dataset(DATASET_IDS[args.task], args.data).iterate_episodes())
        path_model = fit_path_model(group_by_path(demos)[0])
        files.append(figures.gmm_gmr(path_model, Path(args.plots) / "polish_gmm_gmr.png"))
    print("plots:", ", ".join(files))
    out = {"angles": angles, "robot": args.robot, "paper": PAPER, "table": table, "plots": files}
    write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
