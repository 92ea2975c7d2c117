"""The three degrees and the other field primitives on hand-computed configurations."""

import math

import numpy as np
import pytest

from baselines import fields as F


def test_gain_is_bounded_and_zero_at_one():
    assert F.gain(1.0) == 0.0
    assert F.gain(2.0) == 0.0
    assert F.gain(0.8) == pytest.approx(0.25)
    assert F.gain(0.5) == 1.0
    assert F.gain(0.0) == 1.0  # 1/0.05 - 1 = 19, clipped


def test_dispersion_degree_exact():
    tri = np.array([[0.0, 0.0], [6.0, 0.0], [0.0, 8.0]])  # pair distances 6, 8, 10 -> mean 8
    h, delta = F.dispersion_degree(tri, [], diagonal=16.0)
    assert delta == pytest.approx(0.5)
    assert h == 1.0  # one sample: delta == mu
    h, delta = F.dispersion_degree(tri, [0.1], diagonal=16.0)  # mu 0.3, sigma 0.2
    assert h == pytest.approx(math.exp(-0.5))
    h, _ = F.dispersion_degree(tri, [0.3, 0.7], diagonal=16.0)  # mu 0.5
    assert h == pytest.approx(1.0)
    h, _ = F.dispersion_degree(tri, [0.49], diagonal=16.0, sigma_floor=0.02)  # sigma floored at 0.02
    assert h == pytest.approx(math.exp(-(0.005 ** 2) / (2 * 0.02 ** 2)))


def test_dispersion_push_points_apart():
    push = F.dispersion_push(np.array([[0.0, 0.0], [2.0, 0.0]]))
    np.testing.assert_allclose(push, [[-1.0, 0.0], [1.0, 0.0]])


def test_heading_sectors():
    v = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0], [1.0, -0.01]])
    assert F.heading_sectors(v).tolist() == [0, 2, 5, 7]


def test_homodromous_degree_exact():
    assert F.homodromous_degree(np.array([0, 0])) == 0.0
    assert F.homodromous_degree(np.array([0, 4])) == 1.0
    assert F.homodromous_degree(np.array([0, 2, 4])) == pytest.approx(2 / 3)
    assert F.homodromous_degree(np.array([1, 7])) == 0.5  # circular: 2 sectors apart
    assert F.homodromous_degree(np.array([3])) == 1.0


def test_homodromous_push_lateral_and_tie_break():
    vel = np.array([[0.2, 0.0], [0.2, 0.0]])
    side = F.homodromous_push(np.array([[0.0, 0.0], [0.0, 5.0]]), vel, radius=30.0)
    np.testing.assert_allclose(side, [[0.0, -1.0], [0.0, 1.0]], atol=1e-12)  # away from each other
    level = F.homodromous_push(np.array([[0.0, 0.0], [5.0, 0.0]]), vel, radius=30.0)
    np.testing.assert_allclose(level, [[0.0, 1.0], [0.0, -1.0]], atol=1e-12)  # lower index left
    crossing = F.homodromous_push(np.array([[0.0, 0.0], [0.0, 5.0]]), np.array([[0.2, 0.0], [0.0, 0.2]]), 30.0)
    np.testing.assert_allclose(crossing, 0.0)  # 2 sectors apart: already diverse
    far = F.homodromous_push(np.array([[0.0, 0.0], [0.0, 50.0]]), vel, radius=30.0)
    np.testing.assert_allclose(far, 0.0)


def test_district_degree_exact():
    pos = np.array([[10.0, 10.0], [70.0, 10.0], [10.0, 70.0], [70.0, 70.0], [60.0, 60.0]])
    assert F.district_of(pos, 120.0).tolist() == [0, 1, 2, 3, 3]
    assert F.district_degree(np.array([0, 0, 0, 0])) == 0.25
    assert F.district_degree(np.array([0, 1, 2, 3])) == 1.0
    assert F.district_degree(np.array([0, 0, 1])) == pytest.approx(2 / 3)
    assert F.district_degree(np.array([2, 3])) == 1.0


def test_district_unexplored_and_push():
    explored = np.zeros((12, 12))
    explored[:6, :6] = 1.0  # lower-left district fully explored
    np.testing.assert_allclose(F.district_unexplored(explored), [0.0, 1.0, 1.0, 1.0])
    pos = np.array([[10.0, 10.0], [20.0, 20.0], [30.0, 10.0], [100.0, 100.0]])
    push = F.district_push(pos, 120.0, np.array([0.5, 1.0, 0.2, 0.9]))
    # scores 0.5/4, 1/1, 0.2/1, 0.9/2 -> district 1 (centre 90, 30); AUV 0 stays, 3 is alone
    np.testing.assert_allclose(push[0], 0.0)
    np.testing.assert_allclose(push[1], F.unit(np.array([70.0, 10.0])))
    np.testing.assert_allclose(push[2], F.unit(np.array([60.0, 20.0])))
    np.testing.assert_allclose(push[3], 0.0)


def test_ring_slots_even_and_matched():
    target = np.array([50.0, 50.0])
    ang = np.radians([10.0, 100.0, 190.0, 280.0])
    hunters = target + 5 * np.stack([np.cos(ang), np.sin(ang)], 1)
    slots = F.ring_slots(target, hunters[[2, 0, 3, 1]])
    np.testing.assert_allclose(np.degrees(slots), np.array([-170.0, 10.0, -80.0, 100.0]), atol=1e-9)
    ang = np.radians([0.0, 80.0, 180.0, 270.0])
    hunters = target + np.array([[5.0], [9.0], [4.0], [6.0]]) * np.stack([np.cos(ang), np.sin(ang)], 1)
    slots = F.ring_slots(target, hunters)
    gaps = np.mod(np.diff(np.append(slots, slots[0] + 2 * math.pi)), 2 * math.pi)
    np.testing.assert_allclose(gaps, math.pi / 2)  # evenly spaced, same cyclic order as the hunters
    off = np.radians([0.0, -10.0, 0.0, 0.0])
    np.testing.assert_allclose(slots[0], math.atan2(np.sin(off).mean(), np.cos(off).mean()))


def test_match_slots_keeps_cyclic_order():
    target = np.zeros(2)
    hunters = np.array([[0.0, 5.0], [5.0, 0.0], [0.0, -5.0], [-5.0, 0.0]])  # 90, 0, -90, 180 deg
    angles = np.radians([95.0, 185.0, 275.0, 5.0])
    assert F.match_slots(target, hunters, angles).tolist() == [0, 3, 2, 1]


def test_ring_velocity_goes_around_not_through():
    target = np.zeros(2)
    hunter = np.array([[-5.0, 0.0]])
    slot = np.array([[3.5, 0.0]])  # straight line runs through the target
    v = F.ring_velocity(target, hunter, slot, k=0.4)[0]
    assert abs(v[1]) > 3 * abs(v[0])  # mostly tangential
    v2 = F.ring_velocity(target, np.array([[10.0, 10.0]]), np.array([[3.5, 0.0]]), k=0.4)[0]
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
