"""The residual's deviation-penalised SAC (:mod:`policies.rl.regularized_sac`) against SB3's SAC."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

sb3 = pytest.importorskip("stable_baselines3")
th = pytest.importorskip("torch")

from stable_baselines3.common.logger import Logger  # noqa: E402

from policies.rl.bc import set_log_std, zero_mean_output  # noqa: E402
from policies.rl.regularized_sac import RegularizedSAC  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    """One torch thread, as every RL run here (on 2 shared cores two threads made SB3's updates ~4x slower)."""
    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)


def _parameters(model) -> dict[str, np.ndarray]:
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


def test_zero_penalty_is_sb3_sac_update_for_update():
    """Same seed, same env, 80 steps of which 60 with an update (automatic entropy, two gradient steps every
    other step): every parameter of the policy (actor, critics, targets) and the entropy coefficient equal SB3's
    SAC's bit for bit."""
    kwargs = {
        "seed": 3,
        "learning_starts": 20,
        "batch_size": 32,
        "train_freq": 2,
        "gradient_steps": 2,
        "policy_kwargs": {"net_arch": [32, 32]},
    }
    stock = sb3.SAC("MlpPolicy", gym.make("Pendulum-v1"), **kwargs).learn(80)
    ours = RegularizedSAC("MlpPolicy", gym.make("Pendulum-v1"), deviation_penalty=0.0, **kwargs).learn(80)
    assert ours._n_updates == stock._n_updates == 60
    a, b = _parameters(stock), _parameters(ours)
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert th.equal(stock.log_ent_coef, ours.log_ent_coef)
    with pytest.raises(ValueError, match="deviation_penalty"):
        RegularizedSAC("MlpPolicy", gym.make("Pendulum-v1"), deviation_penalty=-1.0)


def _residual_agent(penalty: float) -> RegularizedSAC:
    """A residual-style agent (zero mean head, narrow fixed exploration, small fixed entropy) on a replay buffer
    whose reward is mostly what the base earns (1 per step) plus a small gain from the residual (0.1 a): as for a
    residual on a working base, |Q| is large against dQ/da, and the young critic's slope in a is mostly its error."""
    env = gym.make("Pendulum-v1")
    model = RegularizedSAC(
        "MlpPolicy",
        env,
        seed=0,
        learning_starts=0,
        batch_size=64,
        ent_coef=0.001,
        deviation_penalty=penalty,
        policy_kwargs={"net_arch": [32, 32]},
    )
    zero_mean_output(model)
    set_log_std(model, -2.0)
    model.set_logger(Logger(folder=None, output_formats=[]))
    rng = np.random.default_rng(0)
    for _ in range(256):
        obs, next_obs = rng.normal(size=(2, 1, 3)).astype(np.float32)
        action = rng.uniform(-1.0, 1.0, size=(1, 1)).astype(np.float32)  # SB3 stores actions scaled to [-1, 1]
        model.replay_buffer.add(obs, next_obs, action, 1.0 + 0.1 * action[:, 0], np.zeros(1), [{}])
    return model


def test_deviation_penalty_keeps_the_residual_smaller():
    """The same agent, buffer and minibatches, 150 updates: without the penalty the actor follows the critic to a
    large residual (measured mean square 0.51); with beta = 0.4 it stays near the base (0.009), and the penalty is
    logged."""
    magnitudes = {}
    for beta in (0.0, 0.4):
        model = _residual_agent(beta)
        model.train(gradient_steps=150, batch_size=64)
        obs = th.as_tensor(model.replay_buffer.observations[:256, 0])
        with th.no_grad():
            magnitudes[beta] = float(model.actor(obs, deterministic=True).pow(2).mean())
        logged = model.logger.name_to_value["train/deviation_penalty"]
        assert (logged > 0.0) == (beta > 0.0)
    assert magnitudes[0.0] > 0.1  # the critic did pull the unpenalised actor away from zero
    assert magnitudes[0.4] < 0.1 * magnitudes[0.0]
