"""The one contract every task policy follows (the shape of SB3's ``PolicyPredictor``), and its rollout.

A task policy is the skill a paper learns from demonstrations, packaged to run on one env:

* ``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)`` on **one
  unbatched** observation (the env's ``Dict`` observation as a mapping of arrays). ``state`` is the policy's own
  recurrent state (``None`` starts an episode); ``episode_start`` true also starts one. The action lies in the
  env's action space for :attr:`control` (the env validates it).
* ``control``: the ``gym.make(..., control=...)`` action mode it acts in; ``control_hz``: the rate (Hz).
* ``to_arrays() -> dict[str, np.ndarray]`` / ``from_arrays(arrays)``: its fitted state for
  :func:`policies.save` / :func:`policies.load` (``.npz``, no pickle).

Policies read only public observation keys (never ``priv_*``) and never the simulator (``env.unwrapped``): a robot
at run time has its sensors, not the scene. ``tests/test_policy_registry.py`` runs every registered policy on a
wrapped env with the privileged keys removed to guard that. Random draws (e.g. seed 000's controllers A-C) go
through a generator the policy seeds in :meth:`TaskPolicy.reset`, called by :func:`rollout` with the episode's
seed, so an episode replays bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from force_envs.stepping import step_until_done

if TYPE_CHECKING:
    from stable_baselines3.common.type_aliases import PolicyPredictor

Observation = Mapping[str, np.ndarray]


@runtime_checkable
class TaskPolicy(Protocol):
    """A fitted skill policy for one task (see the module docstring)."""

    @property
    def control(self) -> str:
        """The env action mode it acts in (``"impedance"``, ``"delta_pose"``, ...)."""

    @property
    def control_hz(self) -> float:
        """The control rate it was built for (Hz)."""

    def predict(
        self,
        observation: Observation,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """One control step on one unbatched observation: ``(action, new state)``."""

    def reset(self, seed: int | None = None) -> None:
        """Start an episode: reseed the policy's own random generator (no-op for deterministic policies)."""

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The fitted state as flat numpy arrays (for :func:`policies.save`)."""


def public_observation(observation: Observation) -> dict[str, np.ndarray]:
    """``observation`` without the privileged ``priv_*`` keys (what a policy may read)."""
    return {k: v for k, v in observation.items() if not k.startswith("priv_")}


@dataclass
class Episode:
    """One finished rollout: the final ``info`` (the task's metrics), the number of steps, and what
    ``on_step`` collected (one entry per step it returned non-``None``)."""

    info: dict[str, Any]
    steps: int
    trace: list[Any] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return bool(self.info.get("is_success", False))


def rollout(
    env: gym.Env,
    policy: TaskPolicy | PolicyPredictor,
    seed: int | None = None,
    options: Mapping[str, Any] | None = None,
    on_step: Callable[[Observation, dict[str, Any]], Any] | None = None,
) -> Episode:
    """Run ``policy`` on ``env`` for one episode from ``env.reset(seed=seed, options=options)``.

    The policy sees :func:`public_observation` of each observation; ``on_step(obs, info)`` (optional) sees the
    full observation and info after every step, for metrics the experiment computes (the policy never does).
    The loop ends on ``terminated or truncated``. Any SB3 ``PolicyPredictor`` (e.g. a trained ``SAC``) runs too:
    ``reset(seed)`` is called on a :class:`TaskPolicy` only (a predictor has none).
    """
    obs, _ = env.reset(seed=seed, options=None if options is None else dict(options))
    if isinstance(policy, TaskPolicy):
        policy.reset(seed)
    trace: list[Any] = []
    state: Any = None

    def act(k: int, observation: Observation) -> np.ndarray:
        nonlocal state
        action, state = policy.predict(public_observation(observation), state=state, episode_start=k == 0)
        return action

    def log(observation: Observation, info: dict[str, Any]) -> None:
        item = on_step(observation, info)
        if item is not None:
            trace.append(item)

    _, info, steps = step_until_done(env, act, obs, None if on_step is None else log)
    return Episode(dict(info), steps, trace)
