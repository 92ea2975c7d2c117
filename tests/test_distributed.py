"""Decentralised scripted teams: finite comm_range hunts, global sharing equals the centralised code, merge rules."""

from types import SimpleNamespace

import numpy as np
import pytest

import auv_hunt_env
import baselines
from baselines.policies.scripted.assignment import TaskAssigner
from baselines.policies.scripted.distributed import Decentralised, Roster, comm_components
from baselines.policies.scripted.ipf import IPF
from baselines.policies.scripted.merge import CONSTANT, PER_AUV, SPECIAL, TEAM, clone, merge
from baselines.policies.scripted.pf import PF
from baselines.policies.scripted.pso import PSO

CLASSES = {"ipf": IPF, "pf": PF, "pso": PSO}


def _play(env, policies, seed, steps):
    """Feed every policy the same observations (the first one's actions step the env); the per-policy actions."""
    obs, _ = env.reset(seed=seed)
    for p in policies:
        p.reset(seed=seed)
    out = [[] for _ in policies]
    for _ in range(steps):
        if not env.agents:
            break
        acts = [p.act(obs) for p in policies]
        for o, a in zip(out, acts):
            o.append(a)
        obs, *_ = env.step({a: acts[0][a] for a in env.agents})
        obs = {a: obs[a] for a in env.agents}
    return out


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for k in x:
            assert np.array_equal(np.asarray(x[k]), np.asarray(y[k])), k


def test_finite_comm_range_no_longer_freezes():
    env = auv_hunt_env.parallel_env("comparison", comm_range=30.0, max_cycles=300)
    pol = baselines.make("ipf", config=env.config)
    obs, _ = env.reset(seed=1)
    pol.reset(seed=1)
    acts = pol.act(obs)
    assert all(np.linalg.norm(a) > 0.1 for a in acts.values())
    assert len({id(b) for b in pol.beliefs.values()}) > 1  # the team starts split into groups


@pytest.mark.parametrize("name", ["ipf", "pf", "pso"])
@pytest.mark.parametrize("scenario,over", [("comparison", {}), ("breakdown", {}),
                                           ("comparison", {"comm_range": 170.0})])
def test_global_sharing_gives_the_centralised_decisions(name, scenario, over):
    env = auv_hunt_env.parallel_env(scenario, **over)
    dec, cen = _play(env, [baselines.make(name, config=env.config), CLASSES[name](env.config)], 4, 400)
    assert isinstance(baselines.make(name, config=env.config), Decentralised)
    _same(dec, cen)


def test_ipf_hunts_with_a_finite_comm_range():
    env = auv_hunt_env.parallel_env("comparison", comm_range=30.0)
    pol = baselines.make("ipf", config=env.config)
    groups = []
    ro = baselines.rollout(env, pol, seed=1,
                           on_step=lambda *_: groups.append(len({id(b) for b in pol.beliefs.values()})))
    assert ro.stats["success"]
    assert max(groups) >= 3  # the team hunted while split into groups


def test_breakdown_is_inferred_by_the_group_it_leaves():
    env = auv_hunt_env.parallel_env("breakdown", comm_range=30.0)
    pol = baselines.make("ipf", config=env.config)
    obs, _ = env.reset(seed=0)
    pol.reset(seed=0)
    for _ in range(62):  # auv_2 breaks at 30 s
        obs, *_ = env.step(pol.act(obs))
        obs = {a: obs[a] for a in env.agents}
    assert "auv_2" not in obs
    near = [i for i in range(6) if i != 2 and i in pol.rosters and pol.rosters[i].heard[2] >= 0
            and f"auv_{i}" in obs and pol.rosters[i].heard[i] == pol.step - 1]
    assert near and all(pol.rosters[i].broken[2] for i in near if np.hypot(
        *(pol.rosters[i].last_pos[2] - pol.rosters[i].last_pos[i])) < 25.0)
    assert all(2 not in team for team in pol.beliefs[near[0]].assignment.values())


def test_roster_tells_unknown_from_broken():
    r = Roster(3)
    r.heard[:] = 4
    r.last_pos[:] = [[0.0, 0.0], [10.0, 0.0], [29.9, 0.0]]

    def view():
        return SimpleNamespace(present=np.array([0]), working=np.array([True, False, False]),
                               present_pos=np.array([[0.0, 0.0]]), pos=np.zeros((3, 2)), vel=np.ones((3, 2)))

    v = view()  # both vanished at step 5: 1 was well inside the 30 m range (broken), 2 at its edge (left it)
    r.complete(v, np.array([True, False, False]), 5, 30.0, 0.25)
    assert v.known.tolist() == [True, True, False] and r.broken.tolist() == [False, True, False]
    assert v.pos[2].tolist() == [29.9, 0.0] and not v.vel[1:].any()  # unknown: last heard position, at rest
    v = view()  # with global sharing nobody is inferred: the rows say who is broken
    r2 = Roster(3)
    r2.heard[:] = 4
    r2.complete(v, np.array([True, False, False]), 5, None, 0.25)
    assert not r2.broken.any() and v.known.tolist() == [True, False, False]


@pytest.mark.parametrize("pad", [{}, {"obs_max_auvs": 8}])
def test_comm_components_from_the_working_rows(pad):
    """Also with padded observations, whose teammate rows are one column wider (they were read 5 wide)."""
    env = auv_hunt_env.parallel_env("comparison", comm_range=30.0, **pad)
    obs, _ = env.reset(seed=1)
    names = sorted(obs, key=lambda k: int(k.split("_")[1]))
    batch = np.array([obs[k] for k in names], np.float64)
    pol = baselines.make("ipf", config=env.config)
    labels, shows = comm_components(batch, np.arange(6), 6, pol._o_mates, pol._w_mates)
    groups = env.perception.groups
    assert len(set(groups.tolist())) > 1  # the test needs more than one group
    assert labels.tolist() == groups.tolist()
    assert all(shows[i, j] == (groups[i] == groups[j]) for i in range(6) for j in range(6))


def test_merge_resolves_conflicting_claims_by_age_then_index():
    cfg = auv_hunt_env.make_scenario("comparison")
    a = IPF(cfg)
    b = clone(a)
    assert b.memory is not a.memory and b.config is a.config
    a.assigner.teams, a.assigner.log = {0: [0, 1, 2]}, [(10.0, 0, (0, 1, 2), ())]
    b.assigner.teams, b.assigner.log = {0: [5, 3, 4], 1: []}, [(20.0, 0, (5, 3), ()), (25.0, 0, (4,), ())]
    b.assigner.teams = {0: [5, 3, 4]}
    a.ring_r, a.ring_closing, a.ring_wait, a.ring_pinned = {0: 12.0}, {0: False}, {0: 10.0}, {0: False}
    b.ring_r, b.ring_closing, b.ring_wait, b.ring_pinned = {0: 16.0}, {0: False}, {0: 20.0}, {0: False}
    a.goal[:], b.goal[:] = 7, 9
    a.memory.seen[5], b.memory.seen[5] = 1.0, 2.0
    b.memory.point[5] = [3.0, 4.0]
    owner = np.array([0, 0, 0, 1, 1, 1])
    merge([a, b], owner, 30.0)
    assert a.assigner.teams == {0: [0, 1, 2, 3]}  # t=10 claims, then 3 (t=20, lower index than 5)
    assert a.assigner.log[-1] == (30.0, 0, (), (5, 4))  # the released claims, logged at the merge
    assert a.ring_r == {0: 12.0}  # the ring of the first hunter's belief
    assert a.goal.tolist() == [7, -1, -1, 9, -1, -1]  # per AUV from its owner; duplicate goals to the lowest index
    assert a.memory.seen[5] == 2.0 and a.memory.point[5].tolist() == [3.0, 4.0]


@pytest.mark.parametrize("name", ["ipf", "pf", "pso"])
def test_every_belief_attribute_has_a_merge_rule(name):
    env = auv_hunt_env.parallel_env("comparison", comm_range=30.0)
    pol = baselines.make(name, config=env.config, current_compensation=True)
    obs, _ = env.reset(seed=0)
    pol.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step(pol.act(obs))
    top = {p.split(".")[0] for p in PER_AUV}
    for b in pol.beliefs.values():
        unknown = set(vars(b)) - set(CONSTANT) - top - set(TEAM) - set(SPECIAL)
        assert not unknown, f"classify {unknown} in baselines/scripted/merge.py"


def test_assigner_keeps_unknown_hunters_and_rallies_short_teams():
    t = TaskAssigner(4)
    pos = np.zeros((6, 2))
    t_pos = np.array([[10.0, 0.0], [50.0, 0.0]])
    working = np.array([True, True, True, False, False, False])
    known = np.array([True, True, True, False, True, False])  # 3, 5 out of range; 4 broken
    t.teams = {1: [3, 4, 5]}
    found, caught = np.array([True, True]), np.array([False, False])
    t.update(0.0, pos, working, t_pos, found, caught, known)
    assert t.teams == {0: [0, 1, 2]}  # 1 short and not the rally target: released; 0 (the rally) waits short
    t2 = TaskAssigner(4)
    t2.teams = {1: [3, 5, 4]}
    t2.update(0.0, pos, working, t_pos, np.array([False, True]), caught, known)
    assert t2.teams == {}  # target 0 unknown: no rally target, so no short team anywhere
