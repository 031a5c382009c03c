"""Teacher demos as agent transitions: resampled to the agent's rate, replayed in the agent's env, stored in a buffer.

:func:`replay_demos` takes each recorded episode, re-expresses it in the agent's action mode and rate
(:func:`policies.rl.resample.resample_actions`) and replays those actions in the agent's own env, reset with the
episode's recorded seed and options (``demos.recorder`` keeps them in the Minari metadata). The transitions are then
the agent env's own, with its observations and its rewards at its rate, not an approximation of them: a 125 Hz
reward summed over five steps would count the per-step shaping terms five times. :func:`seed_replay_buffer` adds
them to a stable-baselines3 ``DictReplayBuffer`` (DDPGfD / SACfD-style seeding; RLPD's symmetric sampling lives in
:mod:`policies.rl.buffers`). Only public observation keys are used.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from policies.protocol import public_observation
from policies.rl.resample import AGENT_HZ, resample_actions


@dataclass
class DemoReplay:
    """Demo transitions in the agent's env.

    Attributes:
        transitions: ``{"obs": {key: (N, ...)}, "next_obs": {...}, "actions": (N, A), "rewards": (N,),
            "dones": (N,)}``; ``dones`` only on terminations (a time-limit truncation bootstraps).
        tracking_rmse_m: per episode, RMS distance (m) between the replayed and the demonstrated TCP at the ends of
            the agent steps.
        success: per episode, whether the replay succeeded (the env's ``is_success`` at its last step).
    """

    transitions: dict[str, Any]
    tracking_rmse_m: list[float]
    success: list[bool]


def agent_env_kwargs(dataset: Any, control: str, agent_hz: float = AGENT_HZ) -> dict[str, Any]:
    """The ``gym.make`` keywords the dataset was recorded with (robot, variant), in the agent's ``control`` mode at
    ``agent_hz``: the agent's env is the demos' env, never a default that does not match it."""
    return {**dataset.spec.env_spec.kwargs, "control": control, "control_hz": float(agent_hz)}


def episode_resets(dataset: Any) -> list[tuple[int | None, dict | None]]:
    """Each episode's recorded reset ``(seed, options)`` from a Minari dataset's metadata."""
    meta = dataset.storage.get_episode_metadata(dataset.episode_indices)
    return [(m.get("seed"), m.get("options")) for m in meta]


def replay_demos(env: gym.Env, dataset: Any, control: str, agent_hz: float = AGENT_HZ) -> DemoReplay:
    """Replay every episode of ``dataset`` in ``env`` (the agent's env: ``control`` mode at ``agent_hz``, same robot
    and variant as the recording) with its resampled actions; see the module docstring."""
    record_hz = 1.0 / dataset.recover_environment().unwrapped.dt
    if abs(env.unwrapped.dt * agent_hz - 1.0) > 1e-9 or env.unwrapped.mode.name != control:
        raise ValueError(
            f"env runs {env.unwrapped.mode.name!r} at {1 / env.unwrapped.dt:g} Hz, not {control!r} at {agent_hz:g} Hz"
        )
    limits = env.unwrapped.mode.limits
    parts: list[dict[str, Any]] = []
    tracking, success = [], []
    for episode, (seed, options) in zip(dataset.iterate_episodes(), episode_resets(dataset), strict=True):
        if seed is None:
            raise ValueError(f"episode {episode.id} has no recorded reset seed: re-record the dataset")
        actions = resample_actions(episode.observations, episode.infos, control, record_hz, agent_hz, limits)
        stride = round(record_hz / agent_hz)
        demo_pos = np.asarray(episode.observations["tcp_pos"])
        obs, info = env.reset(seed=int(seed), options=dict(options) if options else None)
        obs = public_observation(obs)
        rows: dict[str, list] = {"obs": [], "next_obs": [], "actions": [], "rewards": [], "dones": []}
        errors = []
        for k, action in enumerate(actions):
            nxt, reward, terminated, truncated, info = env.step(action)
            nxt = public_observation(nxt)
            for key, value in zip(rows, (obs, nxt, action, reward, terminated), strict=True):
                rows[key].append(value)
            errors.append(np.linalg.norm(nxt["tcp_pos"] - demo_pos[min((k + 1) * stride, len(demo_pos) - 1)]))
            obs = nxt
            if terminated or truncated:
                break
        tracking.append(float(np.sqrt(np.mean(np.square(errors)))))
        success.append(bool(info.get("is_success", False)))
        parts.append(rows)
    if not parts:
        raise ValueError("the dataset has no episodes")
    stack = lambda key: {k: np.stack([o[k] for p in parts for o in p[key]]) for k in parts[0][key][0]}  # noqa: E731
    transitions = {
        "obs": stack("obs"),
        "next_obs": stack("next_obs"),
        "actions": np.stack([a for p in parts for a in p["actions"]]).astype(np.float32),
        "rewards": np.asarray([r for p in parts for r in p["rewards"]], dtype=np.float32),
        "dones": np.asarray([d for p in parts for d in p["dones"]], dtype=bool),
    }
    return DemoReplay(transitions, tracking, success)


def seed_replay_buffer(buffer: Any, transitions: dict[str, Any]) -> int:
    """Add ``transitions`` (from :func:`replay_demos`) to an SB3 ``DictReplayBuffer`` with one env; return the count.

    Observation keys the buffer does not know are dropped; a missing key raises ``KeyError``.
    """
    if not hasattr(buffer.observation_space, "spaces"):
        raise ValueError("seed_replay_buffer expects a DictReplayBuffer (Dict observations)")
    keys = list(buffer.observation_space.spaces)
    obs = {k: transitions["obs"][k] for k in keys}
    nxt = {k: transitions["next_obs"][k] for k in keys}
    for i in range(len(transitions["actions"])):
        buffer.add(
            {k: v[i : i + 1] for k, v in obs.items()},
            {k: v[i : i + 1] for k, v in nxt.items()},
            transitions["actions"][i : i + 1],
            transitions["rewards"][i : i + 1],
            transitions["dones"][i : i + 1],
            [{}],
        )
    return len(transitions["actions"])
