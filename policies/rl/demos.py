"""Warm starts for RL from recorded demonstrations: demo transitions in an RL action mode, and replay-buffer seeding.

The recorder (``demos.recorder``) stores, beside each step's executed action, the same motion re-expressed in the
``delta_pose`` and ``variable_impedance`` action modes (``infos["action_delta_pose"]``,
``infos["action_variable_impedance"]``) at the recording rate. :func:`demo_transitions` turns a dataset's episodes
into (obs, action, reward, next_obs, done) arrays in one of those modes; :func:`seed_replay_buffer` adds them to a
stable-baselines3 (Dict)ReplayBuffer, as in demonstration-seeded off-policy RL (DDPGfD / SACfD style). Only what
the dataset holds is used: robot-side observations, never privileged state.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

ACTION_KEYS = {"delta_pose": "action_delta_pose", "variable_impedance": "action_variable_impedance"}


def demo_transitions(episodes: Iterable[Any], control: str) -> dict[str, Any]:
    """Stack the transitions of Minari ``EpisodeData`` in action mode ``control``.

    Returns ``{"obs": {key: (N, ...)}, "next_obs": {key: (N, ...)}, "actions": (N, A), "rewards": (N,),
    "dones": (N,)}``, with ``dones`` true only on terminations (a time-limit truncation bootstraps).
    """
    if control not in ACTION_KEYS:
        raise ValueError(f"demonstrations are stored for {sorted(ACTION_KEYS)}, not {control!r}")
    key = ACTION_KEYS[control]
    obs, nxt, actions, rewards, dones = [], [], [], [], []
    for ep in episodes:
        if key not in ep.infos:
            raise ValueError(f"episode {ep.id} has no {key!r} in its infos (record with demos.recorder)")
        n = len(ep.rewards)
        obs.append({k: v[:n] for k, v in ep.observations.items()})
        nxt.append({k: v[1 : n + 1] for k, v in ep.observations.items()})
        actions.append(np.asarray(ep.infos[key][1 : n + 1], dtype=np.float32))  # infos[0] is the reset's
        rewards.append(np.asarray(ep.rewards, dtype=np.float32))
        dones.append(np.asarray(ep.terminations, dtype=bool))
    if not actions:
        raise ValueError("no episodes")
    stack = lambda parts: {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}  # noqa: E731
    return {
        "obs": stack(obs),
        "next_obs": stack(nxt),
        "actions": np.concatenate(actions),
        "rewards": np.concatenate(rewards),
        "dones": np.concatenate(dones),
    }


def seed_replay_buffer(buffer: Any, transitions: dict[str, Any]) -> int:
    """Add ``transitions`` (from :func:`demo_transitions`) to an SB3 replay buffer with one env; return the count.

    Observation keys the buffer does not know are dropped; a missing key raises ``KeyError``.
    """
    keys = list(buffer.observation_space.spaces) if hasattr(buffer.observation_space, "spaces") else None
    if keys is None:
        raise ValueError("seed_replay_buffer expects a DictReplayBuffer (Dict observations)")
    obs = {k: transitions["obs"][k] for k in keys}
    nxt = {k: transitions["next_obs"][k] for k in keys}
    n = len(transitions["actions"])
    for i in range(n):
        buffer.add(
            {k: v[i : i + 1] for k, v in obs.items()},
            {k: v[i : i + 1] for k, v in nxt.items()},
            transitions["actions"][i : i + 1],
            transitions["rewards"][i : i + 1],
            transitions["dones"][i : i + 1],
            [{}],
        )
    return n
