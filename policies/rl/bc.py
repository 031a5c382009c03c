"""Behaviour cloning on stable-baselines3's own SAC actor, and a critic burn-in before fine-tuning.

SB3 has no BC; its maintainers recommend a short supervised loop on the policy network (SB3 issue #27, the
rl-baselines3-zoo "pretraining" notebook); ``imitation`` 1.0.1 is not an option (it pins gymnasium ~=0.29 and
stable-baselines3 ~=2.2.1). :func:`behaviour_clone` regresses the actor's deterministic action ``tanh(mu(s))`` on the
demo actions (mean squared error; demo actions are clipped to +-0.999 so ``tanh`` can reach them) and then sets
the actor's log-std head to a state-independent ``log_std`` so that fine-tuning starts from a narrow policy around
the clone. :func:`critic_burn_in` then trains the critics on the demos with the actor frozen, so that the first
actor updates of SAC follow a critic that has seen the demos instead of a random one (which would pull the clone
away on its first steps). A residual agent gets the same burn-in online (:func:`freeze_actor` for its first steps,
``policies.rl.training``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.logger import Logger


def behaviour_clone(
    model: Any,
    observations: dict[str, np.ndarray],
    actions: np.ndarray,
    gradient_steps: int = 3000,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    log_std: float = -2.0,
    seed: int = 0,
) -> list[float]:
    """Fit ``model.actor`` (an SB3 SAC) to ``(observations, actions)``; return the loss every 100 steps.

    Args:
        model: the SB3 ``SAC`` whose actor is trained in place.
        observations: per observation key, ``(N, ...)`` arrays (the keys of the model's observation space).
        actions: ``(N, A)`` demo actions in [-1, 1].
        gradient_steps: Adam steps on minibatches drawn with replacement.
        batch_size: minibatch size.
        learning_rate: Adam's step size.
        log_std: the actor's log standard deviation after cloning (pre-tanh units).
        seed: minibatch draws.
    """
    actor = model.actor
    keys = list(model.observation_space.spaces)
    obs = {k: th.as_tensor(np.asarray(observations[k]), dtype=th.float32, device=model.device) for k in keys}
    target = th.as_tensor(np.clip(actions, -0.999, 0.999), dtype=th.float32, device=model.device)
    optimiser = th.optim.Adam(actor.parameters(), lr=learning_rate)
    rng = np.random.default_rng(seed)
    losses = []
    actor.set_training_mode(True)
    for step in range(gradient_steps):
        idx = th.as_tensor(rng.integers(0, len(target), size=batch_size), device=model.device)
        mean, _, _ = actor.get_action_dist_params({k: v[idx] for k, v in obs.items()})
        loss = th.nn.functional.mse_loss(th.tanh(mean), target[idx])
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        if step % 100 == 0 or step == gradient_steps - 1:
            losses.append(loss.item())
    set_log_std(model, log_std)
    return losses


def set_log_std(model: Any, log_std: float) -> None:
    """Make the SAC actor's log-std head output ``log_std`` everywhere (zero weights, constant bias)."""
    with th.no_grad():
        model.actor.log_std.weight.zero_()
        model.actor.log_std.bias.fill_(log_std)


def zero_mean_output(model: Any) -> None:
    """Make the SAC actor's mean head output 0 everywhere (a residual agent starts as the base policy)."""
    with th.no_grad():
        model.actor.mu.weight.zero_()
        model.actor.mu.bias.zero_()


def freeze_actor(model: Any, frozen: bool = True) -> None:
    """Freeze (or thaw) the SAC actor's parameters: while frozen, SAC's updates train only the critics, their
    targets and the entropy coefficient (the actor's optimiser has no gradients to apply)."""
    for p in model.actor.parameters():
        p.requires_grad_(not frozen)


def critic_burn_in(model: Any, gradient_steps: int, batch_size: int | None = None) -> None:
    """Run ``gradient_steps`` of SAC's update on the model's replay buffer with the actor frozen."""
    if model.replay_buffer.size() == 0:
        raise ValueError("critic burn-in needs transitions in the replay buffer")
    if not hasattr(model, "logger"):  # SB3 sets its logger up in learn(); SAC.train records its losses through it
        model.set_logger(Logger(folder=None, output_formats=[]))
    freeze_actor(model)
    try:
        model.train(gradient_steps=gradient_steps, batch_size=batch_size or model.batch_size)
    finally:
        freeze_actor(model, False)
