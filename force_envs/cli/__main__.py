"""``python -m force_envs.cli VERB ...``: the same as ``force-envs VERB ...``."""

from force_envs.cli import main

main()
