"""The RL report across tasks, from rl-compare result files: learning curves with intervals, steps to 80 % of the
teacher, and the aggregate (IQM, mean, probability of improvement; Agarwal et al. 2021).

    force-envs rl-report results/rl_*.json --json results/rl_report.json --markdown results/rl_report.md \\
        --plots results
    force-envs rl-report results/rl/                       # every *.json in a folder; prints the tables

Each file is one task's ``force-envs rl-compare --json`` output (files of one task are merged when their runs do
not overlap). Per task and method: the mean over seeds and a 95 % bootstrap interval of the success rate and of the
task's main metric (its card's first metric) at every curve point, and the env steps to 80 % of the teacher's
success; across tasks, per method: the IQM and mean of the main metric normalised between scratch's and the
teacher's (0 scratch, 1 teacher, higher is better) with 95 % stratified-bootstrap intervals, and the probability of
beating scratch and the LfD policy (``policies.rl.report``, ``policies.rl.statistics``). Prints the markdown tables;
writes the RL report JSON contract (docs/design.md "Result files"), the markdown, a learning-curve figure per task
(``rl_report_<task>.png``) and the performance profiles (``rl_report_profile.png``). Refuses to replace any output
unless ``--overwrite``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from policies.rl.report import (
    AT_STEPS,
    build_report,
    load_results,
    markdown,
    output_files,
    refuse_overwrite,
    write_report,
)
from policies.rl.statistics import N_RESAMPLES


def main(argv: list[str] | None = None) -> dict:
    os.environ.setdefault("MPLBACKEND", "Agg")  # the figures headless unless the user chose a backend
    parser = argparse.ArgumentParser(
        prog="force-envs rl-report", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("results", nargs="+", help="rl-compare JSON files, or folders of them")
    parser.add_argument("--json", default=None, help="write the RL report JSON contract here")
    parser.add_argument("--markdown", default=None, help="write the markdown tables here")
    parser.add_argument("--plots", default=None, help="folder for the learning-curve and profile figures")
    parser.add_argument(
        "--at",
        type=int,
        nargs="+",
        default=list(AT_STEPS),
        help="env steps of the table's columns (each the last curve point at or below it)",
    )
    parser.add_argument("--resamples", type=int, default=N_RESAMPLES, help="bootstrap resamples per interval")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap resampling")
    parser.add_argument("--overwrite", action="store_true", help="replace existing output files")
    args = parser.parse_args(argv)
    if args.resamples < 1 or min(args.at) < 0:
        raise SystemExit("--resamples must be >= 1 and the --at steps >= 0")
    json_file, markdown_file, plots = (None if a is None else Path(a) for a in (args.json, args.markdown, args.plots))
    results = load_results(args.results)
    try:  # before the resampling; write_report checks again
        refuse_overwrite(output_files([r.task for r in results], json_file, markdown_file, plots), args.overwrite)
    except FileExistsError as exc:
        raise SystemExit(str(exc)) from exc
    report = build_report(results, n_resamples=args.resamples, seed=args.seed)
    print(markdown(report, args.at), end="")
    written = write_report(report, json_file, markdown_file, plots, args.at, overwrite=args.overwrite)
    if written:
        print("wrote " + ", ".join(written))
    return report.contract
