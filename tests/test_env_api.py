"""PettingZoo API conformance, bit-identical replay, pickling and hostile actions."""

from __future__ import annotations

import functools
import itertools
import pickle
import types
import warnings

import numpy as np
import pytest
from conftest import (
    ACTION_TYPES,
    LEARNERS,
    SCENARIO_NAMES,
    SeededPursuers,
    env_kwargs,
    first_diff,
    make_parallel,
    rollout,
    same,
    seeded_actions,
)
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
    state_test,
)

import auv_hunt_env
from auv_hunt_env import checks

ALL_COMBOS = list(itertools.product(SCENARIO_NAMES, ACTION_TYPES, LEARNERS))
# every scenario, every action type and every learners mode appear at least once
SUBSET = [(s, ACTION_TYPES[k % 2], LEARNERS[k % 3]) for k, s in enumerate(SCENARIO_NAMES)]


def _aec(scenario, action_type, learners, **kw):
    return auv_hunt_env.env(**env_kwargs(scenario, action_type, learners, **kw))


# PettingZoo test suite -------------------------------------------------------


@pytest.mark.parametrize("scenario,action_type,learners", ALL_COMBOS)
def test_pettingzoo_api(scenario, action_type, learners):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(_aec(scenario, action_type, learners, max_cycles=60), num_cycles=80)


@pytest.mark.parametrize("scenario,action_type,learners", ALL_COMBOS)
def test_pettingzoo_parallel_api(scenario, action_type, learners):
    parallel_api_test(make_parallel(scenario, action_type, learners, max_cycles=60), num_cycles=80)


@pytest.mark.parametrize("learners", LEARNERS)
def test_pettingzoo_api_with_agent_death(learners):
    """Early breakdowns: AUV agents die mid-episode (PettingZoo agent death) in both APIs."""
    kw = dict(breakdowns=((1, 2.0), (3, 5.0)), collision="penalty", max_cycles=40)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(_aec("breakdown", "continuous", learners, **kw), num_cycles=60)
    parallel_api_test(make_parallel("breakdown", "discrete", learners, **kw), num_cycles=60)


def test_pursuer_policy_sees_only_working_auvs():
    class Recorder(SeededPursuers):
        def act(self, observations):
            self.seen.append(sorted(observations))
            return super().act(observations)

    policy = Recorder()
    policy.seen = []
    env = auv_hunt_env.parallel_env("one_target", learners="targets", pursuer_policy=policy, breakdowns=((1, 1.0),),
                                    collision="penalty")
    env.reset(seed=0)
    for _ in range(4):
        env.step({"target_0": np.zeros(2, np.float32)})
    everyone = ["auv_0", "auv_1", "auv_2", "auv_3"]
    assert policy.seen == [everyone, everyone, ["auv_0", "auv_2", "auv_3"], ["auv_0", "auv_2", "auv_3"]]


@pytest.mark.parametrize("scenario,action_type,learners", SUBSET + [("breakdown", "continuous", "all")])
def test_pettingzoo_seed(scenario, action_type, learners):
    # breakdown_rate makes the env's own rng matter beyond the layout
    kw = dict(collision="penalty", breakdown_rate=0.01)
    seed_test(functools.partial(_aec, scenario, action_type, learners, **kw), num_cycles=150)
    parallel_seed_test(functools.partial(make_parallel, scenario, action_type, learners, **kw), num_cycles=150)


@pytest.mark.parametrize("scenario,action_type,learners", SUBSET)
def test_pettingzoo_max_cycles(scenario, action_type, learners):
    mod = types.SimpleNamespace(
        parallel_env=lambda max_cycles: make_parallel(scenario, action_type, learners, max_cycles=max_cycles),
        env=lambda max_cycles: _aec(scenario, action_type, learners, max_cycles=max_cycles),
    )
    max_cycles_test(mod)


@pytest.mark.parametrize("scenario,action_type,learners", SUBSET)
def test_pettingzoo_render(scenario, action_type, learners):
    render_test(lambda render_mode: _aec(scenario, action_type, learners, render_mode=render_mode))


@pytest.mark.parametrize("scenario,action_type,learners", SUBSET)
def test_pettingzoo_state(scenario, action_type, learners):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        state_test(_aec(scenario, action_type, learners), make_parallel(scenario, action_type, learners),
                   num_cycles=20)


@pytest.mark.parametrize("scenario", SCENARIO_NAMES)
def test_spaces_contain_outputs(scenario):
    env = make_parallel(scenario, "continuous", "all", collision="penalty")
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(1)
    checks.assert_none(checks.observations(env, obs) + checks.state(env), "reset")
    for k in range(40):
        before = env.agents
        out = env.step(seeded_actions(env, rng))
        checks.assert_none(checks.step_outputs(env, out, before) + checks.state(env), f"step {k}")
        if not env.agents:
            break


# bit-identical replay and pickling ---------------------------------------------

REPLAY_CASES = [
    ("comparison", "continuous", "all", {}),
    ("breakdown", "discrete", "pursuers", {"current": "vortex"}),
    ("dynamic_obstacle", "continuous", "targets", {"current": "shear"}),
]


@pytest.mark.parametrize("scenario,action_type,learners,extra", REPLAY_CASES)
def test_bit_identical_replay(scenario, action_type, learners, extra):
    kw = dict(collision="penalty", **extra)
    a = rollout(make_parallel(scenario, action_type, learners, **kw), seed=7, steps=1000, action_seed=3)
    b = rollout(make_parallel(scenario, action_type, learners, **kw), seed=7, steps=1000, action_seed=3)
    assert len(a) == 1001, "the episode ended before 1000 steps"
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        assert same(x, y), f"step {k}: {first_diff(x, y)}"
    c = rollout(make_parallel(scenario, action_type, learners, **kw), seed=8, steps=100, action_seed=3)
    assert not all(same(x, y) for x, y in zip(a, c, strict=False)), "a different seed gave the same episode"


def test_reset_same_seed_replays_on_same_instance():
    env = make_parallel("comparison", collision="penalty")
    a = rollout(env, seed=11, steps=200)
    rollout(env, seed=12, steps=50)
    b = rollout(env, seed=11, steps=200)
    assert same(a, b), first_diff(a, b)


@pytest.mark.parametrize("scenario,action_type,learners", [("comparison", "continuous", "pursuers"),
                                                          ("two_targets", "discrete", "targets")])
def test_pickle_round_trip(scenario, action_type, learners):
    env = make_parallel(scenario, action_type, learners, collision="penalty")
    rollout(env, seed=1, steps=30)  # a used env pickles too
    clone = pickle.loads(pickle.dumps(env))
    assert clone.config == env.config
    a, b = rollout(env, seed=5, steps=300), rollout(clone, seed=5, steps=300)
    assert same(a, b), first_diff(a, b)


# hostile actions -------------------------------------------------------------------


def _fresh(learners="pursuers", action_type="continuous", **kw):
    env = make_parallel("one_target", action_type, learners, collision="penalty", **kw)
    env.reset(seed=0)
    return env


def _zeros(env):
    return {a: (8 if env.config.action_type == "discrete" else np.zeros(2, np.float32)) for a in env.agents}


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.nan], np.array([np.nan, np.nan], np.float32)])
@pytest.mark.parametrize("agent", ["auv_0", "auv_3"])
def test_nan_action_names_agent(bad, agent):
    env = _fresh()
    acts = _zeros(env)
    acts[agent] = bad
    with pytest.raises(ValueError, match=agent):
        env.step(acts)


@pytest.mark.parametrize("bad", [[1.0], [1.0, 0.0, 0.0], 0.5, [[1.0, 0.0]], "ab", None, {"x": 1}])
def test_wrong_shape_action(bad):
    env = _fresh()
    acts = _zeros(env)
    acts["auv_2"] = bad
    with pytest.raises(ValueError, match="auv_2"):
        env.step(acts)


def test_missing_and_unknown_agents():
    env = _fresh()
    acts = _zeros(env)
    del acts["auv_1"]
    with pytest.raises(ValueError, match="auv_1"):
        env.step(acts)
    acts = _zeros(env)
    acts["auv_9"] = np.zeros(2)
    with pytest.raises(ValueError, match="auv_9"):
        env.step(acts)
    with pytest.raises(ValueError, match="target_0"):  # targets are not agents when pursuers learn
        env.step({**_zeros(env), "target_0": np.zeros(2)})
    with pytest.raises(ValueError, match="dict"):
        env.step([np.zeros(2)] * 4)


@pytest.mark.parametrize("value,direction", [
    ([np.inf, 0.0], (1.0, 0.0)),
    ([-np.inf, 0.0], (-1.0, 0.0)),
    ([np.inf, np.inf], (2 ** -0.5, 2 ** -0.5)),
    ([1e300, -1e300], (2 ** -0.5, -(2 ** -0.5))),
    ([0.0, 7.0], (0.0, 1.0)),
    ([1.0, 1.0], (2 ** -0.5, 2 ** -0.5)),
])
def test_inf_and_huge_actions_are_clipped(value, direction):
    env = _fresh()
    acts = _zeros(env)
    acts["auv_0"] = np.array(value)
    obs, *_ = env.step(acts)
    v = env.world.auv_vel[0]
    assert np.allclose(v, np.array(direction) * env.config.auv_speed, rtol=0, atol=1e-12)
    assert np.isclose(np.linalg.norm(v), env.config.auv_speed, rtol=0, atol=1e-12)
    phys = env.observation_layout().physical(obs["auv_0"])
    assert np.allclose(phys["velocity"], v, atol=1e-6)
    assert np.allclose(env.world.auv_vel[1:], 0.0)


@pytest.mark.parametrize("bad", [9, -1, 2.5, True, "3", None, np.array([1, 2]), [3]])
def test_discrete_out_of_range(bad):
    env = _fresh(action_type="discrete")
    acts = _zeros(env)
    acts["auv_1"] = bad
    with pytest.raises(ValueError, match="auv_1"):
        env.step(acts)


def test_discrete_accepts_numpy_integers():
    env = _fresh(action_type="discrete")
    env.step({"auv_0": np.int64(0), "auv_1": np.array(2), "auv_2": np.int32(4), "auv_3": 8})
    v = env.world.auv_vel
    s = env.config.auv_speed
    assert np.allclose(v, [[s, 0], [0, s], [-s, 0], [0, 0]], atol=1e-12)


def _bad_step(env, learners):
    acts = seeded_actions(env, np.random.default_rng(99))
    name = "target_0" if learners == "targets" else "auv_1"
    acts[name] = np.array([np.nan, 1.0]) if env.config.action_type == "continuous" else 11
    with pytest.raises(ValueError, match=name):
        env.step(acts)


@pytest.mark.parametrize("learners", LEARNERS)
@pytest.mark.parametrize("action_type", ACTION_TYPES)
def test_env_unharmed_after_bad_action(learners, action_type):
    """A rejected step changes nothing: the episode continues exactly as if it never happened."""
    def run(with_bad):
        env = make_parallel("dynamic_obstacle", action_type, learners, collision="penalty")
        env.reset(seed=4)
        rng = np.random.default_rng(5)
        out = []
        for k in range(60):
            if with_bad and k in (0, 17, 40):
                _bad_step(env, learners)
            out.append((*env.step(seeded_actions(env, rng)), env.state(), env.episode_stats()))
        return out

    a, b = run(False), run(True)
    assert same(a, b), first_diff(a, b)


def test_step_before_reset_and_after_end():
    env = make_parallel("one_target", max_cycles=2, capture_hold_steps=2)
    with pytest.raises(RuntimeError):
        env.step({})
    with pytest.raises(RuntimeError, match=r"call reset\(\) before snapshot\(\)"):
        env.snapshot()
    env.reset(seed=0)
    env.step(_zeros(env))
    *_, truncs, infos = env.step(_zeros(env))
    assert all(truncs.values()) and env.agents == []
    assert all("episode" in i for i in infos.values())
    with pytest.raises(RuntimeError):
        env.step({})


def test_pursuer_policy_bad_actions_raise():
    env = make_parallel("one_target", learners="targets", pursuer_policy=SeededPursuers(fixed=[np.nan, 0.0]))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="auv_0"):
        env.step({"target_0": np.zeros(2)})
