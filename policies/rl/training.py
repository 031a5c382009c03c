"""One RL run: SAC from scratch or warm-started (BC, RLPD-style demo replay, residual on the LfD policy), with a
learning curve of deterministic evaluations. ``force-envs train`` is its command line; ``force-envs rl-compare``
runs methods x seeds of it.

Methods (all stable-baselines3 SAC, same agent rate, network sizes, batch, update schedule and evaluation episodes):

====================== =============================================================================================
``scratch``            stock SAC: uniform-random warm-up of :attr:`SACSettings.learning_starts` steps, automatic
                       entropy.
``bc``                 the actor behaviour-cloned on the demos at the agent's rate (:mod:`policies.rl.bc`), the demos
                       kept in the replay buffer, a critic burn-in on them with the actor frozen, then SAC from the
                       clone (no random warm-up).
``demo_replay``        RLPD (Ball et al. 2023): symmetric sampling, half of each batch from the demos
                       (:mod:`policies.rl.buffers`), LayerNorm critics (:mod:`policies.rl.networks`), update-to-data
                       ratio :attr:`SACSettings.utd` times the others'; random initialisation and warm-up as
                       ``scratch``.
``residual``           SAC on :class:`policies.rl.residual.ResidualWrapper` around the task's LfD policy: the actor's
                       mean head zeroed (the agent starts as the base), a narrow fixed exploration (log-std
                       :attr:`SACSettings.residual_log_std`) and a fixed small entropy coefficient, no random
                       warm-up; the actor is frozen for the first :attr:`SACSettings.residual_burn_in` steps while
                       the critics learn, then learns slowly (:attr:`SACSettings.residual_actor_lr_scale`) with a
                       deviation penalty toward the base in its loss (:mod:`policies.rl.regularized_sac`, weight
                       :attr:`SACSettings.residual_beta`). docs/design.md "RL warm starts": stock SAC's random
                       warm-up and automatic entropy wrecked the base.
``residual_nopenalty`` the ablation: ``residual`` without the deviation penalty (``beta = 0``).
====================== =============================================================================================

The agent's env is the demos' env (robot and variant from the dataset), ``delta_pose`` at ``agent_hz`` (the residual
methods: ``impedance`` at the base's rate inside the wrapper). Evaluation: ``eval_episodes`` deterministic episodes on
env seeds ``EVAL_SEED + i`` and the base policy's evaluation reset options ``i`` (Polish's held-out paths), the same
for every method and seed: the learning curve's ``success_rate`` and metrics.

Model selection (SB3's ``EvalCallback`` keeps its best model the same way): every curve point also runs
``eval_episodes`` validation episodes on other seeds, ``VALIDATION_SEED + i``, and reset options ``i +
eval_episodes`` (other held-out Polish paths), and the run keeps the parameters with the best validation score
(success rate, then the task's first metric, lower is better; a strict improvement replaces the kept model). The
run's ``final`` is the curve point of the kept model, i.e. its evaluation on the evaluation episodes, which played
no part in choosing it; ``details["final_last"]`` is the last model's. A residual run that never beats its base on
the validation episodes therefore ends as the base.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from policies.evaluation import Evaluation
from policies.progress import progress
from policies.protocol import TaskPolicy, rollout
from policies.rl.demos import DemoReplay, replay_demos, seed_replay_buffer
from policies.rl.resample import AGENT_HZ
from policies.rl.residual import ResidualWrapper
from policies.rl.setup import RLTask
from policies.tasks.card import higher_is_better

METHODS = ("scratch", "bc", "demo_replay", "residual", "residual_nopenalty")
#: The methods that train a residual on the task's LfD policy (they need a base policy).
RESIDUAL_METHODS = ("residual", "residual_nopenalty")
#: The agent's action mode for the non-residual methods (the RL default of the envs).
AGENT_CONTROL = "delta_pose"
#: Evaluation episodes use env seeds EVAL_SEED + i (held out from training, which seeds from the run's seed).
EVAL_SEED = 10_000
#: Model-selection episodes use env seeds VALIDATION_SEED + i (disjoint from the evaluation and training seeds).
VALIDATION_SEED = 20_000


@dataclass(frozen=True)
class SACSettings:
    """SAC settings per method (SB3 defaults otherwise: lr 3e-4, tau 0.005, gamma 0.99).

    Networks of 2 x 128 for every method (SB3: 2 x 256): on one core an update costs ~60 % of SB3's default, which
    is what fits 4 methods x 3 tasks on 2 cores. The update schedule (``batch_size``, ``train_freq``,
    ``gradient_steps``, ``fused_adam``) is set for wall time at equal learning (numbers below).
    """

    net_arch: tuple[int, ...] = (128, 128)
    batch_size: int = 256
    train_freq: int = 4  #: env steps between SAC updates (SB3's ``train_freq``)
    gradient_steps: int = 2  #: gradient steps per update (scratch, bc, residual; demo_replay: :attr:`utd`)
    fused_adam: bool = True  #: torch's fused Adam kernel for the actor and critics (same algorithm)
    learning_starts: int = 1000  #: scratch and demo_replay: uniform-random steps before the first update
    bc_gradient_steps: int = 3000
    bc_log_std: float = -2.0  #: the clone's exploration after BC (pre-tanh std 0.14)
    burn_in_steps: int = 2000  #: critic updates on the demos before bc fine-tuning
    demo_fraction: float = 0.5  #: RLPD's symmetric sampling
    #: demo_replay's gradient steps per env step (RLPD uses up to 20 with an ensemble; 2 fits 2 cores)
    utd: float = 1.0
    residual_log_std: float = -2.0  #: pre-tanh std 0.14 of the bounds: enough spread for the critic to see actions
    residual_ent_coef: float = 0.001
    residual_burn_in: int = 2000  #: env steps with the actor frozen (the residual stays at zero mean)
    #: the residual actor's learning rate relative to the critics': Adam moves a zeroed mean head to saturation
    #: within ~500 steps at the full 3e-4 (Button: 1.0 -> 0.0 success right after the burn-in), and at 0.1x Button
    #: still fell to 0.4-0.8 within 10k steps (without the residual cost)
    residual_actor_lr_scale: float = 0.03
    #: ``residual``'s deviation penalty beta (dimensionless): the actor loss adds beta x the batch's mean |Q| x the
    #: mean squared deterministic residual (:mod:`policies.rl.regularized_sac`; TD3+BC's lambda = alpha / mean|Q|
    #: with beta = 1 / alpha). 0.4 is TD3+BC's alpha = 2.5, the value its paper uses on every D4RL task.
    residual_beta: float = 0.4


class Greedy:
    """An SB3 model as a deterministic ``PolicyPredictor`` (SB3's ``predict`` defaults to sampling)."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        return self.model.predict(observation, state=state, episode_start=episode_start, deterministic=True)


def make_agent_env(
    rl: RLTask, dataset: Any, method: str, agent_hz: float = AGENT_HZ, base: TaskPolicy | None = None
) -> gym.Env:
    """The env the agent of ``method`` acts in, with the task's reset options applied (kept across resets)."""
    if method not in RESIDUAL_METHODS:
        return rl.make_env(dataset, AGENT_CONTROL, agent_hz)
    if base is None:
        raise ValueError(f"method {method!r} needs a base policy")
    return ResidualWrapper(rl.make_env(dataset, "impedance", base.control_hz), base, agent_hz)


def evaluate(policy: Any, env: gym.Env, rl: RLTask, episodes: int, validation: bool = False) -> dict[str, float]:
    """``success_rate`` and the task's main metrics (mean over finite values) over the evaluation episodes, or over
    the validation episodes (module docstring) with ``validation``."""
    spec = rl.spec
    seed, first = (VALIDATION_SEED, episodes) if validation else (EVAL_SEED, 0)
    infos = []
    for i in range(episodes):
        options = spec.reset_options(first + i) if spec.reset_options is not None else None
        infos.append(rollout(env, policy, seed=seed + i, options=options).info)
    ev = Evaluation.of(infos)
    return {"success_rate": ev.success_rate, **{k: ev.metrics.get(v, math.nan) for k, v in rl.metrics.items()}}


def selection_score(rl: RLTask, validation: dict[str, float]) -> tuple[float, float]:
    """The model-selection score of a validation result (larger is better): (success rate, the task's first metric
    signed by its direction, :func:`policies.tasks.card.higher_is_better`; a NaN metric, e.g. a completion time
    with no success, counts as the worst)."""
    key = next(iter(rl.metrics))
    metric = validation[key]
    if not math.isfinite(metric):
        return validation["success_rate"], -math.inf
    return validation["success_rate"], metric if higher_is_better(key) else -metric


def learning_curve_callback(
    evaluate_now: Callable[[], dict[str, float]],
    validate_now: Callable[[], tuple[dict[str, float], tuple[float, float]]],
    snapshot: Callable[[], Any],
    every: int,
    total: int,
    quiet: bool,
):
    """An SB3 callback: a tqdm bar (ETA) over ``total`` steps; every ``every`` env steps (and by ``add_row(0)``
    before training) a curve row ``{"env_steps", **evaluate_now(), "train_success_rate", "validation_<key>"...}``:
    the share of training episodes that ended in success since the previous row (NaN if none ended) and the
    validation metrics of ``validate_now() -> (metrics, score)``. ``best`` holds (score, row index, ``snapshot()``,
    the model's parameters) of the strictly best score so far.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class LearningCurve(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[dict[str, float]] = []
            self.best: tuple[tuple[float, float], int, Any] | None = None
            self._ended: list[bool] = []
            self.bar = progress(range(total), desc="train", quiet=quiet)

        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done:
                    self._ended.append(bool(info.get("is_success", False)))
            self.bar.update(1)
            if self.num_timesteps % every == 0 or self.num_timesteps == total:
                self.add_row(self.num_timesteps)
            return True

        def add_row(self, steps: int) -> None:
            train = float(np.mean(self._ended)) if self._ended else math.nan
            self._ended = []
            row = {"env_steps": int(steps), **evaluate_now(), "train_success_rate": train}
            validation, score = validate_now()
            row.update({f"validation_{k}": v for k, v in validation.items()})
            if self.best is None or score > self.best[0]:
                self.best = (score, len(self.rows), snapshot())
            self.rows.append(row)
            self.bar.set_postfix(success=f"{row['success_rate']:.2f}")

        def _on_training_end(self) -> None:
            self.bar.close()

    return LearningCurve()


def thaw_actor_callback(at_step: int):
    """An SB3 callback that freezes the actor when training starts and thaws it after ``at_step`` env steps."""
    from stable_baselines3.common.callbacks import BaseCallback

    from policies.rl.bc import freeze_actor

    class ThawActor(BaseCallback):
        def _on_training_start(self) -> None:
            freeze_actor(self.model, at_step > 0)

        def _on_step(self) -> bool:
            if self.num_timesteps == at_step:
                freeze_actor(self.model, False)
            return True

    return ThawActor()


def make_model(
    method: str, env: gym.Env, demos: DemoReplay | None, steps: int, seed: int, settings: SACSettings
) -> tuple[Any, dict[str, Any]]:
    """The SB3 SAC of ``method``, warm-started as the module docstring says; also what the warm start did."""
    from stable_baselines3 import SAC

    from policies.rl.bc import behaviour_clone, critic_burn_in, set_log_std, zero_mean_output
    from policies.rl.buffers import SymmetricReplayBuffer
    from policies.rl.networks import LayerNormSACPolicy
    from policies.rl.regularized_sac import RegularizedSAC

    s = settings
    n_demo = 0 if demos is None else len(demos.transitions["actions"])
    common = {
        "env": env,
        "seed": seed,
        "verbose": 0,
        "batch_size": s.batch_size,
        "buffer_size": steps + n_demo + 1,
        "train_freq": s.train_freq,
        "gradient_steps": s.gradient_steps,
        "policy_kwargs": {"net_arch": list(s.net_arch), "optimizer_kwargs": {"fused": s.fused_adam}},
    }
    notes: dict[str, Any] = {}
    if method == "scratch":
        return SAC("MultiInputPolicy", learning_starts=s.learning_starts, **common), notes
    if method in RESIDUAL_METHODS:
        beta = s.residual_beta if method == "residual" else 0.0
        model = RegularizedSAC(
            "MultiInputPolicy",
            learning_starts=0,
            ent_coef=s.residual_ent_coef,
            deviation_penalty=beta,
            actor_lr_scale=s.residual_actor_lr_scale,
            **common,
        )
        zero_mean_output(model)
        set_log_std(model, s.residual_log_std)
        return model, notes
    if demos is None:
        raise ValueError(f"method {method!r} needs demos")
    if method == "demo_replay":
        model = SAC(
            LayerNormSACPolicy,
            learning_starts=s.learning_starts,
            replay_buffer_class=SymmetricReplayBuffer,
            replay_buffer_kwargs={"demo_fraction": s.demo_fraction, "demo_size": n_demo + 1},
            **{**common, "gradient_steps": round(s.utd * s.train_freq)},
        )
        notes["demo_transitions"] = model.replay_buffer.add_demos(demos.transitions)
        return model, notes
    if method == "bc":
        model = SAC("MultiInputPolicy", learning_starts=0, **common)
        notes["demo_transitions"] = seed_replay_buffer(model.replay_buffer, demos.transitions)
        losses = behaviour_clone(
            model,
            demos.transitions["obs"],
            demos.transitions["actions"],
            gradient_steps=s.bc_gradient_steps,
            log_std=s.bc_log_std,
            seed=seed,
        )
        notes["bc_loss_first_last"] = [losses[0], losses[-1]]
        critic_burn_in(model, s.burn_in_steps)
        return model, notes
    raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")


@dataclass
class TrainResult:
    """``train.py``'s JSON contract (docs/design.md "Result files") plus run details."""

    task: str
    method: str
    seed: int
    steps: int
    agent_hz: float
    wall_s: float
    curve: list[dict[str, float]]
    final: dict[str, float]
    details: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def train_agent(
    rl: RLTask,
    method: str,
    dataset: Any,
    steps: int,
    seed: int = 0,
    eval_every: int = 5000,
    eval_episodes: int = 5,
    agent_hz: float = AGENT_HZ,
    base: TaskPolicy | None = None,
    checkpoint: Path | None = None,
    settings: SACSettings | None = None,
    quiet: bool = False,
) -> TrainResult:
    """Train ``method`` for ``steps`` agent steps on ``rl``'s task (see the module docstring).

    Args:
        rl: the task's RL settings.
        method: one of :data:`METHODS`.
        dataset: the teacher demos (Minari); they define the robot and variant, and the warm starts use them.
        steps: env steps (agent steps) of training.
        seed: SAC's and the training env's seed.
        eval_every: env steps between curve rows (plus one at 0 and one at the end).
        eval_episodes: deterministic evaluation episodes per row.
        agent_hz: the agent's rate (Hz).
        base: the residual's LfD policy (when ``None``, fitted from ``dataset`` with its registered fit, which
            must read no other recording: :meth:`RLTask.fit_base`).
        checkpoint: where to save the SB3 model (``.zip``; the kept, validation-best parameters), or ``None``.
        settings: SAC settings (default :class:`SACSettings`).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")
    if steps < 1 or eval_every < 1 or eval_episodes < 1:
        raise ValueError("steps, eval_every and eval_episodes must be >= 1")
    settings = settings or SACSettings()
    t0 = time.perf_counter()
    if method in RESIDUAL_METHODS and base is None:
        base = rl.fit_base({rl.task: dataset}, seed)  # a fit that reads other recordings too needs them: pass base
    env = make_agent_env(rl, dataset, method, agent_hz, base)
    eval_env = make_agent_env(rl, dataset, method, agent_hz, base)
    demos = None
    details: dict[str, Any] = {"robot": dataset.spec.env_spec.kwargs.get("robot", "jaco")}
    if method in ("bc", "demo_replay"):
        demos = replay_demos(make_agent_env(rl, dataset, method, agent_hz), dataset, AGENT_CONTROL, agent_hz)
        details["demo_replay_success_rate"] = float(np.mean(demos.success))
        details["demo_tracking_rmse_m"] = float(np.mean(demos.tracking_rmse_m))
    model, notes = make_model(method, env, demos, steps, seed, settings)
    details.update(notes)
    evaluate_now = lambda: evaluate(Greedy(model), eval_env, rl, eval_episodes)  # noqa: E731

    def validate_now() -> tuple[dict[str, float], tuple[float, float]]:
        validation = evaluate(Greedy(model), eval_env, rl, eval_episodes, validation=True)
        return validation, selection_score(rl, validation)

    snapshot = lambda: copy.deepcopy(model.policy.state_dict())  # noqa: E731
    curve = learning_curve_callback(evaluate_now, validate_now, snapshot, eval_every, steps, quiet)
    curve.add_row(0)
    callbacks = [curve] + ([thaw_actor_callback(settings.residual_burn_in)] if method in RESIDUAL_METHODS else [])
    model.learn(total_timesteps=steps, callback=callbacks)
    _, best_row, best_params = curve.best
    model.policy.load_state_dict(best_params)
    if checkpoint is not None:
        checkpoint.parent.mkdir(parents=True, exist_ok=True)
        model.save(checkpoint)
        details["model"] = str(checkpoint.with_suffix(".zip"))
    test_keys = ["success_rate", *rl.metrics]
    final = {k: curve.rows[best_row][k] for k in test_keys}
    details["selected_env_steps"] = curve.rows[best_row]["env_steps"]
    details["final_last"] = {k: curve.rows[-1][k] for k in test_keys}
    details["settings"] = asdict(settings)
    return TrainResult(rl.task, method, seed, steps, agent_hz, time.perf_counter() - t0, curve.rows, final, details)
