"""The main job: record Polish teacher demos, fit the seed 000 model, evaluate it, print the table, write plots.

python scripts/run_polish.py [--robot jaco] [--paths 8] [--episodes 5] [--out results]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scripts import evaluate, fit, record_demos  # noqa: E402
from scripts._common import write_json  # noqa: E402


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robot", choices=("jaco", "floating"), default="jaco")
    parser.add_argument("--paths", type=int, default=18)
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--held-out", type=int, default=6)
    parser.add_argument("--out", default="results")
    parser.add_argument("--json", default=None)
    a = parser.parse_args(argv)
    data, policy = str(Path(a.out) / "datasets"), str(Path(a.out) / "polish_policy.npz")
    rec = record_demos.main(
        ["--task", "polish", "--robot", a.robot, "--paths", str(a.paths), "--episodes", str(a.episodes), "--out", data]
    )
    fitted = fit.main(["--task", "polish", "--data", data, "--out", policy, "--plots", a.out])  # writes Fig. 9
    ev = evaluate.main(
        [
            "--task",
            "polish",
            "--policy",
            policy,
            "--robot",
            a.robot,
            "--paths",
            str(a.paths),
            "--held-out",
            str(a.held_out),
            "--plots",
            a.out,
        ]
    )
    figures = {"record": rec, "fit": fitted, "evaluate": ev}
    write_json(a.json, figures)
    return figures


if __name__ == "__main__":
    main()
