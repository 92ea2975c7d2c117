"""The native AEC env (`auv_hunt_env.env()`, `AUVHuntAEC`): turn by turn the same as PettingZoo's
`parallel_to_aec` of the parallel env, and the same episodes as the parallel env.
(PettingZoo's api_test, seed_test, max_cycles_test, render_test and state_test run on it in test_env_api.py.)"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest
from conftest import SeededPursuers, env_kwargs, first_diff, same
from pettingzoo.utils import parallel_to_aec

import auv_hunt_env
from auv_hunt_env import AUVHuntAEC

CASES = [
    ("comparison", "continuous", "pursuers", {}),  # collisions end episodes early (collision="fail")
    ("one_target", "discrete", "pursuers", {"max_cycles": 30}),  # truncation
    ("breakdown", "continuous", "all", {"breakdowns": ((1, 2.0), (3, 5.0)), "collision": "penalty",
                                         "max_cycles": 40}),  # agent death mid-episode
    ("two_targets", "discrete", "targets", {"collision": "penalty", "max_cycles": 50}),
    ("one_target", "continuous", "targets", {"max_cycles": 20}),  # a single agent: every turn is a cycle
    ("dynamic_obstacle", "continuous", "all", {"breakdown_rate": 0.02, "collision": "penalty", "max_cycles": 60}),
]


def _action(config, rng):
    return int(rng.integers(9)) if config.action_type == "discrete" else rng.uniform(-1, 1, 2).astype(np.float32)


def _turns(env, seeds, turns_per_episode, action_seed=0):
    """Every turn's view of `env` (selection, agents, last(), the four dicts) over episodes of `seeds`;
    the episodes are cut after `turns_per_episode` turns (a reset in mid-episode) or end on their own."""
    rng = np.random.default_rng(action_seed)
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        for _, agent in zip(range(turns_per_episode), env.agent_iter()):
            obs, rew, term, trunc, info = env.last()
            out.append((agent, list(env.agents), obs, rew, term, trunc, info, dict(env.rewards),
                        dict(env._cumulative_rewards), dict(env.terminations), dict(env.truncations),
                        {a: dict(i) for a, i in env.infos.items()}))
            env.step(None if term or trunc else _action(env.unwrapped.config, rng))
        out.append(("end", list(env.agents), env.state()))
    return out


@pytest.mark.parametrize("scenario,action_type,learners,extra", CASES)
def test_same_turns_as_parallel_to_aec(scenario, action_type, learners, extra):
    kw = env_kwargs(scenario, action_type, learners, **extra)
    native = auv_hunt_env.env(**kw)
    assert isinstance(native, AUVHuntAEC)
    if learners == "targets":
        kw["pursuer_policy"] = SeededPursuers(action_type)
    wrapped = parallel_to_aec(auv_hunt_env.parallel_env(**kw))
    seeds, turns = (0, 1, 2), 4000
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a, b = _turns(native, seeds, turns), _turns(wrapped, seeds, turns)
    assert same(a, b), first_diff(a, b)
    assert sum(t[0] == "end" for t in a) == len(seeds)
    if extra.get("breakdowns"):
        assert any(t[0] != "end" and (t[4] or t[5]) and t[1] != [] for t in a), "no agent died mid-episode"


def test_same_episode_as_parallel_env():
    """Same seed and the same actions: the AEC env's cycles give the parallel env's steps."""
    kw = dict(scenario="breakdown", learners="all", breakdowns=((2, 3.0),), collision="penalty", max_cycles=80)
    aec, par = auv_hunt_env.env(**kw), auv_hunt_env.parallel_env(**kw)
    aec.reset(seed=3)
    obs, _ = par.reset(seed=3)
    rng = np.random.default_rng(1)
    cycles = 0
    while par.agents:
        assert same({a: aec.observe(a) for a in obs}, obs)  # obs also holds the agents done at the last step
        actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in par.agents}
        for a in par.agents:
            assert aec.agent_selection == a
            aec.step(actions[a])
        obs, rew, term, trunc, _ = par.step(actions)
        cycles += 1
        assert same(aec.rewards, rew) and same(aec.terminations, term) and same(aec.truncations, trunc)
        assert same({a: aec._cumulative_rewards[a] for a in rew}, rew)
        while aec.agents and (aec.terminations[aec.agent_selection] or aec.truncations[aec.agent_selection]):
            aec.step(None)  # dead steps
    assert cycles == 80 and not aec.agents
    assert same(aec.state(), par.state())
    assert aec.episode_stats() == par.episode_stats()


def test_order_enforcing_errors():
    env = auv_hunt_env.env("one_target")
    for name in ("agents", "rewards", "terminations", "truncations", "infos", "agent_selection", "num_agents"):
        with pytest.raises(AttributeError):
            getattr(env, name)
    for call in (lambda: env.step(None), lambda: env.observe("auv_0"), env.state, env.render, env.agent_iter):
        with pytest.raises(AssertionError, match="reset"):
            call()
    with pytest.raises(RuntimeError, match=r"call reset\(\) before snapshot\(\)"):  # not an AttributeError
        env.snapshot()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="auv_9"):
        env.action_space("auv_9")
    with pytest.raises(ValueError, match="agent 'auv_99' is not one of"):  # not a KeyError
        env.observe("auv_99")
    with pytest.raises(ValueError, match="auv_0"):  # the parallel env's action checks
        for _ in env.possible_agents:
            env.step(np.array([np.nan, 0.0]))


def test_parallel_env_attributes_and_pickle():
    env = auv_hunt_env.env("two_targets", max_cycles=10)
    assert env.config.n_auvs == 6 and env.observation_layout("pursuers").size == env.observation_space("auv_0").shape[0]
    assert env.unwrapped is env and str(env) == "auv_hunt_v0"
    env.reset(seed=5)
    for agent in env.agent_iter():
        env.step(None if any(env.last()[2:4]) else env.action_space(agent).sample())
    assert env.episode_stats()["steps"] == 10 and env.world is env.parallel_env.world
    clone = pickle.loads(pickle.dumps(env))
    assert clone.config == env.config
    a, b = _turns(env, (1,), 100), _turns(clone, (1,), 100)
    assert same(a, b), first_diff(a, b)
    with pytest.raises(AttributeError):
        env._no_such_attribute  # noqa: B018


def test_action_space_samples_as_gymnasium_box():
    """The continuous action space draws exactly what gymnasium's Box draws (values, dtype, generator state)."""
    from gymnasium import spaces

    ours = auv_hunt_env.parallel_env("one_target").action_space("auv_0")
    box = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
    assert isinstance(ours, spaces.Box) and ours == box and repr(ours) == repr(box)
    for seed in (0, 1, 12345):
        ours.seed(seed)
        box.seed(seed)
        a = np.array([ours.sample() for _ in range(2000)])
        b = np.array([box.sample() for _ in range(2000)])
        assert a.dtype == np.float32 and np.array_equal(a.view(np.uint32), b.view(np.uint32))
        assert ours.np_random.bit_generator.state == box.np_random.bit_generator.state
    clone = pickle.loads(pickle.dumps(ours))
    assert np.array_equal(clone.sample(), ours.sample())
