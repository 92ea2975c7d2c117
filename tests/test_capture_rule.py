"""The "surround" capture rule (SPEC 4): walls, obstacles and broken AUVs close bearings; exact geometry."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import auv_hunt_env
from auv_hunt_env import Circle, HuntConfig, Polygon
from auv_hunt_env.jit import entry
from auv_hunt_env.rules import capture_step, surface_arcs

SURROUND = HuntConfig(capture_hold_steps=1)
HULL = dataclasses.replace(SURROUND, capture_rule="hull")


def _at(centre, bearings_deg, radius):
    return np.array([(centre[0] + radius * math.cos(math.radians(b)), centre[1] + radius * math.sin(math.radians(b)))
                     for b in bearings_deg])


def _surrounded(cfg, target, auvs, circles=None, edges=None, working=None) -> bool:
    auvs = np.asarray(auvs, float)
    working = np.ones(len(auvs), bool) if working is None else np.asarray(working, bool)
    hold, _ = capture_step(cfg, auvs, working, np.array([target], float), np.ones(1, bool), np.zeros(1, np.int64),
                           circles=circles, edges=edges)
    return bool(hold[0])


def _arcs(target, reach=1.5, size=50.0, circles=(), edges=()):
    circles, edges = np.reshape(np.asarray(circles, float), (-1, 3)), np.reshape(np.asarray(edges, float), (-1, 4))
    out = np.empty((4 + len(circles) + len(edges), 2))
    n = entry(surface_arcs)(float(target[0]), float(target[1]), reach, size, np.asarray(circles, float),
                     np.asarray(edges, float), out)
    return out[:n]


# the arcs themselves -------------------------------------------------------------

def test_wall_arc_is_the_chord_inside_the_radius():
    (start, width), = _arcs((0.5, 20.0))
    half = math.acos(0.5 / 1.5)
    assert start == pytest.approx(math.pi - half, abs=1e-15)
    assert width == pytest.approx(2 * half, abs=1e-15)
    assert len(_arcs((1.6, 20.0))) == 0  # farther than the radius from every surface


def test_corner_arcs_are_both_walls():
    arcs = _arcs((1.0, 1.0))
    half = math.acos(1.0 / 1.5)
    assert sorted(map(tuple, np.round(arcs, 12))) == sorted([(round(math.pi - half, 12), round(2 * half, 12)),
                                                            (round(-math.pi / 2 - half, 12), round(2 * half, 12))])


def test_circle_arc_tangent_and_rim_cases():
    # tangent points within reach: the whole cone +-asin(r / D)
    (start, width), = _arcs((20.0, 20.0), circles=[(21.2, 20.0, 0.5)])
    assert width == pytest.approx(2 * math.asin(0.5 / 1.2), abs=1e-14) and start == pytest.approx(-width / 2)
    # tangent points beyond reach: the rim points at distance reach, law of cosines
    (start, width), = _arcs((20.0, 20.0), circles=[(20.0, 21.6, 0.3)])
    half = math.acos((1.6 ** 2 + 1.5 ** 2 - 0.3 ** 2) / (2 * 1.6 * 1.5))
    assert width == pytest.approx(2 * half, abs=1e-14) and start == pytest.approx(math.pi / 2 - half, abs=1e-14)
    assert len(_arcs((20.0, 20.0), circles=[(20.0, 21.81, 0.3)])) == 0


def test_polygon_edge_arc_matches_a_wall_of_the_same_line():
    """A long vertical edge at x = 20.5 covers what a wall at distance 0.5 covers."""
    (start, width), = _arcs((20.0, 20.0), edges=[(20.5, 0.0, 20.5, 40.0)])
    half = math.acos(0.5 / 1.5)
    assert start == pytest.approx(-half, abs=1e-14) and width == pytest.approx(2 * half, abs=1e-14)
    # a short edge: only its own ends' bearings
    (start, width), = _arcs((20.0, 20.0), edges=[(21.0, 19.0, 21.0, 21.0)])
    assert start == pytest.approx(-math.pi / 4, abs=1e-14) and width == pytest.approx(math.pi / 2, abs=1e-14)


# the decision ---------------------------------------------------------------------

def test_flat_on_a_wall_with_four_auvs_over_the_open_half_is_caught():
    t = (0.5, 20.0)
    auvs = _at(t, (-60, -20, 20, 60), 2.0)
    assert _surrounded(SURROUND, t, auvs) and not _surrounded(HULL, t, auvs)
    # the wall covers 109.5 .. 250.5 deg: one bearing opposite it would close the rest, but AUVs all below
    # the target (255 .. 280 deg) leave 280 .. 469.5 (189.5 deg) open
    assert not _surrounded(SURROUND, t, _at(t, (255, 260, 270, 280), 2.0))
    assert _surrounded(SURROUND, t, _at(t, (255, 260, 270, 291), 2.0))  # 178.5 deg open


def test_in_a_corner_with_four_auvs_in_the_open_quadrant_is_caught():
    t = (1.0, 1.0)
    auvs = _at(t, (0, 30, 60, 90), 2.0)
    assert _surrounded(SURROUND, t, auvs) and not _surrounded(HULL, t, auvs)
    # the walls cover 131.8 .. 318.2 deg; AUVs over 0 .. 40 only leave 40 .. 131.8 (91.8 deg) open: caught;
    # three AUVs (capture_count 4) never are
    assert _surrounded(SURROUND, t, _at(t, (0, 10, 20, 40), 2.0))
    assert not _surrounded(SURROUND, t, _at(t, (0, 30, 60), 2.0))


def test_a_small_obstacle_does_not_close_a_half_open_surround():
    """Obstacle at bearing 0 covering +-10.5 deg; AUVs at 100 .. 160 deg leave 160 .. 349.5 (189.5 deg) open."""
    t = (20.0, 20.0)
    small = np.array([(20.0 + 1.6, 20.0, 0.3)])
    assert not _surrounded(SURROUND, t, _at(t, (100, 120, 140, 160), 3.0), circles=small)
    # with the AUVs spread to 175 deg the open gap is 174.5 deg: the obstacle closes it
    assert _surrounded(SURROUND, t, _at(t, (100, 125, 150, 175), 3.0), circles=small)
    assert not _surrounded(HULL, t, _at(t, (100, 125, 150, 175), 3.0), circles=small)


def test_a_polygon_closes_bearings_like_a_wall():
    t = (20.0, 20.0)
    square = np.array([(20.5, 15.0, 25.0, 15.0), (25.0, 15.0, 25.0, 25.0), (25.0, 25.0, 20.5, 25.0),
                       (20.5, 25.0, 20.5, 15.0)])
    auvs = _at(t, (120, 160, 200, 240), 2.0)
    assert _surrounded(SURROUND, t, auvs, edges=square) and not _surrounded(HULL, t, auvs, edges=square)


def test_a_touching_auv_counts_once_as_a_bearing_not_as_a_surface():
    """A working AUV touching the target is one bearing: as a disc it would cover +-30 deg and close the
    181-degree gap from 0 to 181 deg."""
    t = (20.0, 20.0)
    auvs = np.vstack([_at(t, (0,), 1.0), _at(t, (181, 185, 190), 3.0)])
    assert not _surrounded(SURROUND, t, auvs)
    assert _surrounded(SURROUND, t, auvs, circles=np.array([(21.0, 20.0, 0.5)]))  # the same disc as an obstacle
    assert not _surrounded(SURROUND, t, auvs[1:])  # and it counts toward capture_count: 3 are too few


def test_broken_auvs_are_not_hunters():
    t = (20.0, 20.0)
    auvs = _at(t, (0, 90, 180, 270), 3.0)
    assert _surrounded(SURROUND, t, auvs)
    assert not _surrounded(SURROUND, t, auvs, working=[True, True, True, False])


@settings(max_examples=300, deadline=None)
@given(st.floats(2.0, 48.0), st.floats(2.0, 48.0), st.lists(st.tuples(st.floats(0, 360), st.floats(0.8, 5.0)),
                                                            min_size=1, max_size=8))
def test_open_water_decides_like_the_hull_rule(tx, ty, hunters):
    """No surface within 1.5 m: the same decision as "hull", whatever the AUVs."""
    auvs = np.array([(tx + r * math.cos(math.radians(b)), ty + r * math.sin(math.radians(b))) for b, r in hunters])
    assert _surrounded(SURROUND, (tx, ty), auvs) == _surrounded(HULL, (tx, ty), auvs)


@settings(max_examples=300, deadline=None)
@given(st.floats(0.5, 3.0), st.floats(0.5, 49.5), st.lists(st.tuples(st.floats(0, 360), st.floats(1.0, 5.0)),
                                                            min_size=4, max_size=8), st.booleans())
def test_surfaces_only_add_captures(d, y, hunters, corner):
    """Near walls "surround" catches at least what "hull" catches, and a wall never replaces an AUV: with the
    AUVs' bearings all on the wall's side (covered) it needs capture_count AUVs just the same."""
    t = (d, d if corner else y)
    auvs = np.array([(t[0] + r * math.cos(math.radians(b)), t[1] + r * math.sin(math.radians(b))) for b, r in hunters])
    if _surrounded(HULL, t, auvs):
        assert _surrounded(SURROUND, t, auvs)
    assert not _surrounded(SURROUND, t, auvs[:3])


# in the env -----------------------------------------------------------------------

def _still(auv_starts, target, **kw):
    base = dict(n_auvs=len(auv_starts), n_targets=1, auv_starts=tuple(map(tuple, auv_starts)), target_starts=(target,),
                obstacles=(), n_obstacles=0, target_speed=0.0, target_wander_speed=0.0, max_cycles=10)
    return HuntConfig(**{**base, **kw})


def _play(cfg, steps=10):
    env = auv_hunt_env.parallel_env(cfg)
    env.reset(seed=0)
    infos = {}
    for _ in range(steps):
        if not env.agents:
            break
        infos = env.step({a: np.zeros(2) for a in env.agents})[4]
    return env, infos


def test_env_catches_a_target_flat_on_a_wall_and_reports_it_pinned():
    target = (0.6, 20.0)
    cfg = _still(_at(target, (-60, -20, 20, 60), 2.5), target)
    env, infos = _play(cfg)
    assert env.events[-1] == (1.5, "caught", 0)  # held 3 steps of 0.5 s
    episode = infos["auv_0"]["episode"]
    assert episode["success"] and episode["pinned_fraction"] == 1.0
    env, infos = _play(dataclasses.replace(cfg, capture_rule="hull"))
    episode = infos["auv_0"]["episode"]
    assert not episode["success"] and episode["steps"] == 10 and episode["pinned_fraction"] == 1.0


def test_env_broken_auv_closes_bearings_like_an_obstacle_of_its_size():
    target = (20.0, 20.0)
    hunters = _at(target, (100, 140, 220, 260), 3.0)  # hull: 200 deg open from 260 to 100
    broken = (21.0, 20.0)  # touching the target at bearing 0, covering +-30 deg
    cfg = _still([*hunters, broken], target, breakdowns=((4, 0.0),))
    env, infos = _play(cfg)
    assert infos["auv_0"]["episode"]["success"] and env.events[-1] == (1.5, "caught", 0)
    assert infos["auv_0"]["episode"]["pinned_fraction"] == 1.0
    obstacle = _still(hunters, target, obstacles=(Circle(21.0, 20.0, 0.5),), obstacle_gap=0.0)
    env2, infos2 = _play(obstacle)
    assert infos2["auv_0"]["episode"]["success"] and env2.events[-1] == (1.5, "caught", 0)
    env3, infos3 = _play(dataclasses.replace(cfg, capture_rule="hull"))
    assert not infos3["auv_0"]["episode"]["success"]


def test_env_polygon_obstacle_closes_bearings():
    target = (20.0, 20.0)
    square = Polygon(((20.6, 15.0), (25.0, 15.0), (25.0, 25.0), (20.6, 25.0)))
    cfg = _still(_at(target, (120, 160, 200, 240), 2.5), target, obstacles=(square,), obstacle_gap=0.0)
    assert _play(cfg)[1]["auv_0"]["episode"]["success"]
    assert not _play(dataclasses.replace(cfg, capture_rule="hull"))[1]["auv_0"]["episode"]["success"]


def test_pinned_fraction_is_zero_in_open_water_and_counts_free_steps_only():
    target = (20.0, 20.0)
    far = _at(target, (0, 10, 20, 30), 20.0)
    env, infos = _play(_still(far, target))
    assert infos["auv_0"]["episode"]["pinned_fraction"] == 0.0
    assert env.perception.target_steps.tolist() == [[10], [0]]


def test_capture_rule_fields_are_validated():
    with pytest.raises(ValueError, match=r"capture_rule must be one of \['surround', 'hull'\]"):
        HuntConfig(capture_rule="walls")
    with pytest.raises(ValueError, match=r"capture_wall_radius must be a finite number in \[0.0, 60.0\]"):
        HuntConfig(capture_wall_radius=61.0)
