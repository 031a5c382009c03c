"""``force-envs VERB [options]``: the one command-line entry point (``force-envs VERB --help`` for each verb).

Verbs: ``record`` (teacher demonstrations to Minari), ``fit`` (a registered task policy from them), ``evaluate`` (a
fitted policy beside the teacher), ``reproduce`` (one paper table or figure end to end), ``matrix`` (tasks x
policies x seeds, local workers or Ray), ``train`` (RL with stable-baselines3: scratch or a warm start),
``rl-compare`` (those methods x seeds, learning curves), ``rl-report`` (the comparisons across tasks: intervals,
IQM, probability of improvement), ``bench`` (speed figures), ``fingerprint`` (check the installed physics against
the stored teacher fingerprints).

Flags mean one thing in every verb: ``--data DIR`` the datasets root (recorded into, read, cached under),
``--demos N`` a number of teacher demonstrations, ``--episodes N`` evaluation episodes, ``--out PATH`` the verb's
product (policy file, checkpoint, folder), ``--json PATH`` the result file, ``--plots DIR`` figures.

A user error (a bad option, a missing or corrupt dataset, a file that would be overwritten) prints one ``error:``
line naming the option or file and exits with status 1; ``--debug`` anywhere on the line shows the traceback.

This package is the command-line layer (docs/design.md layer 6): it imports from every other layer and nothing
imports it. ``python -m force_envs.cli VERB`` runs the same.
"""

from __future__ import annotations

import importlib
import sys

#: verb -> the ``force_envs.cli`` module whose ``main(argv)`` runs it.
VERBS = {
    "record": "force_envs.cli.record",
    "fit": "force_envs.cli.fit",
    "evaluate": "force_envs.cli.evaluate",
    "reproduce": "force_envs.cli.reproduce",
    "matrix": "force_envs.cli.matrix",
    "train": "force_envs.cli.train",
    "rl-compare": "force_envs.cli.rl_compare",
    "rl-report": "force_envs.cli.rl_report",
    "bench": "force_envs.cli.bench",
    "fingerprint": "force_envs.cli.fingerprint",
}

#: What a verb raises on a user's mistake (our validation raises these, naming the option or file).
USER_ERRORS = (ValueError, TypeError, LookupError, OSError)


def _message(exc: BaseException) -> str:
    """``exc`` as one line (a ``KeyError``'s message without its quotes)."""
    text = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
    return " ".join(str(text).split()) or type(exc).__name__


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        raise SystemExit(0 if argv else 2)
    verb, rest = argv[0], argv[1:]
    if verb not in VERBS:
        raise SystemExit(f"force-envs: unknown verb {verb!r}; one of {', '.join(VERBS)}")
    sys.argv[0] = f"force-envs {verb}"
    try:
        importlib.import_module(VERBS[verb]).main(rest)
    except SystemExit as exc:
        if not isinstance(exc.code, str):  # argparse's own exits, a verb's exit status
            raise
        print(f"force-envs {verb}: error: {exc.code}", file=sys.stderr)
        raise SystemExit(1) from None
    except USER_ERRORS as exc:
        if debug:
            raise
        print(f"force-envs {verb}: error: {_message(exc)} (--debug shows the traceback)", file=sys.stderr)
        raise SystemExit(1) from None
