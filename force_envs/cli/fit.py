"""Fit a registered task policy from recorded teacher demonstrations and save it.

    force-envs fit --task polish --data datasets --out results/polish_policy.npz
    force-envs fit --task polish --policy constant_force --data datasets --out results/polish_constant.npz

``--data`` is the datasets root ``force-envs record --data`` wrote (it must hold every dataset the policy reads:
``force-envs fit --task T --list`` shows them). The saved file remembers its policy (``task/name``), so
``force-envs evaluate`` needs only the file.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import policies
from demos.recorder import load_dataset
from demos.teachers import TEACHERS
from force_envs.atomic_file import write_json
from force_envs.cli.common import task_argument
from policies.tasks.card import PolicySpec
from policies.tasks.registry import get_policy, policies_of


def load_datasets(spec: PolicySpec, root: str | Path) -> dict[str, Any]:
    """The datasets ``spec`` fits from, read from ``root`` (a clear error naming the record command if missing)."""
    out = {}
    for key in spec.datasets:
        dataset_id = TEACHERS[key].dataset_id
        if not (Path(root) / dataset_id).exists():
            raise SystemExit(
                f"{spec.key} needs the {key!r} dataset ({dataset_id}) under {root}; record it with "
                f"`force-envs record --task {key} --out {root}`"
            )
        out[key] = load_dataset(dataset_id, root)
    return out


def fit(spec: PolicySpec, data: str | Path, seed: int = 0) -> Any:
    """Fit ``spec`` on the datasets under ``data``."""
    return spec.fit_from(load_datasets(spec, data), seed=seed)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="force-envs fit", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    task_argument(p)
    p.add_argument(
        "--policy", default=None, help="policy name within the task (default: the task's first; --list shows them)"
    )
    p.add_argument("--data", default="datasets", help="datasets root written by `force-envs record --data`")
    p.add_argument(
        "--out", default=None, help="policy file to write (.npz added if missing; default results/<task>_<policy>.npz)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the fit's random parts (EM initialisation, ...)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.add_argument("--list", action="store_true", help="list the task's registered policies and exit")
    p.add_argument("--json", default=None, help="write the printed figures to this JSON file")
    return p


def main(argv: list[str] | None = None) -> dict:
    args = parser().parse_args(argv)
    if args.list:
        for name, spec in policies_of(args.task).items():
            print(
                f"{name:16s} {spec.control} @ {spec.control_hz:g} Hz, datasets {list(spec.datasets)}: "
                f"{spec.description}"
            )
        return {"policies": sorted(policies_of(args.task))}
    try:
        spec = get_policy(args.task, args.policy)
    except KeyError as exc:
        raise SystemExit(exc.args[0]) from None
    out = Path(args.out or f"results/{spec.task}_{spec.name}.npz")
    out = out if out.suffix == ".npz" else out.with_name(out.name + ".npz")
    if out.exists() and not args.overwrite:
        raise SystemExit(f"{out} exists; pass --overwrite to replace it")
    t0 = time.perf_counter()
    policy = fit(spec, args.data, args.seed)
    fit_s = time.perf_counter() - t0
    path = policies.save(policy, out, label=spec.key)
    figures = {
        "task": spec.task,
        "policy": spec.name,
        "data": str(args.data),
        "fit_s": fit_s,
        "policy_file": str(path),
        "control": spec.control,
        "control_hz": spec.control_hz,
    }
    print(f"fitted {spec.key} from {list(spec.datasets)} in {fit_s:.1f} s; saved {path}")
    write_json(args.json, figures)
    return figures
