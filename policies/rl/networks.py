"""SAC critics with LayerNorm after every hidden layer, as RLPD (Ball et al. 2023, sec. 3.2: "LayerNorm mitigates
catastrophic overestimation" of Q on out-of-distribution actions when learning from offline data). SB3's
``ContinuousCritic`` has no such option; :class:`LayerNormSACPolicy` is SB3's ``MultiInputPolicy`` with its critics
rebuilt by SB3's own ``create_mlp(..., post_linear_modules=[nn.LayerNorm])``."""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import create_mlp
from stable_baselines3.sac.policies import MultiInputPolicy
from torch import nn


class LayerNormCritic(ContinuousCritic):
    """SB3's ``ContinuousCritic`` whose Q networks have a LayerNorm after each hidden linear layer."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        n_in = kwargs["features_dim"] + get_action_dim(self.action_space)
        self.q_networks = []
        for idx in range(self.n_critics):
            layers = create_mlp(
                n_in, 1, kwargs["net_arch"], kwargs.get("activation_fn", nn.ReLU), post_linear_modules=[nn.LayerNorm]
            )
            q_net = nn.Sequential(*layers)
            self.add_module(f"qf{idx}", q_net)
            self.q_networks.append(q_net)


class LayerNormSACPolicy(MultiInputPolicy):
    """SB3's SAC ``MultiInputPolicy`` with :class:`LayerNormCritic` critics."""

    def make_critic(self, features_extractor=None) -> LayerNormCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return LayerNormCritic(**critic_kwargs).to(self.device)
