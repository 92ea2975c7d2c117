"""The three degrees, the ring geometry and the obstacle field on hand-computed configurations."""

import math

import numpy as np
import pytest

from baselines.policies.protocol import mean
from baselines.policies.scripted import degrees as D
from baselines.policies.scripted import fields as F
from baselines.policies.scripted import ring as R


def test_dispersion_degree_exact():
    tri = np.array([[0.0, 0.0], [6.0, 0.0], [0.0, 8.0]])  # pair distances 6, 8, 10 -> mean 8
    h, delta = D.dispersion_degree(tri, [], diagonal=16.0)
    assert delta == pytest.approx(0.5)
    assert h == 1.0  # one sample: delta == mu
    h, delta = D.dispersion_degree(tri, [0.1], diagonal=16.0)  # mu 0.3, sigma 0.2
    assert h == pytest.approx(math.exp(-0.5))
    h, _ = D.dispersion_degree(tri, [0.3, 0.7], diagonal=16.0)  # mu 0.5
    assert h == pytest.approx(1.0)
    h, _ = D.dispersion_degree(tri, [0.49], diagonal=16.0, sigma_floor=0.02)  # sigma floored at 0.02
    assert h == pytest.approx(math.exp(-(0.005 ** 2) / (2 * 0.02 ** 2)))


def test_heading_sectors():
    v = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0], [1.0, -0.01]])
    assert D.heading_sectors(v).tolist() == [0, 2, 5, 7]


def test_homodromous_degree_exact():
    assert D.homodromous_degree(np.array([0, 0])) == 0.0
    assert D.homodromous_degree(np.array([0, 4])) == 1.0
    assert D.homodromous_degree(np.array([0, 2, 4])) == pytest.approx(2 / 3)
    assert D.homodromous_degree(np.array([1, 7])) == 0.5  # circular: 2 sectors apart
    assert D.homodromous_degree(np.array([3])) == 1.0


def test_district_degree_exact():
    pos = np.array([[10.0, 10.0], [70.0, 10.0], [10.0, 70.0], [70.0, 70.0], [60.0, 60.0]])
    assert D.district_of(pos, 120.0).tolist() == [0, 1, 2, 3, 3]
    assert D.district_degree(np.array([0, 0, 0, 0])) == 0.25
    assert D.district_degree(np.array([0, 1, 2, 3])) == 1.0
    assert D.district_degree(np.array([0, 0, 1])) == pytest.approx(2 / 3)
    assert D.district_degree(np.array([2, 3])) == 1.0


def test_district_unexplored():
    explored = np.zeros((12, 12))
    explored[:6, :6] = 1.0  # lower-left district fully explored
    np.testing.assert_allclose(D.district_unexplored(explored), [0.0, 1.0, 1.0, 1.0])


def test_ring_slots_even_and_matched():
    target = np.array([50.0, 50.0])
    ang = np.radians([10.0, 100.0, 190.0, 280.0])
    hunters = target + 5 * np.stack([np.cos(ang), np.sin(ang)], 1)
    slots = R.ring_slots(target, hunters[[2, 0, 3, 1]])
    np.testing.assert_allclose(np.degrees(slots), np.array([-170.0, 10.0, -80.0, 100.0]), atol=1e-9)
    ang = np.radians([0.0, 80.0, 180.0, 270.0])
    hunters = target + np.array([[5.0], [9.0], [4.0], [6.0]]) * np.stack([np.cos(ang), np.sin(ang)], 1)
    slots = R.ring_slots(target, hunters)
    gaps = np.mod(np.diff(np.append(slots, slots[0] + 2 * math.pi)), 2 * math.pi)
    np.testing.assert_allclose(gaps, math.pi / 2)  # evenly spaced, same cyclic order as the hunters
    off = np.radians([0.0, -10.0, 0.0, 0.0])
    np.testing.assert_allclose(slots[0], math.atan2(np.sin(off).mean(), np.cos(off).mean()))


def test_match_slots_keeps_cyclic_order():
    target = np.zeros(2)
    hunters = np.array([[0.0, 5.0], [5.0, 0.0], [0.0, -5.0], [-5.0, 0.0]])  # 90, 0, -90, 180 deg
    angles = np.radians([95.0, 185.0, 275.0, 5.0])
    assert R.match_slots(target, hunters, angles).tolist() == [0, 3, 2, 1]


def test_ring_velocity_goes_around_not_through():
    target = np.zeros(2)
    hunter = np.array([[-5.0, 0.0]])
    slot = np.array([[3.5, 0.0]])  # straight line runs through the target
    v = R.ring_velocity(target, hunter, slot, k=0.4)[0]
    assert abs(v[1]) > 3 * abs(v[0])  # mostly tangential
    v2 = R.ring_velocity(target, np.array([[10.0, 10.0]]), np.array([[3.5, 0.0]]), k=0.4)[0]
    np.testing.assert_allclose(v2, 0.4 * np.array([-6.5, -10.0]))  # clear line: straight pull


def test_sonar_repulsion_points_away_and_vanishes_beyond_d1():
    dirs = np.stack([np.cos(np.arange(16) * math.pi / 8), np.sin(np.arange(16) * math.pi / 8)], 1)
    sonar = np.full((1, 16), 15.0)
    sonar[0, 0] = 3.0  # obstacle 3 m along +x
    rep = F.sonar_repulsion(sonar, dirs, 0.5, d1=6.0, eta=0.3, goal_dist=np.array([100.0]))[0]
    c = 2.5
    np.testing.assert_allclose(rep, [-0.3 * (1 / c - 1 / 6) / c ** 2, 0.0], atol=1e-12)
    near_goal = F.sonar_repulsion(sonar, dirs, 0.5, 6.0, 0.3, np.array([3.0]))[0]
    np.testing.assert_allclose(near_goal, rep * 0.25)  # goal factor (3 / 6)^2
    sonar[0, 0] = 6.6  # clearance 6.1 > d1
    np.testing.assert_allclose(F.sonar_repulsion(sonar, dirs, 0.5, 6.0, 0.3, np.array([100.0])), 0.0)


def test_safety_filter_limits_approach_only():
    pos = np.zeros((1, 2))
    pts = np.array([[[1.0, 0.0]]])
    body = np.full((1, 1), 0.5)
    v = F.safety_filter(np.array([[0.25, 0.1]]), pos, pts, np.ones((1, 1), bool), body, margin=0.4, tau=1.0)
    np.testing.assert_allclose(v, [[0.1, 0.1]])  # approach capped at (0.5 - 0.4) / 1 s
    away = F.safety_filter(np.array([[-0.25, 0.0]]), pos, pts, np.ones((1, 1), bool), body, 0.4, 1.0)
    np.testing.assert_allclose(away, [[-0.25, 0.0]])


def test_agent_repulsion():
    push = F.agent_repulsion(np.array([[0.0, 0.0]]), np.array([[0.0, 0.0], [1.75, 0.0], [9.0, 0.0]]),
                             reach=2.5, body=1.0, vmax=0.25)
    np.testing.assert_allclose(push, [[-0.125, 0.0]])


# the numba kernels against the plain NumPy expressions they replace (bit for bit) -----------------

def _np_unit(v):
    n = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return np.where(n > 1e-12, v / np.maximum(n, 1e-12), 0.0)


def _np_safety_filter(vel, pos, points, valid, body, margin, tau, iterations=4):
    rel = pos[:, None, :] - points
    dist = np.sqrt((rel * rel).sum(axis=2))
    away = rel / np.maximum(dist, 1e-9)[..., None]
    allowed = np.maximum(0.0, (dist - body - margin) / tau)
    v, rows = vel.copy(), np.arange(len(vel))
    for _ in range(iterations):
        viol = np.where(valid, -(away * v[:, None, :]).sum(axis=2) - allowed, -np.inf)
        k = viol.argmax(axis=1)
        worst = viol[rows, k]
        v = v + np.where(worst > 0, worst, 0.0)[:, None] * away[rows, k]
    return v


def _np_sonar_repulsion(sonar, dirs, body_radius, d1, eta, goal_dist):
    c = np.maximum(sonar - body_radius, 0.05)
    mag = np.where(c < d1, eta * (1.0 / c - 1.0 / d1) / (c * c), 0.0)
    return -(mag[:, :, None] * dirs[None]).sum(axis=1) * (np.minimum(goal_dist / d1, 1.0) ** 2.0)[:, None]


def _np_heading_sectors(vel):
    ang = np.mod(np.arctan2(vel[:, 1], vel[:, 0]), 2 * math.pi)
    return np.floor(ang / (2 * math.pi / 8) + 1e-9).astype(int) % 8


def _np_ring_velocity(target, hunters, slots, k, clearance=0.8):
    rel, srel, seg = hunters - target, slots - target, slots - hunters
    radius, r = np.sqrt((srel * srel).sum(axis=1)), np.sqrt((rel * rel).sum(axis=1))
    s = np.clip(-(rel * seg).sum(axis=1) / np.maximum((seg * seg).sum(axis=1), 1e-12), 0.0, 1.0)
    closest = rel + s[:, None] * seg
    blocked = np.sqrt((closest * closest).sum(axis=1)) < clearance * radius
    e_r = _np_unit(rel)
    e_t = np.stack([-e_r[:, 1], e_r[:, 0]], axis=1)
    dphi = np.mod(np.arctan2(srel[:, 1], srel[:, 0]) - np.arctan2(rel[:, 1], rel[:, 0]) + math.pi, 2 * math.pi) \
        - math.pi
    polar = k * ((radius - r)[:, None] * e_r + (np.maximum(r, radius) * dphi)[:, None] * e_t)
    return np.where(blocked[:, None], polar, k * seg)


def test_kernels_match_the_numpy_expressions_exactly():
    rng = np.random.default_rng(0)
    dirs = np.stack([np.cos(np.arange(16) * math.pi / 8), np.sin(np.arange(16) * math.pi / 8)], 1)
    for t in range(300):
        n = int(rng.integers(1, 9))
        pos = rng.uniform(0, 120, (n, 2))
        vel = rng.normal(0, 0.2, (n, 2))
        if t % 4 == 0:  # level neighbours, identical headings
            pos[-1], vel[-1] = pos[0] + [rng.normal(), 0.0], vel[0]
        q = int(rng.integers(1, 30))
        pts = pos[:, None] + rng.normal(0, 1.5, (n, q, 2))
        valid = rng.random((n, q)) < 0.6
        body = np.where(rng.random((n, q)) < 0.8, 0.5, 1.0)
        np.testing.assert_array_equal(F.safety_filter(vel, pos, pts, valid, body, 0.4, 1.0),
                                      _np_safety_filter(vel, pos, pts, valid, body, 0.4, 1.0))
        sonar, gd = rng.uniform(0.3, 15, (n, 16)), rng.uniform(0, 12, n)
        np.testing.assert_array_equal(F.sonar_repulsion(sonar, dirs, 0.5, 6.0, 0.3, gd),
                                      _np_sonar_repulsion(sonar, dirs, 0.5, 6.0, 0.3, gd))
        target = rng.uniform(0, 120, 2)
        hunters, slots = target + rng.normal(0, 6, (n, 2)), target + rng.normal(0, 4, (n, 2))
        np.testing.assert_array_equal(R.ring_velocity(target, hunters, slots, 0.4),
                                      _np_ring_velocity(target, hunters, slots, 0.4))
        x = rng.random(int(rng.integers(1, 300)))
        assert mean(x) == x.mean()
    axes = np.arange(-16, 17) * math.pi / 8  # sector boundaries, and signed zeros
    vel = np.concatenate([rng.normal(size=(1000, 2)), np.stack([np.cos(axes), np.sin(axes)], 1),
                          [[0.0, 0.0], [-0.0, 0.0], [0.0, -0.0], [-1.0, -0.0]]])
    np.testing.assert_array_equal(D.heading_sectors(vel), _np_heading_sectors(vel))
