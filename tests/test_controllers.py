"""Scripted team policies: registry, assignment, PSO determinism, and IPF solving the paper's scenarios."""

import subprocess
import sys

import numpy as np
import pytest

import auv_hunt_env
import baselines
from baselines.policies.protocol import DISCRETE_ACTIONS, decode_team
from baselines.policies.scripted.assignment import TaskAssigner
from baselines.policies.scripted.pso import PSOParams, pso_waypoints

NAMES = ("ipf", "pf", "pf_greedy", "pso", "random", "chase")


# registry and protocol ----------------------------------------------------------------

def test_make_builds_every_policy_and_rejects_bad_input():
    cfg = auv_hunt_env.make_scenario("one_target")
    for name in NAMES:
        pol = baselines.make(name, cfg)
        assert isinstance(pol, baselines.TeamPolicy)
    with pytest.raises(ValueError, match="name must be one of"):
        baselines.make("nope", cfg)
    with pytest.raises(ValueError, match="allowed: .*ring_radius"):
        baselines.make("ipf", cfg, ring_radus=3.0)
    with pytest.raises(ValueError, match=r"ring_radius must be a finite number in \[0.5, 50.0\]"):
        baselines.make("ipf", cfg, ring_radius=-1.0)
    with pytest.raises(ValueError, match=r"particles must be an integer in \[1, 10000\]"):
        baselines.make("pso", cfg, particles=0)
    with pytest.raises(ValueError, match="n_districts must be a square"):
        baselines.make("ipf", cfg, n_districts=3)


def test_register_adds_a_factory():
    baselines.register("still", lambda config, **kw: baselines.make("random", config, **kw))
    try:
        assert baselines.make("still", "one_target") is not None
    finally:
        del baselines.REGISTRY["still"]
    with pytest.raises(ValueError, match="factory must be callable"):
        baselines.register("x", 3)


def test_the_registry_is_lazy():
    """Entries are "module:attr" paths, imported when `make` first builds the policy: `import baselines` and a
    scripted policy load no learner, benchmark or torch code."""
    assert all(isinstance(v, str) for v in baselines.REGISTRY.values())
    baselines.register("still2", "baselines.policies.scripted.factories:random")
    try:
        assert type(baselines.make("still2", "one_target")).__name__ == "RandomPolicy"
    finally:
        del baselines.REGISTRY["still2"]
    for bad in ("no_colon", "a.b:", ":attr", "a b:c", "a:b-c"):
        with pytest.raises(ValueError, match="'module:attr' path"):
            baselines.register("x", bad)
    baselines.register("missing", "baselines.no_such_module:make")
    try:
        with pytest.raises(ModuleNotFoundError):
            baselines.make("missing", "one_target")
    finally:
        del baselines.REGISTRY["missing"]
    code = ("import sys, baselines; baselines.make('ipf', 'one_target'); print(sorted({m.split('.')[0] if "
            "m.split('.')[0] != 'baselines' else '.'.join(m.split('.')[:2]) for m in sys.modules if m.split('.')[0] "
            "in ('baselines', 'torch', 'stable_baselines3', 'ray', 'matplotlib')}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True).stdout
    assert out.split() == ["['baselines',", "'baselines.policies']"], out


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("action_type", ["continuous", "discrete"])
def test_actions_for_exactly_the_present_agents(name, action_type):
    env = auv_hunt_env.parallel_env("comparison", action_type=action_type)
    pol = baselines.make(name, env.config)
    obs, _ = env.reset(seed=3)
    pol.reset(seed=3)
    for _ in range(3):
        acts = pol.act(obs)
        assert set(acts) == set(obs)
        for a in acts.values():
            assert env.action_space("auv_0").contains(a if action_type == "discrete" else np.asarray(a))
        obs, *_ = env.step(acts)
    partial = {k: obs[k] for k in ("auv_0", "auv_2", "auv_5")}  # auv_1, 3, 4 broken
    assert set(pol.act(partial)) == set(partial)


def _physical_view(observations, layout, n_auvs):
    """Reference decoding through `ObservationLayout.physical` (what `decode_team` must reproduce); a padded
    layout's tables cut to their real rows."""
    present = sorted(int(k.split("_")[1]) for k in observations)
    ph = layout.physical(np.stack([observations[f"auv_{i}"] for i in present]))
    pos = np.zeros((n_auvs, 2))
    others = [j for j in range(n_auvs) if j != present[0]]
    mates = {c: v[:, :n_auvs - 1] for c, v in ph["teammates"].items()}
    tg = {c: v[:, :layout.n_targets] for c, v in ph["targets"].items()}
    pos[others] = ph["position"][0] + np.stack([mates["dx"][0], mates["dy"][0]], axis=1)
    pos[present] = ph["position"]
    found = tg["found"][0] > 0.5
    t_pos = np.where(found[:, None], np.stack([tg["dx"][0], tg["dy"][0]], axis=1) + ph["position"][0], 0.0)
    return {"pos": pos, "sonar": ph["sonar"], "time": float(ph["time"][0]), "t_found": found, "t_pos": t_pos,
            "t_vel": np.stack([tg["vx"][0], tg["vy"][0]], axis=1), "t_age": tg["age"][0],
            "explored": ph["explored"][0]}


@pytest.mark.parametrize("pad", [{}, {"obs_max_auvs": 8, "obs_max_targets": 3}], ids=["unpadded", "padded"])
def test_decode_team_matches_the_layout(pad):
    env = auv_hunt_env.parallel_env("two_targets", **pad)
    layout = auv_hunt_env.ObservationLayout("pursuers", env.config)
    obs, _ = env.reset(seed=2)
    pol = baselines.make("ipf", env.config)
    pol.reset(seed=2)
    for _ in range(60):
        for keys in (list(obs), ["auv_5", "auv_1", "auv_3"], ["auv_4"]):
            part = {k: obs[k] for k in keys}
            view = decode_team(part, layout, env.config.n_auvs)
            ref = _physical_view(part, layout, env.config.n_auvs)
            assert view.names == sorted(keys) and view.present.tolist() == sorted(int(k[4:]) for k in keys)
            for name, want in ref.items():
                np.testing.assert_array_equal(getattr(view, name), want, err_msg=name)
            missing = [i for i in range(env.config.n_auvs) if f"auv_{i}" not in part]
            assert not view.working[missing].any()
            assert view.unexplored_fraction == 1.0 - view.explored.mean()
        obs, *_ = env.step(pol.act(obs))


# assignment ---------------------------------------------------------------------------------

def _line(n):
    return np.stack([np.arange(1.0, n + 1), np.zeros(n)], axis=1)  # AUV i at distance i + 1 from the origin


def test_assignment_picks_the_nearest_eligible():
    a = TaskAssigner(4)
    pos = _line(6)[[3, 0, 5, 1, 4, 2]]  # AUV 1 nearest, then 3, 5, 0, 4, 2
    a.update(10.0, pos, np.ones(6, bool), np.zeros((1, 2)), np.array([True]), np.array([False]))
    assert a.teams == {0: [1, 3, 5, 0]}
    assert a.log == [(10.0, 0, (1, 3, 5, 0), ())]


def test_assignment_replaces_a_broken_hunter_with_the_nearest_explorer():
    a = TaskAssigner(4)
    pos, working = _line(6), np.ones(6, bool)
    found, caught, tpos = np.array([True]), np.array([False]), np.zeros((1, 2))
    a.update(0.0, pos, working, tpos, found, caught)
    assert a.teams == {0: [0, 1, 2, 3]}
    working[2] = False
    a.update(30.0, pos, working, tpos, found, caught)
    assert a.teams == {0: [0, 1, 3, 4]}
    assert a.log[-1] == (30.0, 0, (4,), (2,))  # "R5 replaces R3"


def test_assignment_frees_hunters_after_a_capture_and_fills_the_next_target():
    a = TaskAssigner(4)
    pos, working = _line(6), np.ones(6, bool)
    tpos = np.array([[0.0, 0.0], [10.0, 0.0]])
    a.update(0.0, pos, working, tpos, np.array([True, True]), np.array([False, False]))
    assert a.teams == {0: [0, 1, 2, 3], 1: [5, 4]}  # first target full first, the rest to the second
    a.update(50.0, pos, working, tpos, np.array([True, True]), np.array([True, False]))
    assert a.teams == {1: [5, 4, 3, 2]}  # the freed hunters nearest to target 1 join it
    assert (50.0, 0, (), (0, 1, 2, 3)) in a.log and (50.0, 1, (3, 2), ()) in a.log


def test_short_teams_merge_when_nobody_is_eligible():
    a = TaskAssigner(4)
    pos, working = _line(6), np.ones(6, bool)
    tpos = np.array([[0.0, 0.0], [10.0, 0.0]])
    a.update(0.0, pos, working, tpos, np.array([True, True]), np.array([False, False]))
    working[0] = False
    a.update(5.0, pos, working, tpos, np.array([True, True]), np.array([False, False]))
    assert sorted(a.teams[0]) == [1, 2, 3, 4] and a.teams[1] == [5]


# PSO ------------------------------------------------------------------------------------------

def test_pso_waypoint_avoids_an_obstacle_and_stays_in_reach():
    p = PSOParams()
    pos = np.array([[10.0, 10.0], [30.0, 30.0]])
    goal = np.array([[20.0, 10.0], [30.0, 40.0]])
    pts = np.array([[[11.2, 10.0]], [[0.0, 0.0]]])  # an obstacle straight ahead of AUV 0
    wp = pso_waypoints(np.random.default_rng(0), pos, goal, pts, np.ones((2, 1), bool), np.full((2, 1), 0.5),
                       1.0, p)
    assert (np.linalg.norm(wp - pos, axis=1) <= 1.0 + 1e-9).all()
    assert np.linalg.norm(wp[0] - pts[0, 0]) >= 0.5  # not inside
    np.testing.assert_allclose(wp[1], [30.0, 31.0], atol=1e-3)  # free: straight toward the goal


def test_pso_is_deterministic_for_a_seed():
    def rollout(seed):
        env = auv_hunt_env.parallel_env("comparison")
        pol = baselines.make("pso", env.config)
        obs, _ = env.reset(seed=1)
        pol.reset(seed=seed)
        out = []
        for _ in range(20):
            acts = pol.act(obs)
            out.append(np.stack([acts[k] for k in sorted(acts)]))
            obs, *_ = env.step(acts)
        return np.stack(out)

    a, b, c = rollout(7), rollout(7), rollout(8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


# chase ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("action_type", ["continuous", "discrete"])
def test_chase_acts_bounded_and_heads_for_a_found_target(action_type):
    env = auv_hunt_env.parallel_env("comparison", action_type=action_type)
    layout = auv_hunt_env.ObservationLayout("pursuers", env.config)
    pol = baselines.make("chase", config=env.config)
    with pytest.raises(ValueError, match=r"spread must be a finite number in \[0.0, 10.0\]"):
        baselines.make("chase", config=env.config, spread=-1.0)
    obs, _ = env.reset(seed=0)
    pol.reset(seed=0)
    checked = 0
    for _ in range(300):
        acts = pol.act(obs)
        assert set(acts) == set(obs)
        names = sorted(obs, key=lambda k: int(k[4:]))
        if action_type == "discrete":
            assert all(isinstance(acts[n], int) and 0 <= acts[n] <= 8 for n in names)
            a = DISCRETE_ACTIONS[[acts[n] for n in names]]
        else:
            a = np.stack([acts[n] for n in names])
            assert a.dtype == np.float32 and (np.linalg.norm(a, axis=1) <= 1.0 + 1e-6).all()
        ph = layout.physical(np.stack([obs[n] for n in names]))
        t = ph["targets"]
        rel = np.stack([t["dx"], t["dy"]], axis=2)  # (N, T, 2)
        dist = np.where((t["found"] > 0.5) & (t["caught"] < 0.5), np.linalg.norm(rel, axis=2), np.inf)
        for k in range(len(names)):  # far from the nearest known target, nothing close on the sonar
            j = int(dist[k].argmin())
            if np.isfinite(dist[k, j]) and dist[k, j] > 12.0 and ph["sonar"][k].min() > 4.0:
                cos = a[k] @ rel[k, j] / (np.linalg.norm(a[k]) * dist[k, j])
                assert cos > (0.9 if action_type == "continuous" else 0.65), (names[k], cos)
                checked += 1
        obs, *_ = env.step(acts)
    assert checked > 0


# IPF episodes -------------------------------------------------------------------------------------

def _episode(scenario, seed, name="ipf"):
    env = auv_hunt_env.parallel_env(scenario)
    pol = baselines.make(name, env.config)
    stats = baselines.run_episode(env, pol, seed=seed)
    return stats, pol


@pytest.mark.parametrize("scenario", ["one_target", "dynamic_obstacle", "two_targets"])
def test_ipf_solves_the_paper_scenarios(scenario):
    stats, pol = _episode(scenario, 0)
    assert stats["success"], stats
    assert stats["collisions"] == 0
