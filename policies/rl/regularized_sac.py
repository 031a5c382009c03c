"""SB3's SAC with a deviation penalty in the actor loss (TD3+BC, Fujimoto & Gu 2021 [1]_), and the actor's learning
rate scaled relative to the critics'. The residual agent (:mod:`policies.rl.residual`) uses it: its base is the
action 0, so the penalty keeps the residual small where the critic's gradient is not worth a correction, instead of
the actor following the critic's extrapolation away from the base once thawed (the drift that model selection only
hid, docs/design.md "RL warm starts").

SB3's actor loss, with ``a~ ~ pi(.|s)`` reparameterised and ``alpha`` the entropy coefficient, is
``E_s[alpha log pi(a~|s) - min_i Q_i(s, a~)]``. :class:`RegularizedSAC` adds the penalty:

.. math::

    L_\\pi = \\mathbb{E}_s\\left[\\alpha \\log \\pi(\\tilde a|s) - \\min_i Q_i(s, \\tilde a)\\right]
        + \\beta\\, \\overline{|Q|}\\; \\mathbb{E}_s\\left[\\tfrac{1}{d} \\lVert \\mu_\\pi(s) \\rVert^2\\right]

with ``mu_pi(s) = tanh(mean(s))`` the actor's deterministic action (what evaluation runs; penalising the sampled
action instead would also shrink the fixed exploration), ``d`` the action dimension and ``mean|Q|`` the batch mean
of ``|min_i Q_i(s, a~)|``, detached. That is TD3+BC's normalisation [1]_ (eq. 5: ``pi = argmax E[lambda Q(s, pi(s))
- (pi(s) - a)^2]``, ``lambda = alpha_TD3BC / mean|Q|``, ``alpha_TD3BC = 2.5``) divided through by ``lambda`` so that
SB3's own terms stay as they are: ``beta = 1 / alpha_TD3BC`` is dimensionless (the penalty of a full-bound residual
on every axis is ``beta`` times the batch's mean ``|Q|``, whatever the reward's scale), and ``beta = 0`` runs SB3's
update exactly (``tests/test_rl_training.py`` compares the parameters after a few updates).

What is overridden, and why:

- :meth:`RegularizedSAC.train`: SB3 2.9.2's ``SAC.train`` line for line, except the actor loss (plus logging the
  penalty). SB3 computes the loss inline in the update loop and offers no hook for an extra actor term; patching
  the actor's forward or its optimiser instead would add the term behind SB3's back. Re-check the copy against
  ``stable_baselines3/sac/sac.py`` when SB3 is upgraded (constraints.txt pins 2.9.2; the test catches drift).
- :meth:`RegularizedSAC._update_learning_rate`: SB3 sets one learning rate for every optimiser at each update;
  the actor's is then scaled by ``actor_lr_scale`` (the residual's slow actor).

References
----------
.. [1] Fujimoto, S., Gu, S. S. (2021). A Minimalist Approach to Offline Reinforcement Learning. NeurIPS 34.
   arXiv:2106.06860.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.utils import polyak_update
from torch.nn import functional as F


class RegularizedSAC(SAC):
    """SB3's SAC whose actor loss adds ``deviation_penalty`` (``beta``) times the batch's mean ``|Q|`` times the
    mean squared deterministic action (module docstring), and whose actor learns at ``actor_lr_scale`` times the
    schedule's rate. Every other argument is SB3's; ``deviation_penalty=0, actor_lr_scale=1`` is SB3's SAC."""

    def __init__(self, *args: Any, deviation_penalty: float = 0.0, actor_lr_scale: float = 1.0, **kwargs: Any) -> None:
        if not (np.isfinite(deviation_penalty) and deviation_penalty >= 0.0):
            raise ValueError(f"deviation_penalty must be a finite number >= 0, got {deviation_penalty!r}")
        if not (np.isfinite(actor_lr_scale) and actor_lr_scale > 0.0):
            raise ValueError(f"actor_lr_scale must be a finite number > 0, got {actor_lr_scale!r}")
        self.deviation_penalty = float(deviation_penalty)
        self.actor_lr_scale = float(actor_lr_scale)
        super().__init__(*args, **kwargs)

    def _update_learning_rate(self, optimizers) -> None:
        super()._update_learning_rate(optimizers)
        for group in self.actor.optimizer.param_groups:
            group["lr"] = self.lr_schedule(self._current_progress_remaining) * self.actor_lr_scale

    def actor_loss(
        self, observations: Any, log_prob: th.Tensor, min_qf_pi: th.Tensor, ent_coef: th.Tensor
    ) -> tuple[th.Tensor, float]:
        """SB3's actor loss plus the deviation penalty (module docstring); also the penalty's value."""
        loss = (ent_coef * log_prob - min_qf_pi).mean()
        if self.deviation_penalty == 0.0:
            return loss, 0.0
        q_scale = min_qf_pi.abs().mean().detach()
        penalty = self.deviation_penalty * q_scale * self.actor(observations, deterministic=True).pow(2).mean()
        return loss + penalty, penalty.item()

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        # SB3 2.9.2's SAC.train, but for the actor loss (self.actor_loss) and the penalty's log entry.
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers += [self.ent_coef_optimizer]
        self._update_learning_rate(optimizers)

        ent_coef_losses, ent_coefs = [], []
        actor_losses, critic_losses, penalties = [], [], []

        for gradient_step in range(gradient_steps):
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
            if self.use_sde:
                self.actor.reset_noise()
            actions_pi, log_prob = self.actor.action_log_prob(replay_data.observations)
            log_prob = log_prob.reshape(-1, 1)

            ent_coef_loss = None
            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                ent_coef = th.exp(self.log_ent_coef.detach())
                assert isinstance(self.target_entropy, float)
                ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
                ent_coef_losses.append(ent_coef_loss.item())
            else:
                ent_coef = self.ent_coef_tensor
            ent_coefs.append(ent_coef.item())
            if ent_coef_loss is not None and self.ent_coef_optimizer is not None:
                self.ent_coef_optimizer.zero_grad()
                ent_coef_loss.backward()
                self.ent_coef_optimizer.step()

            with th.no_grad():
                next_actions, next_log_prob = self.actor.action_log_prob(replay_data.next_observations)
                next_q_values = th.cat(self.critic_target(replay_data.next_observations, next_actions), dim=1)
                next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
                next_q_values = next_q_values - ent_coef * next_log_prob.reshape(-1, 1)
                target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values

            current_q_values = self.critic(replay_data.observations, replay_data.actions)
            critic_loss = 0.5 * sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            q_values_pi = th.cat(self.critic(replay_data.observations, actions_pi), dim=1)
            min_qf_pi, _ = th.min(q_values_pi, dim=1, keepdim=True)
            actor_loss, penalty = self.actor_loss(replay_data.observations, log_prob, min_qf_pi, ent_coef)
            actor_losses.append(actor_loss.item())
            penalties.append(penalty)
            self.actor.optimizer.zero_grad()
            actor_loss.backward()
            self.actor.optimizer.step()

            if gradient_step % self.target_update_interval == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/ent_coef", np.mean(ent_coefs))
        self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        self.logger.record("train/deviation_penalty", np.mean(penalties))
        if len(ent_coef_losses) > 0:
            self.logger.record("train/ent_coef_loss", np.mean(ent_coef_losses))
