"""RLPD's symmetric sampling (Ball et al. 2023, "Efficient Online Reinforcement Learning with Offline Data", sec. 3.1):
every training batch takes a fixed fraction (one half) from the demonstrations and the rest from the agent's own
experience. stable-baselines3 has no such buffer; this is a small ``DictReplayBuffer`` subclass holding a second
buffer for the demos, so SB3's SAC uses it unchanged (``replay_buffer_class=SymmetricReplayBuffer``).
"""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples

from policies.rl.demos import seed_replay_buffer


def _concat(a: Any, b: Any) -> Any:
    """Two batch fields (tensors, dicts of tensors, or ``None``) joined along the batch axis."""
    if a is None or b is None:
        return a if b is None else b
    if isinstance(a, dict):
        return {k: th.cat([a[k], b[k]]) for k in a}
    return th.cat([a, b])


class SymmetricReplayBuffer(DictReplayBuffer):
    """The agent's experience plus a separate demo buffer; :meth:`sample` draws ``round(demo_fraction * batch)`` of
    each batch from the demos (all of it while the agent has no experience yet, none when there are no demos).

    Args:
        buffer_size, observation_space, action_space, device, n_envs, optimize_memory_usage,
            handle_timeout_termination: as SB3's ``DictReplayBuffer`` (the agent's part).
        demo_fraction: the share of each batch drawn from the demos, in [0, 1] (RLPD: 0.5).
        demo_size: capacity of the demo buffer (transitions).
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space,
        action_space,
        device: Any = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        demo_fraction: float = 0.5,
        demo_size: int = 200_000,
    ) -> None:
        if not 0.0 <= demo_fraction <= 1.0:
            raise ValueError(f"demo_fraction must be in [0, 1], got {demo_fraction}")
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device,
            n_envs,
            optimize_memory_usage,
            handle_timeout_termination,
        )
        self.demo_fraction = demo_fraction
        self.demos = DictReplayBuffer(demo_size, observation_space, action_space, device, n_envs)

    def add_demos(self, transitions: dict[str, Any]) -> int:
        """Store demo ``transitions`` (:func:`policies.rl.demos.replay_demos`) in the demo buffer; return the count."""
        return seed_replay_buffer(self.demos, transitions)

    def demo_count(self, batch_size: int) -> int:
        """How many of a ``batch_size`` batch come from the demos."""
        if self.demos.size() == 0:
            return 0
        if self.size() == 0:
            return batch_size
        return int(round(self.demo_fraction * batch_size))

    def sample(self, batch_size: int, env=None) -> DictReplayBufferSamples:
        n_demo = self.demo_count(batch_size)
        parts = []
        if n_demo:
            parts.append(self.demos.sample(n_demo, env))
        if batch_size - n_demo:
            parts.append(super().sample(batch_size - n_demo, env))
        if len(parts) == 1:
            return parts[0]
        return DictReplayBufferSamples(*(_concat(a, b) for a, b in zip(*parts, strict=True)))
