"""Check the installed physics against the stored teacher fingerprints, or rewrite them after a deliberate upgrade.

    force-envs fingerprint                      # every teacher: one line each, exit status 1 if any moved
    force-envs fingerprint --tasks button glue  # some of them
    force-envs fingerprint --write              # take them all anew and store them (demos/fingerprints.json)

A fingerprint is a teacher's first seeded demonstration digested (:mod:`demos.fingerprints`: TCP pose, true
force, the task's end metrics). ``--write`` is step 2 of the upgrade procedure (README, "Versions and upgrading"):
bump constraints.txt, install it in a fresh venv, ``force-envs fingerprint`` to see what moved, ``--write``, re-run
the reproductions and update the README's tables.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from demos import fingerprints as fp
from force_envs.atomic_file import write_json


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(
        prog="force-envs fingerprint", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--tasks",
        nargs="+",
        choices=fp.fingerprint_tasks(),
        default=fp.fingerprint_tasks(),
        help="teachers to fingerprint (default: all)",
    )
    p.add_argument("--write", action="store_true", help="store the fingerprints taken now as the references")
    p.add_argument("--references", default=str(fp.REFERENCE_FILE), help="the reference file")
    p.add_argument("--json", default=None, help="write each task's deviation to this file")
    args = p.parse_args(argv)
    installed = fp.physics_versions()
    if args.write:
        if sorted(args.tasks) != sorted(fp.fingerprint_tasks()):
            p.error("--write takes every teacher's fingerprint (leave out --tasks)")
        fp.write_references([fp.take(t) for t in args.tasks], args.references)
        print(f"wrote {len(args.tasks)} fingerprints ({installed}) to {args.references}")
        return {"written": args.references, "versions": installed}
    versions, refs = fp.load_references(args.references)
    print(f"references: {versions}; installed: {installed}")
    rows = []
    for task in args.tasks:
        dev = fp.check(task, versions, refs[task])
        print(("ok    " if dev.ok else "MOVED ") + dev.describe() + "".join(f"\n      {m}" for m in dev.problems))
        rows.append(
            {
                "task": task,
                "ok": dev.ok,
                "identical": dev.identical,
                "steps": dev.steps,
                "pos_m": dev.pos_m,
                "quat": dev.quat,
                "force_n": dev.force_n,
                "metric_rel": dev.metric_rel,
                "problems": dev.problems,
            }
        )
    out = {"references": versions, "installed": installed, "tasks": rows}
    write_json(args.json, out)
    if not all(r["ok"] for r in rows):
        sys.exit(1)
    return out
