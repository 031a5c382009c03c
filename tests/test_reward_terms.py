"""Every task's reward (Gymnasium's v5 convention, as ``reacher_v5``): its weights and thresholds are documented
plain-float constructor keywords that pass through ``gym.make`` and ``EnvSpec`` JSON and are validated, and each
reward term is in the step ``info`` as ``reward_<term>``, the terms summing to the reward exactly."""

from __future__ import annotations

import importlib
import inspect

import gymnasium as gym
import pytest
from gymnasium.envs.registration import EnvSpec

import force_envs

NAMES = sorted(force_envs.TASKS)


def _module_and_class(name: str) -> tuple[object, type]:
    module, cls = force_envs.TASKS[name].split(":")
    mod = importlib.import_module(module)
    return mod, getattr(mod, cls)


def _reward_keywords(name: str) -> dict[str, float]:
    """The task's ``reward_*`` constructor keywords and their defaults."""
    params = inspect.signature(_module_and_class(name)[1].__init__).parameters.values()
    return {p.name: p.default for p in params if p.name.startswith("reward_")}


def _terms(info: dict) -> dict[str, float]:
    return {k: v for k, v in info.items() if k.startswith("reward_")}


def _random_steps(env: gym.Env, steps: int = 30):
    """(reward, info) of ``steps`` random actions from seed 0, resetting at an episode end."""
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(steps):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        yield reward, info
        if terminated or truncated:
            env.reset()


@pytest.mark.parametrize("name", NAMES)
def test_reward_keywords_are_documented_plain_floats(name):
    keywords = _reward_keywords(name)
    assert keywords, f"{name}: no reward_* keywords"
    doc = _module_and_class(name)[0].__doc__
    for key, default in keywords.items():
        assert type(default) is float, key
        assert f"``{key}``" in doc, f"{name}: {key} is not in its module docstring"


@pytest.mark.parametrize("name", NAMES)
def test_terms_in_info_sum_to_the_reward_exactly(name):
    env = gym.make(f"force_envs/{name}-v0", robot="floating")
    doc = _module_and_class(name)[0].__doc__
    keys = None
    for reward, info in _random_steps(env):
        terms = _terms(info)
        assert terms and sum(terms.values()) == reward
        keys = keys or set(terms)
        assert set(terms) == keys  # the same terms every step
    for key in keys:
        assert f"``{key}``" in doc, f"{name}: term {key} is not in its module docstring"


@pytest.mark.parametrize("name", NAMES)
def test_every_term_is_weighted_by_a_keyword(name):
    """With every weight (and Button's clicked potential) at 0 every term, hence the reward, is 0."""
    zero = {k: 0.0 for k in _reward_keywords(name) if k.endswith(("_weight", "_potential"))}
    env = gym.make(f"force_envs/{name}-v0", robot="floating", **zero)
    for reward, info in _random_steps(env, 15):
        assert reward == 0.0 and all(v == 0.0 for v in _terms(info).values())


@pytest.mark.parametrize("name", NAMES)
def test_keywords_flow_through_gym_make_and_spec_json(name):
    keywords = {k: 2.0 * v for k, v in _reward_keywords(name).items()}
    env = gym.make(f"force_envs/{name}-v0", robot="floating", **keywords)
    again = gym.make(EnvSpec.from_json(env.spec.to_json()))
    for key, value in keywords.items():
        assert getattr(again.unwrapped.task, key) == value
        assert getattr(env.unwrapped.task, key) == value


@pytest.mark.parametrize("name", NAMES)
def test_bad_reward_values_raise_naming_the_keyword(name):
    cls = _module_and_class(name)[1]
    for key in _reward_keywords(name):
        for bad in (float("nan"), float("inf"), -1.0):
            with pytest.raises(ValueError, match=key):
                cls(**{key: bad})
        for bad in ("1", True, None):
            with pytest.raises(TypeError, match=key):
                cls(**{key: bad})
