"""RL warm starts: demos resampled to the agent's rate, the residual wrapper, symmetric sampling, BC, the CLIs."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import force_envs  # noqa: F401
from policies.experiments import cached_dataset
from policies.protocol import rollout
from policies.rl.demos import agent_env_kwargs, replay_demos
from policies.rl.resample import agent_stride, force_equivalent_target, resample_actions
from policies.rl.residual import RESIDUAL_DIM, ResidualBounds, ResidualWrapper
from policies.rl.setup import rl_task
from tests.observations import KeyLog

sb3 = pytest.importorskip("stable_baselines3")

BUTTON = rl_task("button")


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    """One torch thread, as every RL run here (on 2 shared cores two threads made SB3's updates ~4x slower)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def data_root(shared_datasets):
    return shared_datasets


@pytest.fixture(scope="module")
def button_demos(data_root):
    return cached_dataset(data_root, "button", "floating", 2, 0, quiet=True)


@pytest.fixture(scope="module")
def button_base(button_demos):
    spec = BUTTON.spec
    return spec.fit({key: button_demos for key in spec.datasets}, seed=0)


def test_agent_stride_must_divide_the_demo_rate():
    assert agent_stride(125.0, 25.0) == 5 and agent_stride(500.0, 25.0) == 20
    with pytest.raises(ValueError, match="divide"):
        agent_stride(125.0, 20.0)


def test_force_equivalent_target_balances_the_measured_force():
    # 10 N pushing the tool up (+z) at 1500 N/m: the target sits 6.67 mm below the TCP.
    target = force_equivalent_target(np.array([0.4, 0.0, 0.1]), np.array([0.0, 0.0, 10.0]), np.full(3, 1500.0))
    np.testing.assert_allclose(target, [0.4, 0.0, 0.1 - 10.0 / 1500.0])


def test_resampled_demos_reproduce_the_demo_motion_at_the_agent_rate(button_demos):
    """Button demos (100 Hz, kinesthetic) replayed as 25 Hz delta-pose actions: the TCP stays within 2 mm RMS of
    the demonstrated one at every agent step (measured 0.5 mm) and every replay clicks the button as the demo did."""
    env = gym.make(BUTTON.spec.task_env_id, **agent_env_kwargs(button_demos, "delta_pose"))
    replay = replay_demos(env, button_demos, "delta_pose")
    assert max(replay.tracking_rmse_m) < 0.002
    assert all(replay.success)
    n = sum(int(np.ceil(len(ep.rewards) / 4)) for ep in button_demos.iterate_episodes())
    assert len(replay.transitions["actions"]) <= n
    assert np.all(np.abs(replay.transitions["actions"]) <= 1.0)
    assert not any(k.startswith("priv_") for k in replay.transitions["obs"])


def test_resampling_without_the_force_term_presses_less(button_demos):
    """The force-equivalent target is what makes the push: the demo's pushing steps lead the target below the
    TCP (negative z action) more than its motion alone does."""
    ep = next(button_demos.iterate_episodes())
    actions = resample_actions(ep.observations, ep.infos, "delta_pose", 100.0)
    no_force = {**ep.observations, "wrench_world": np.zeros_like(ep.observations["wrench_world"])}
    motion_only = resample_actions(no_force, ep.infos, "delta_pose", 100.0)
    assert actions[:, 2].min() < motion_only[:, 2].min() - 0.1


def _executed_actions(env: gym.Env) -> tuple[gym.Env, list]:
    log: list = []

    class Log(gym.Wrapper):
        def step(self, action):
            log.append(np.array(action, copy=True))
            return self.env.step(action)

    return Log(env), log


def test_zero_residual_is_the_base_policy_bit_for_bit(button_demos, button_base):
    kwargs = {**agent_env_kwargs(button_demos, "impedance", button_base.control_hz), "max_episode_seconds": 3.0}
    plain, plain_log = _executed_actions(gym.make(BUTTON.spec.task_env_id, **kwargs))
    expected = rollout(plain, button_base, seed=5)
    inner, inner_log = _executed_actions(gym.make(BUTTON.spec.task_env_id, **kwargs))
    env = ResidualWrapper(inner, button_base)
    obs, _ = env.reset(seed=5)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(np.zeros(RESIDUAL_DIM, dtype=np.float32))
        done = terminated or truncated
    assert len(inner_log) == len(plain_log) == expected.steps
    np.testing.assert_array_equal(np.stack(inner_log), np.stack(plain_log))
    assert info["is_success"] == expected.info["is_success"]
    # a non-zero residual changes the commands, within its bounds
    command = plain_log[50]
    moved = env.corrected(command, np.ones(RESIDUAL_DIM))
    np.testing.assert_allclose(moved[:3] - command[:3], env.bounds.pos_m, rtol=1e-5)
    np.testing.assert_allclose(moved[18:21] - command[18:21], env.bounds.force_n, rtol=1e-5)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(RESIDUAL_DIM, np.nan))
    with pytest.raises(ValueError, match="force_n"):
        ResidualBounds(force_n=-1.0)
    with pytest.raises(ValueError, match="cost"):
        ResidualWrapper(inner, button_base, cost=float("nan"))


class _Spy:
    """``base`` with every observation key it is given and reads logged (:class:`tests.observations.KeyLog`)."""

    def __init__(self, base) -> None:
        self.base, self.given, self.seen = base, set(), set()
        self.control, self.control_hz = base.control, base.control_hz

    def reset(self, seed=None):
        self.base.reset(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.given |= set(observation)
        return self.base.predict(KeyLog(observation, self.seen), state, episode_start, deterministic)


def test_nothing_privileged_reaches_the_agent_or_the_base(button_demos, button_base):
    kwargs = {
        **agent_env_kwargs(button_demos, "impedance", button_base.control_hz),
        "privileged": True,
        "max_episode_seconds": 0.5,
    }
    spy = _Spy(button_base)
    env = ResidualWrapper(gym.make(BUTTON.spec.task_env_id, **kwargs), spy)
    assert not any(k.startswith("priv_") for k in env.observation_space.spaces)
    obs, _ = env.reset(seed=0)
    assert any(k.startswith("priv_") for k in env.unwrapped.observation_space.spaces)  # the env has them
    obs, *_ = env.step(np.zeros(RESIDUAL_DIM))
    assert "base_command" in obs and not any(k.startswith("priv_") for k in obs)
    assert env.observation_space.contains({k: np.asarray(v) for k, v in obs.items()})
    assert spy.seen and not any(k.startswith("priv_") for k in spy.given | spy.seen)


def test_symmetric_sampling_draws_half_of_each_batch_from_the_demos():
    from policies.rl.buffers import SymmetricReplayBuffer

    obs_space = gym.spaces.Dict({"x": gym.spaces.Box(-1, 1, (2,))})
    act_space = gym.spaces.Box(-1, 1, (1,))
    buffer = SymmetricReplayBuffer(200, obs_space, act_space, device="cpu", demo_size=50)
    one = {"x": np.zeros((1, 2), np.float32)}
    demos = {
        "obs": {"x": np.zeros((20, 2))},
        "next_obs": {"x": np.zeros((20, 2))},
        "actions": np.zeros((20, 1)),
        "rewards": np.ones(20),
        "dones": np.zeros(20, bool),
    }
    assert buffer.add_demos(demos) == 20
    assert float(buffer.sample(16).rewards.sum()) == 16  # no experience yet: all from the demos
    for _ in range(100):
        buffer.add(one, one, np.zeros((1, 1)), np.zeros(1), np.zeros(1), [{}])
    batch = buffer.sample(64)
    assert batch.rewards.shape == (64, 1) and float(batch.rewards.sum()) == 32
    assert batch.observations["x"].shape == (64, 2)


def test_behaviour_cloning_fits_the_demo_actions(button_demos):
    from policies.rl.bc import behaviour_clone

    env = gym.make(BUTTON.spec.task_env_id, **agent_env_kwargs(button_demos, "delta_pose"))
    replay = replay_demos(env, button_demos, "delta_pose")
    model = sb3.SAC("MultiInputPolicy", env, seed=0, buffer_size=100, policy_kwargs={"net_arch": [32, 32]})
    losses = behaviour_clone(
        model, replay.transitions["obs"], replay.transitions["actions"], gradient_steps=150, log_std=-2.0
    )
    assert losses[-1] < 0.5 * losses[0]
    assert np.allclose(model.actor.log_std.bias.detach().numpy(), -2.0)


def test_model_selection_prefers_success_then_the_lower_metric_and_nan_is_worst():
    from policies.rl.training import selection_score

    peg = rl_task("peg_in_hole")

    def score(success: float, time_s: float) -> tuple[float, float]:
        return selection_score(peg, {"success_rate": success, "completion_time_s": time_s})

    assert score(0.6, 20.0) > score(0.4, 10.0)  # success first
    assert score(0.6, 12.0) > score(0.6, 15.0)  # then the faster
    assert score(0.0, 30.0) > score(0.0, float("nan"))  # no successes: no completion time, the worst


def test_bc_warm_start_trains_from_replayed_demos(button_demos):
    """A short bc run: the demos replay successfully in the agent's env, the curve has a point at 0 and every
    ``eval_every`` steps, and the JSON object has train.py's keys (the residual's start is checked against the LfD
    policy in the rl-compare test)."""
    from policies.rl.training import SACSettings, train_agent

    settings = SACSettings(bc_gradient_steps=300, burn_in_steps=20)
    out = train_agent(
        BUTTON, "bc", button_demos, steps=60, seed=0, eval_every=30, eval_episodes=1, settings=settings, quiet=True
    ).to_json()
    assert {"task", "method", "seed", "steps", "agent_hz", "wall_s", "curve", "final"} <= set(out)
    assert [r["env_steps"] for r in out["curve"]] == [0, 30, 60]
    measured = ["success_rate", *BUTTON.metrics]
    assert list(BUTTON.metrics)[0] == "rmse_force_n"  # the Button's main metric: seed 003 Table II's force RMSE
    assert set(out["curve"][0]) == {
        "env_steps",
        "train_success_rate",
        *measured,
        *(f"validation_{k}" for k in measured),
    }
    # final: the test-episode evaluation of the validation-best model; final_last: the last model's
    picked = next(r for r in out["curve"] if r["env_steps"] == out["details"]["selected_env_steps"])
    assert out["final"] == {k: picked[k] for k in measured}
    assert out["details"]["final_last"]["success_rate"] == out["curve"][-1]["success_rate"]
    assert out["details"]["demo_replay_success_rate"] == 1.0
    assert out["details"]["bc_loss_first_last"][1] < out["details"]["bc_loss_first_last"][0]


def test_train_cli_writes_the_contract_and_refuses_to_overwrite(button_demos, data_root, tmp_path):
    from force_envs.cli import train

    root = next(p for p in data_root.iterdir() if p.is_dir() and p.name.startswith("button-floating-2ep-"))
    out = tmp_path / "r.json"
    argv = [
        "--task",
        "button",
        "--method",
        "scratch",
        "--data",
        str(root),
        "--steps",
        "40",
        "--eval-every",
        "40",
        "--eval-episodes",
        "1",
        "--quiet",
        "--json",
        str(out),
        "--out",
        str(tmp_path / "ckpt"),
    ]
    train.main(argv)
    data = json.loads(out.read_text())
    assert data["method"] == "scratch" and data["agent_hz"] == 25.0 and len(data["curve"]) == 2
    assert (tmp_path / "ckpt.zip").exists()
    with pytest.raises(SystemExit, match="overwrite"):
        train.main(argv)


def test_rl_compare_runs_methods_beside_the_lfd_policy_and_the_teacher_and_resumes(
    button_demos, data_root, tmp_path, monkeypatch
):
    from force_envs.cli import rl_compare
    from policies.rl import compare

    trained = []
    train = compare._train
    monkeypatch.setattr(compare, "_train", lambda c, m, s, base: trained.append((m, s)) or train(c, m, s, base))
    out = tmp_path / "c.json"
    argv = [
        "--task",
        "button",
        "--methods",
        "scratch",
        "residual",
        "--seeds",
        "1",
        "--steps",
        "30",
        "--eval-every",
        "30",
        "--eval-episodes",
        "1",
        "--demos",
        "2",
        "--robot",
        "floating",
        "--data",
        str(data_root),
        "--out",
        str(tmp_path / "runs"),
        "--workers",
        "1",
        "--quiet",
        "--json",
        str(out),
        "--plots",
        str(tmp_path),
    ]
    rl_compare.main(argv)
    data = json.loads(out.read_text())
    assert {"task", "runs", "lfd", "teacher"} <= set(data)
    assert [(r["method"], r["seed"]) for r in data["runs"]] == [("scratch", 0), ("residual", 0)]
    residual = data["runs"][1]
    assert residual["curve"][0]["success_rate"] == data["lfd"]["success_rate"]  # a zero residual is the base
    assert residual["curve"][0]["rmse_force_n"] == data["lfd"]["rmse_force_n"]
    assert (tmp_path / "rl_button.png").exists() and (tmp_path / "runs" / "button-residual-seed0.json").exists()
    with pytest.raises(SystemExit, match="overwrite"):
        rl_compare.main(argv)
    # resume: the same comparison again reads both runs back; with scratch's run file gone (as if the comparison
    # had stopped before it finished), only scratch trains; a comparison with other settings is refused
    assert trained == [("scratch", 0), ("residual", 0)]
    again = rl_compare.main(argv[:-4])  # without --json and --plots
    assert trained == [("scratch", 0), ("residual", 0)] and again["runs"] == data["runs"]
    (tmp_path / "runs" / "button-scratch-seed0.json").unlink()
    resumed = rl_compare.main(argv[:-4])
    assert trained[2:] == [("scratch", 0)] and resumed["runs"][1] == data["runs"][1]
    with pytest.raises(SystemExit, match="other settings"):
        rl_compare.main([*argv[:7], "--steps", "40", *argv[9:-4]])
    assert len(trained) == 3


def test_the_base_is_fitted_from_every_recording_its_fit_reads():
    iron = rl_task("iron")
    assert iron.spec.datasets == ("iron_positional", "iron")
    with pytest.raises(ValueError, match="missing \\['iron_positional'\\]"):
        iron.fit_base({"iron": object()})
