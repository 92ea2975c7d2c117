"""The descent of IPF's eq. 3 potential U = w_D/H_D + w_H/H_H + w_DD/H_DD on hand-made geometry."""

import math

import numpy as np
import pytest

from baselines.policies.scripted import degrees as D

AREA = 120.0
DIAG = math.hypot(AREA, AREA)


def _inv_hd(pos, mu, sigma):
    """1/H_D with the running mean and spread held fixed (what the closed form differentiates)."""
    delta = np.mean([np.linalg.norm(pos[i] - pos[j]) for i in range(len(pos)) for j in range(i + 1, len(pos))]) / DIAG
    return math.exp((delta - mu) ** 2 / (2 * sigma ** 2))


def test_dispersion_descent_is_the_gradient_and_pushes_apart():
    pos = np.array([[50.0, 50.0], [56.0, 50.0], [50.0, 59.0], [47.0, 45.0]])
    state = D.dispersion_state(pos, np.array([0.09, 0.12, 0.15]), DIAG)
    h, delta, mu, sigma = state
    assert delta < mu  # tighter than usual
    push = D.dispersion_descent(pos, delta, mu, sigma, h, DIAG, AREA)
    eps = 1e-4
    for i in range(len(pos)):
        for k in range(2):
            hi, lo = pos.copy(), pos.copy()
            hi[i, k] += eps * AREA
            lo[i, k] -= eps * AREA
            grad = (_inv_hd(hi, mu, sigma) - _inv_hd(lo, mu, sigma)) / (2 * eps)
            assert push[i, k] == pytest.approx(-grad, rel=1e-5, abs=1e-9)
        # moving along the push spreads the team
        moved = pos.copy()
        moved[i] += 0.1 * push[i] / np.linalg.norm(push[i])
        assert np.mean(np.linalg.norm(moved[:, None] - moved[None], axis=2)) > \
            np.mean(np.linalg.norm(pos[:, None] - pos[None], axis=2))
    assert np.linalg.norm(push, axis=1).min() > 0.5  # per unit weight: strong when tight


def test_dispersion_descent_is_zero_when_the_team_is_not_tighter_than_usual():
    pos = np.array([[10.0, 10.0], [100.0, 10.0], [60.0, 100.0]])
    h, delta, mu, sigma = D.dispersion_state(pos, np.array([0.1, 0.2]), DIAG)
    assert delta > mu
    np.testing.assert_array_equal(D.dispersion_descent(pos, delta, mu, sigma, h, DIAG, AREA), 0.0)


def test_homodromous_descent_all_aligned_turns_apart():
    pos = np.array([[0.0, 0.0], [0.0, 5.0]])
    vel = np.array([[0.2, 0.0], [0.2, 0.0]])  # one sector: H_H = 0, floored at 0.05 -> 1/H = 20
    push = D.homodromous_descent(pos, vel)
    gain = (20.0 - 4.0) / (math.pi / 4)  # one turns a sector: H_H = 1/4
    np.testing.assert_allclose(push, [[0.0, -gain], [0.0, gain]], atol=1e-12)  # away from each other


def test_homodromous_descent_takes_the_better_turn():
    vel = np.array([[0.2, 0.0], [0.0, 0.2]])  # sectors 0 and 2: H_H = 1/2
    push = D.homodromous_descent(np.array([[0.0, 0.0], [30.0, 0.0]]), vel)
    gain = (2.0 - 4.0 / 3.0) / (math.pi / 4)  # turning away (one more sector apart): H_H = 3/4
    np.testing.assert_allclose(push, [[0.0, -gain], [-gain, 0.0]], atol=1e-12)  # AUV 0 right (-y), 1 left (-x)
    opposite = D.homodromous_descent(np.zeros((2, 2)), np.array([[0.2, 0.0], [-0.2, 0.0]]))
    np.testing.assert_array_equal(opposite, 0.0)  # H_H = 1: already as diverse as can be
    still = D.homodromous_descent(np.zeros((2, 2)), np.array([[0.2, 0.0], [0.0, 0.001]]))
    np.testing.assert_array_equal(still, 0.0)  # one heading only


def test_district_descent_leaves_a_crowded_district_for_an_open_one():
    pos = np.array([[10.0, 10.0], [20.0, 20.0], [30.0, 10.0], [100.0, 100.0]])  # three in district 0
    unexplored = np.array([0.5, 1.0, 0.02, 0.9])  # district 2 is (almost) explored: no destination
    push = D.district_descent(pos, AREA, unexplored)
    for i in range(3):  # 1/H_DD = 4/2 -> 4/3 on entering district 1 (centre 90, 30)
        rel = np.array([90.0, 30.0]) - pos[i]
        want = (2.0 - 4.0 / 3.0) / np.linalg.norm(rel) * AREA * rel / np.linalg.norm(rel)
        np.testing.assert_allclose(push[i], want, rtol=1e-12)
    np.testing.assert_array_equal(push[3], 0.0)  # alone in its district: leaving changes nothing
    spread = D.district_descent(np.array([[10.0, 10.0], [90.0, 10.0], [10.0, 90.0], [90.0, 90.0]]), AREA,
                                np.ones(4))
    np.testing.assert_array_equal(spread, 0.0)  # H_DD = 1


def test_degree_descent_stacks_the_three():
    pos = np.array([[50.0, 50.0], [52.0, 50.0], [50.0, 53.0]])
    vel = np.full((3, 2), 0.1)
    state = D.dispersion_state(pos, np.array([0.2]), DIAG)
    out = D.degree_descent(pos, vel, state, AREA, np.ones(4))
    assert out.shape == (3, 3, 2)
    np.testing.assert_array_equal(out[0], D.dispersion_descent(pos, *state[1:], state[0], DIAG, AREA))
    np.testing.assert_array_equal(out[1], D.homodromous_descent(pos, vel))
    np.testing.assert_array_equal(out[2], D.district_descent(pos, AREA, np.ones(4)))
    assert (np.linalg.norm(out, axis=2) > 0).all()  # tight, aligned, one district: every degree pushes
