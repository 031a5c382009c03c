"""Fit the seed 000 polishing model from a recorded dataset and save the policy.

python scripts/fit.py --task polish --data datasets --out results/polish_policy.npz
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import policies  # noqa: E402
from demos.recorder import load_dataset  # noqa: E402
from policies.polish import demos_from_episodes, fit_polish_policy  # noqa: E402
from scripts import polish_figures  # noqa: E402
from scripts._common import write_json  # noqa: E402
from scripts.record_demos import DATASET_IDS  # noqa: E402


def fit(task: str, data: str):
    """(policy, PolishFit, n_demos) from the task's dataset under ``data``."""
    ds = load_dataset(DATASET_IDS[task], data)
    demos = demos_from_episodes(ds.iterate_episodes())
    policy, fitted = fit_polish_policy(demos, return_fit=True)
    return policy, fitted, len(demos)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=sorted(DATASET_IDS), default="polish")
    parser.add_argument("--data", default="datasets")
    parser.add_argument("--out", default="results/polish_policy.npz")
    parser.add_argument("--plots", default="results", help="folder for the Fig. 9 plot (GMM/GMR of one path)")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    policy, fitted, n = fit(args.task, args.data)
    path = policies.save(policy, args.out)
    plot = polish_figures.gmm_gmr(fitted.path_models[0], Path(args.plots) / "polish_gmm_gmr.png")
    figures = {
        "plot": plot,
        "demos": n,
        "paths": len(fitted.path_models),
        "fit_s": time.perf_counter() - t0,
        "components_per_path": [m.n_components for m in fitted.path_models],
        "policy_file": str(path),
    }
    print(
        f"fitted {figures['paths']} paths from {n} demos in {figures['fit_s']:.1f} s; "
        f"GMM K by BIC per path: {figures['components_per_path']}; saved {path}"
    )
    write_json(args.json, figures)
    return figures


if __name__ == "__main__":
    main()
