"""``force-envs VERB [options]``: the one command-line entry point (``force-envs VERB --help`` for each verb).

Verbs: ``record`` (teacher demonstrations to Minari), ``fit`` (a registered task policy from them), ``evaluate`` (a
fitted policy beside the teacher), ``reproduce`` (one paper table or figure end to end), ``matrix`` (tasks x
policies x seeds, local workers or Ray), ``train`` (RL with stable-baselines3: scratch or a warm start),
``rl-compare`` (those methods x seeds, learning curves), ``bench`` (speed figures).
"""

from __future__ import annotations

import importlib
import sys

#: verb -> the ``scripts`` module whose ``main(argv)`` runs it.
VERBS = {
    "record": "scripts.record_demos",
    "fit": "scripts.fit",
    "evaluate": "scripts.evaluate",
    "reproduce": "scripts.reproduce",
    "matrix": "scripts.matrix",
    "train": "scripts.train",
    "rl-compare": "scripts.rl_compare",
    "bench": "scripts.bench",
}


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        raise SystemExit(0 if argv else 2)
    verb, rest = argv[0], argv[1:]
    if verb not in VERBS:
        raise SystemExit(f"force-envs: unknown verb {verb!r}; one of {', '.join(VERBS)}")
    sys.argv[0] = f"force-envs {verb}"
    importlib.import_module(VERBS[verb]).main(rest)


if __name__ == "__main__":
    main()
