"""The scripted teams' filter of noisy target sightings: its invariants, the switch, and that it helps."""

from types import SimpleNamespace

import numpy as np
import pytest

import auv_hunt_env
import baselines
from baselines.policies.scripted.sightings import SightingFilter


def _view(time, found, pos, vel, age):
    return SimpleNamespace(time=float(time), t_found=np.asarray(found, bool), t_pos=np.array(pos, float),
                           t_vel=np.array(vel, float), t_age=np.array(age, float))


def test_first_sighting_is_taken_as_it_is_and_unfound_targets_are_untouched():
    f = SightingFilter(2, sigma=3.0, q=0.02, dt=0.5)
    v = _view(1.0, [True, False], [[10.0, 20.0], [0.0, 0.0]], [[0.1, 0.0], [0.0, 0.0]], [0.0, 0.0])
    f.apply(v)
    assert v.t_pos.tolist() == [[10.0, 20.0], [0.0, 0.0]] and f.var[0] == 9.0 and np.isinf(f.var[1])


def test_known_velocity_and_noise_give_the_kalman_estimate():
    """A target moving at a known constant velocity, sighted every step with Gaussian noise: the estimate's
    error shrinks far below sigma, its variance follows the scalar Riccati recursion, and a stale sighting
    (age > 0, the same one again) changes nothing."""
    sigma, q, dt = 3.0, 0.02, 0.5
    rng = np.random.default_rng(0)
    f = SightingFilter(1, sigma, q, dt)
    vel = np.array([0.12, -0.05])
    p, errs, raw = None, [], []
    for k in range(2000):
        t = k * dt
        truth = np.array([30.0, 60.0]) + vel * t
        z = truth + rng.normal(0.0, sigma, 2)
        v = _view(t, [True], [z], [vel], [0.0])
        f.apply(v)
        p = sigma**2 if p is None else (1 - (p + q * dt) / (p + q * dt + sigma**2)) * (p + q * dt)
        assert f.var[0] == pytest.approx(p, rel=1e-12)
        if k > 200:
            errs.append(v.t_pos[0] - truth)
            raw.append(z - truth)
    errs, raw = np.array(errs), np.array(raw)
    assert abs(errs.mean()) < 0.1  # unbiased
    assert errs.std() < 0.2 * raw.std()  # steady-state sd sqrt(P) = 0.47 m against 3 m
    est = f.pos.copy()
    stale = _view(2000 * dt, [True], [[0.0, 0.0]], [vel], [dt])  # the sighting of the last step, one step old
    f.apply(stale)
    assert (f.pos == est).all() and (stale.t_pos[0] == est[0]).all()


def test_a_long_gap_trusts_the_new_sighting():
    f = SightingFilter(1, sigma=1.0, q=0.5, dt=0.5)
    f.apply(_view(0.0, [True], [[0.0, 0.0]], [[0.0, 0.0]], [0.0]))
    for k in range(1, 50):  # settle
        f.apply(_view(k * 0.5, [True], [[0.0, 0.0]], [[0.0, 0.0]], [0.0]))
    v = _view(1000.0, [True], [[50.0, 0.0]], [[0.0, 0.0]], [0.0])  # re-found far away after ~975 s
    f.apply(v)
    assert v.t_pos[0, 0] > 49.8  # gain P / (P + sigma^2) with P > 0.5 x 975: above 0.998


def test_merge_keeps_the_newer_sighting():
    a, b = SightingFilter(2, 2.0, 0.02, 0.5), SightingFilter(2, 2.0, 0.02, 0.5)
    a.apply(_view(5.0, [True, True], [[1.0, 1.0], [2.0, 2.0]], np.zeros((2, 2)), [0.0, 0.0]))
    b.apply(_view(6.0, [True, False], [[7.0, 7.0], [0.0, 0.0]], np.zeros((2, 2)), [0.0, 0.0]))
    a.merge(b)
    assert a.pos.tolist() == [[7.0, 7.0], [2.0, 2.0]] and a.stamp.tolist() == [6.0, 5.0]


def _actions_digest(policy, env, seed, steps):
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    out = []
    for _ in range(steps):
        if not env.agents:
            break
        acts = policy.act(obs)
        out.append(np.concatenate([np.asarray(acts[a], np.float64) for a in sorted(acts)]))
        obs, *_ = env.step(acts)
        obs = {a: obs[a] for a in env.agents}
    return np.concatenate(out)


@pytest.mark.parametrize("name", ["ipf", "pf", "pso"])
def test_no_noise_no_filter(name):
    """Without position noise the filter is not built: the decisions are those with the switch off."""
    env = auv_hunt_env.parallel_env("comparison", max_cycles=400)
    on = baselines.make(name, config=env.config)
    off = baselines.make(name, config=env.config, sighting_filter=False)
    assert on.root.sightings is None
    assert (_actions_digest(on, env, 3, 400) == _actions_digest(off, env, 3, 400)).all()


def test_switch_is_validated():
    with pytest.raises(ValueError, match="sighting_filter must be True or False"):
        baselines.make("ipf", config=auv_hunt_env.make_scenario("comparison"), sighting_filter=0)
    with pytest.raises(ValueError, match=r"sighting_q must be a finite number in \[0.0, 100.0\]"):
        baselines.make("ipf", config=auv_hunt_env.make_scenario("comparison"), sighting_q=-1.0)


def test_filtered_ipf_hunts_with_3m_noise():
    """3 m of noise: 0% without the filter (README sweep); with it IPF captures both targets."""
    env = auv_hunt_env.parallel_env("comparison", position_noise=3.0)
    st = baselines.run_episode(env, baselines.make("ipf", config=env.config), seed=5001)
    assert st["success"] and st["captures"] == 2
