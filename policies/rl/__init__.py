"""Warm starts for RL from demonstrations and LfD policies: demo transitions in an RL action mode and replay-buffer
seeding (:mod:`policies.rl.demos`)."""

from policies.rl.demos import demo_transitions, seed_replay_buffer

__all__ = ["demo_transitions", "seed_replay_buffer"]
