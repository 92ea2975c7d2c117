"""The paper's PF (= IPF without the degrees), pf_greedy (the old PF), the degrees acting, the rule switches,
and Fig. 6's story in scenario `breakdown`."""

import hashlib

import numpy as np
import pytest

import auv_hunt_env
import baselines
from baselines.policies.rollout import rollout

ZERO = {"w_dispersion": 0.0, "w_homodromous": 0.0, "w_district": 0.0}
SWITCHES = ("goal_exclusion", "sonar_memory", "safety_filter", "local_escape", "waiting_ring", "ring_staging",
            "wall_capture", "wall_align")


def _actions(name, scenario, seed, steps, **params):
    """(steps, A, 2) the team's actions along one episode (stops early if it ends)."""
    env = auv_hunt_env.parallel_env(scenario)
    pol = baselines.make(name, env.config, **params)
    obs, _ = env.reset(seed=seed)
    pol.reset(seed=seed)
    out = []
    while env.agents and len(out) < steps:
        acts = pol.act(obs)
        out.append(np.stack([acts.get(f"auv_{i}", np.zeros(2, np.float32)) for i in range(env.config.n_auvs)]))
        obs = env.step(acts)[0]
        obs = {a: obs[a] for a in env.agents}
    return np.stack(out), pol


@pytest.mark.parametrize("seed", [3, 100001])
def test_pf_is_ipf_without_the_degrees(seed):
    pf, _ = _actions("pf", "comparison", seed, 700)
    ipf0, _ = _actions("ipf", "comparison", seed, 700, **ZERO)
    np.testing.assert_array_equal(pf, ipf0)
    ipf, pol = _actions("ipf", "comparison", seed, 700)
    assert not np.array_equal(pf[: len(ipf)], ipf[: len(pf)])  # the degrees change the decisions
    stats = pol.episode_metrics()
    assert stats["explore_steps"] > 0
    for d in ("dispersion", "homodromous", "district"):
        assert stats[f"push_{d}"] > 0.0, stats


def test_pf_params_have_no_degrees_and_ipf_keeps_the_rest():
    cfg = auv_hunt_env.make_scenario("comparison")
    with pytest.raises(ValueError, match="unknown parameter.*w_dispersion"):
        baselines.make("pf", cfg, w_dispersion=0.1)
    ipf, pf = baselines.make("ipf", cfg), baselines.make("pf", cfg)
    for name in pf.params.__dataclass_fields__:
        assert getattr(ipf.params, name) == getattr(pf.params, name), name


def _feed(h, x):
    """/work/tools/digest.py's hashing of a rollout's values."""
    if isinstance(x, dict):
        for k in sorted(x):
            h.update(str(k).encode())
            _feed(h, x[k])
    elif isinstance(x, (list, tuple)):
        for v in x:
            _feed(h, v)
    elif isinstance(x, np.ndarray):
        h.update(np.ascontiguousarray(x).tobytes())
    else:
        h.update(repr(x).encode())


def _digest(name, scenario, seed, steps=1500, **overrides):
    env = auv_hunt_env.parallel_env(scenario, **overrides)
    h = hashlib.sha256()
    obs, _ = env.reset(seed=seed)
    team = baselines.make(name, config=env.config)
    team.reset(seed=seed)
    for a in env.possible_agents:
        env.action_space(a).seed(seed)
    _feed(h, obs)
    n = 0
    while env.agents and n < steps:
        acts = team.act(obs)
        _feed(h, acts)
        obs, rew, term, trunc, infos = env.step(acts)
        _feed(h, [obs, rew, term, trunc, {a: infos[a].get("reward_terms") for a in infos}])
        n += 1
    _feed(h, {k: v for k, v in env.episode_stats().items() if k != "pinned_fraction"})  # a later metric
    return h.hexdigest()[:16], n


@pytest.mark.parametrize("seed,want", [(0, "1090a32fe68951e8"), (7, "03de620a486a344c")])
def test_pf_greedy_is_the_old_pf(seed, want):
    """The digests of the old `pf` on main (tools/digests_main.txt, `pf seed=...`), under the capture rule of then."""
    assert _digest("pf_greedy", "comparison", seed, capture_rule="hull") == (want, 1500)


def test_switches_are_validated_and_each_changes_decisions():
    cfg = auv_hunt_env.make_scenario("comparison")
    with pytest.raises(ValueError, match="ring_staging must be True or False, got 0"):
        baselines.make("ipf", cfg, ring_staging=0)
    with pytest.raises(ValueError, match="goal_exclusion must be True or False"):
        baselines.make("pf_greedy", cfg, goal_exclusion="no")
    assert baselines.make("pf_greedy", cfg).params.goal_exclusion is False
    base, _ = _actions("ipf", "comparison", 100005, 1400)  # an episode where even the safety filter binds
    for name in SWITCHES:
        off, _ = _actions("ipf", "comparison", 100005, 1400, **{name: False})
        n = min(len(off), len(base))
        assert not np.array_equal(base[:n], off[:n]), name


@pytest.mark.parametrize("seed", [0, 1])
def test_breakdown_tells_fig6s_story(seed):
    """R3 finds T1; R1, R2, R3, R6 hunt it; R3 fails at 30 s and R4 replaces it; R6 fails at 40 s and R5
    replaces it; R1, R2, R4, R5 make the capture (indices are R - 1)."""
    env = auv_hunt_env.parallel_env("breakdown")
    pol = baselines.make("ipf", env.config)
    stats = rollout(env, pol, seed).stats
    assert stats["success"] and stats["breakdowns"] == 2 and stats["collisions"] == 0, stats
    log = pol.assignment_log
    assert len(log) == 3, log
    (t0, j0, added0, removed0), (t1, j1, added1, removed1), (t2, j2, added2, removed2) = log
    assert t0 < 30.0 and j0 == 0 and sorted(added0) == [0, 1, 2, 5] and removed0 == () and added0[0] == 2
    assert t1 == pytest.approx(30.0) and (added1, removed1) == ((3,), (2,))
    assert t2 == pytest.approx(40.0) and (added2, removed2) == ((4,), (5,))
    assert [e for e in env.events if e[1] == "found"][0][0] == pytest.approx(t0)
    assert sorted(pol.assignment[0]) == [0, 1, 3, 4]
    w = env.world
    near = np.flatnonzero(np.linalg.norm(w.auv_pos - w.target_pos[0], axis=1) <= env.config.capture_radius)
    assert near.tolist() == [0, 1, 3, 4]
