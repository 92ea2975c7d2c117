"""Finite communication range (SPEC 2 option): groups, relayed target knowledge, explored views."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import auv_hunt_env
from auv_hunt_env import HuntConfig
from auv_hunt_env.sensing import ExploredMap, comm_groups

TARGET = (30.0, 60.0)
# AUV 0 senses the target (10 m away); AUV 1 is 18 m from AUV 0; AUV 2 is 18 m from AUV 1; AUV 3 is far away.
STARTS = ((30.0, 50.0), (48.0, 50.0), (66.0, 50.0), (110.0, 110.0))


def _config(**kw):
    base = dict(n_auvs=4, n_targets=1, auv_starts=STARTS, target_starts=(TARGET,), obstacles=(), n_obstacles=0,
                target_speed=0.0, target_wander_speed=0.0, max_cycles=20, capture_count=3, comm_range=20.0)
    return HuntConfig(**{**base, **kw})


def _decode(env, obs, agent):
    return env.unwrapped.observation_layout("pursuers").decode(obs[agent])


def test_groups_follow_chains_of_links_and_skip_broken_auvs():
    pos = np.array(STARTS)
    working = np.ones(4, bool)
    assert comm_groups(pos, working, 20.0).tolist() == [0, 0, 0, 3]
    assert comm_groups(pos, working, 17.9).tolist() == [0, 1, 2, 3]  # every hop is 18 m
    working[1] = False  # the relay in the middle breaks down: the chain splits
    assert comm_groups(pos, working, 20.0).tolist() == [0, 1, 2, 3]
    assert comm_groups(pos, np.ones(4, bool), np.inf).tolist() == [0, 0, 0, 0]


def test_target_knowledge_is_relayed_along_the_chain_only():
    env = auv_hunt_env.parallel_env(_config())
    obs, _ = env.reset(seed=0)
    for agent, knows in (("auv_0", True), ("auv_1", True), ("auv_2", True), ("auv_3", False)):
        t = _decode(env, obs, agent)["targets"][0]
        assert bool(t[0]) is knows, agent
        if knows:  # the relative position is exact: the target seen now, relayed instantly
            me = np.array(STARTS[int(agent[-1])])
            np.testing.assert_allclose(t[2:4] * 120.0, np.array(TARGET) - me, atol=1e-5)
        else:
            assert not t.any()
    assert env.unwrapped.knowledge.found[0]  # found by the team (some AUV sensed it)


def test_shorter_range_keeps_the_target_from_the_far_end_of_the_chain():
    env = auv_hunt_env.parallel_env(_config(comm_range=17.9))
    obs, _ = env.reset(seed=0)
    assert [bool(_decode(env, obs, f"auv_{i}")["targets"][0, 0]) for i in range(4)] == [True, False, False, False]


def test_teammates_out_of_contact_read_as_zeros():
    env = auv_hunt_env.parallel_env(_config())
    obs, _ = env.reset(seed=0)
    mates = _decode(env, obs, "auv_0")["teammates"]  # rows: auv_1, auv_2, auv_3
    assert mates[0, 0] == 1.0 and mates[1, 0] == 1.0
    np.testing.assert_allclose(mates[0, 1:3] * 120.0, np.subtract(STARTS[1], STARTS[0]), atol=1e-5)
    assert not mates[2].any()
    unlimited = auv_hunt_env.parallel_env(_config(comm_range=None))
    obs, _ = unlimited.reset(seed=0)
    assert _decode(unlimited, obs, "auv_0")["teammates"][2, 0] == 1.0


def test_explored_views_pool_when_groups_join():
    cfg = _config()
    m = ExploredMap(cfg, np.zeros((0, 3)), auv_hunt_env.geometry.PolygonSet.build([]), n_views=2)
    pos = np.array([[15.0, 15.0], [100.0, 100.0]])
    working = np.ones(2, bool)
    apart = np.array([0, 1])
    m.mark_views(pos, working, apart, apart)
    m.mark(pos)
    views = m.coarse_views()
    assert views[0].sum() > 0 and views[1].sum() > 0
    assert not (views[0] > 0)[views[1] > 0].any()  # each view holds only its own corner
    joined = np.array([0, 0])
    m.mark_views(pos, working, joined, apart)
    np.testing.assert_array_equal(m.coarse_views()[0], m.coarse_views()[1])
    np.testing.assert_array_equal(m.coarse_views()[0], m.coarse.reshape(-1))  # the union is the team's map


def test_explored_view_of_an_isolated_auv_misses_the_others_cells():
    env = auv_hunt_env.parallel_env(_config())
    obs, _ = env.reset(seed=0)
    near = _decode(env, obs, "auv_0")["explored"]
    far = _decode(env, obs, "auv_3")["explored"]
    team = env.unwrapped.explored.coarse
    assert far[-1, -1] > 0 and near[-1, -1] == 0  # only AUV 3 explored the top-right corner
    assert near[4, 2] > 0 and far[4, 2] == 0
    np.testing.assert_array_equal(np.maximum(near, far) > 0, team > 0)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), "far", True, 1e9])
def test_bad_comm_range_names_the_field(bad):
    with pytest.raises(ValueError, match="comm_range"):
        HuntConfig(comm_range=bad)


def test_api_and_replay_with_a_finite_range():
    parallel_api_test(auv_hunt_env.parallel_env("comparison", comm_range=25.0, max_cycles=60), num_cycles=60)

    def run():
        env = auv_hunt_env.parallel_env("two_targets", comm_range=25.0)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(0)
        out = []
        for _ in range(300):
            if not env.agents:
                break
            obs, rew, *_ = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
            out.append(np.concatenate([obs[a] for a in sorted(obs)]))
        return np.array(out)

    np.testing.assert_array_equal(run(), run())
