"""Current-aware IPF: the estimate from own motion, the compensation, the switch."""

import numpy as np
import pytest

import auv_hunt_env
import baselines
from auv_hunt_env.world import current_velocity
from baselines.policies.scripted.current import compensate


def _estimate_errors(current, steps=200, policy="ipf_current", speed=0.1, heading=30.0, seed=3, **over):
    """Per step, the largest error of a working AUV's estimate against the current it saw (m/s)."""
    env = auv_hunt_env.parallel_env("comparison", current=current, current_speed=speed,
                                    current_heading_deg=heading, **over)
    pol = baselines.make(policy, config=env.config, current_compensation=True)
    obs, _ = env.reset(seed=seed)
    pol.reset(seed=seed)
    errs = []
    for _ in range(steps):
        acts = pol.act(obs)
        start, working = env.world.auv_pos.copy(), env.world.auv_working.copy()
        obs, *_ = env.step(acts)
        if not env.agents:
            break
        obs = {a: obs[a] for a in env.agents}
        err = np.hypot(*(pol.current.estimate - current_velocity(env.config, start)).T)
        errs.append(err[working].max())
    return np.array(errs)


def test_estimate_from_own_motion():
    assert _estimate_errors("uniform")[5:].max() < 1e-6  # the current the step saw, to float32 rounding
    assert _estimate_errors("none").max() < 1e-7  # near zero, but not exactly: hence off by default
    assert _estimate_errors("uniform", accel_time=2.0)[10:].max() < 1e-6  # the ramp is modelled
    assert _estimate_errors("vortex")[5:].max() < 2e-3  # lags a position-dependent current a little


@pytest.mark.parametrize("policy,speed,heading", [("ipf_current", 0.1, 0.0), ("ipf_current", 0.1, 225.0),
                                                  ("ipf_current", 0.2, 90.0), ("pf", 0.05, 0.0)])
def test_estimate_converges_over_whole_episodes(policy, speed, heading):
    """To the known current at every working AUV and step of a whole episode, captures and contacts with
    teammates and targets included (those steps keep the estimate; a contact is not the current)."""
    errs = _estimate_errors("uniform", steps=4000, policy=policy, speed=speed, heading=heading, seed=5001)
    assert len(errs) > 500 and errs[5:].max() < 1e-6


def test_contacts_do_not_move_the_estimate():
    from baselines.policies.scripted.current import _touching

    pos = np.array([[10.0, 10.0], [11.1, 10.0], [30.0, 30.0]])
    working = np.array([True, True, True])
    targets = np.array([[30.0, 31.2]])
    sonar = np.full((3, 16), 15.0)
    reach = np.array([1.25, 1.25, 0.75])  # radii 0.5 + 0.5 + 0.25 margin; sonar: 0.5 + 0.25
    assert _touching(np.arange(3), np.arange(3), pos, working, targets, sonar, reach).tolist() == [True, True, True]
    assert _touching(np.arange(3), np.arange(3), pos, working, targets[:0], sonar, reach).tolist() == [True, True,
                                                                                                      False]
    sonar[2, 4] = 0.7
    working[1] = False  # a broken AUV is an obstacle (the sonar sees it), not a teammate; 2 touches a surface
    acting = np.array([0, 2])
    assert _touching(acting, np.arange(3), pos, working, targets[:0], sonar, reach).tolist() == [False, True]


def test_compensation_holds_the_direction():
    rng = np.random.default_rng(0)
    v = rng.uniform(-0.25, 0.25, (500, 2))
    c = rng.uniform(-0.08, 0.08, (500, 2))
    u = compensate(v, c, 0.25)
    g = u + c  # ground velocity
    assert (np.hypot(*u.T) <= 0.25 + 1e-12).all()
    cos = (g * v).sum(1) / np.hypot(*g.T) / np.hypot(*v.T)
    assert cos.min() > 1 - 1e-9  # along the demand
    slow = np.hypot(*v.T) < 0.1  # careful demands are met nearly as asked (the boost is (|v| / v_A)^4)
    assert np.abs(g[slow] - v[slow]).max() < 0.003
    exact = compensate(v, c, 0.25, boost=64.0) + c
    assert np.allclose(exact[slow], v[slow], atol=1e-12)
    full = compensate(np.array([[0.25, 0.0], [-0.25, 0.0], [0.0, 0.25]]), np.full((3, 2), [0.1, 0.0]), 0.25)
    assert np.allclose(full, [[0.25, 0.0], [-0.25, 0.0], [-0.1, np.sqrt(0.25**2 - 0.01)]])  # full thrust
    clipped = v * np.minimum(1.0, 0.25 / np.hypot(*v.T))[:, None]
    assert np.allclose(compensate(v, np.zeros_like(v), 0.25), clipped)  # no current: the demand (at most v_A)


def test_switch_is_off_by_default_and_validated():
    cfg = auv_hunt_env.make_scenario("comparison", current="uniform", current_speed=0.1)
    assert baselines.make("ipf", config=cfg).root.current is None
    assert baselines.make("ipf", config=cfg).root.search is None
    assert baselines.make("ipf_current", config=cfg).root.params.current_compensation
    with pytest.raises(ValueError, match="current_compensation must be True or False"):
        baselines.make("ipf", config=cfg, current_compensation=1)
    with pytest.raises(ValueError, match=r"current_gain must be a finite number in \[0.01, 1.0\]"):
        baselines.make("ipf", config=cfg, current_gain=0.0)


def test_compensated_ipf_hunts_in_a_current():
    env = auv_hunt_env.parallel_env("comparison", current="uniform", current_speed=0.1)
    assert baselines.run_episode(env, baselines.make("ipf_current", config=env.config), seed=3)["success"]


def test_switches_off_are_plain_ipf_in_a_current():
    """Both switches off: IPF's decisions bit for bit; compensating hunters only: the same as plain IPF while
    every AUV still explores (nothing found yet)."""
    env = auv_hunt_env.parallel_env("comparison", current="uniform", current_speed=0.1, current_heading_deg=45.0)
    plain = baselines.make("ipf", config=env.config)
    off = baselines.make("ipf", config=env.config, current_compensation=False, current_search=False)
    hunters = baselines.make("ipf", config=env.config, current_compensation=True, compensate_explorers=False)
    runs = {}
    for name, pol in (("plain", plain), ("off", off), ("hunters", hunters)):
        obs, _ = env.reset(seed=5002)
        pol.reset(seed=5002)
        acts = []
        while env.agents and not env.knowledge.found.any():
            a = pol.act(obs)
            acts.append(np.concatenate([a[k] for k in sorted(a)]))
            obs, *_ = env.step(a)
        runs[name] = np.array(acts)
    assert len(runs["plain"]) > 20
    assert (runs["plain"] == runs["off"]).all() and (runs["plain"] == runs["hunters"]).all()
