"""Rendering: rgb_array frames (headless), human mode on the dummy SDL driver, what is drawn where."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import auv_hunt_env
from auv_hunt_env import render as R


def _frame_env(scenario="one_target", **kw):
    env = auv_hunt_env.parallel_env(scenario, render_mode="rgb_array", collision="penalty", **kw)
    env.reset(seed=0)
    return env


def _pixel(env, frame, x, y):
    """The frame's colour at world point (x, y) (y axis up)."""
    s = frame.shape[0] / env.config.area_size
    return tuple(int(c) for c in frame[int(round(frame.shape[0] - y * s)), int(round(x * s))])


@pytest.mark.parametrize("scenario", sorted(auv_hunt_env.SCENARIOS))
def test_rgb_array_frame(scenario):
    env = _frame_env(scenario)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.shape == (R.FRAME_SIZE, R.FRAME_SIZE, 3) and frame.flags.c_contiguous
    for _ in range(20):
        env.step({a: np.array([0.0, 1.0]) for a in env.agents})
    later = env.render()
    assert later.shape == frame.shape and not np.array_equal(frame, later)
    env.close()


def test_frame_shows_bodies_where_they_are():
    env = _frame_env()
    frame = env.render()
    for x, y in env.world.auv_pos:  # AUVs at (44..74, 12): bottom of the frame, y flipped
        assert _pixel(env, frame, x, y) == R.AUV
    tx, ty = env.world.target_pos[0]
    assert _pixel(env, frame, tx, ty) == R.UNFOUND
    assert _pixel(env, frame, 50.0, 20.0) == R.EXPLORED  # within sonar range of the start row
    assert _pixel(env, frame, 60.0, 60.0) == R.WATER  # never visited
    assert _pixel(env, frame, 0.1, 60.0) == R.WALL


def test_frame_colours_obstacles_broken_and_caught():
    ring = tuple((60.0 + 3.0 * np.cos(a), 60.0 + 3.0 * np.sin(a)) for a in np.arange(4) * np.pi / 2)
    cfg = auv_hunt_env.HuntConfig(
        n_auvs=5, n_targets=1, auv_starts=ring + ((20.0, 20.0),), target_starts=((60.0, 60.0),),
        obstacles=(auv_hunt_env.Circle(100.0, 100.0, 5.0),), n_obstacles=1, target_speed=0.0,
        target_wander_speed=0.0, breakdowns=((4, 0.5),),
        dynamic_obstacles=(auv_hunt_env.MovingCircle(20.0, 100.0, 4.0, 0.0, 0.0),),
    )
    env = auv_hunt_env.parallel_env(cfg, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(3):
        env.step({a: np.zeros(2) for a in env.agents})
    assert not env.world.target_free[0]
    frame = env.render()
    assert _pixel(env, frame, 60.0, 60.0) == R.CAUGHT
    assert _pixel(env, frame, 20.0, 20.0) == R.BROKEN
    assert _pixel(env, frame, 100.0, 100.0) == R.OBSTACLE
    assert _pixel(env, frame, 20.0, 100.0) == R.MOVING


def test_found_target_is_orange():
    cfg = auv_hunt_env.make_scenario("one_target", target_starts=((50.0, 20.0),), start_clearance=0.0)
    env = auv_hunt_env.parallel_env(cfg, render_mode="rgb_array")
    env.reset(seed=0)
    assert env.knowledge.found[0]
    frame = env.render()
    x, y = env.world.target_pos[0]
    assert _pixel(env, frame, x, y) == R.FOUND


def test_human_mode_returns_none_and_closes():
    env = auv_hunt_env.parallel_env("dynamic_obstacle", render_mode="human")
    env.reset(seed=0)  # renders itself
    for _ in range(3):
        env.step({a: np.array([1.0, 0.0]) for a in env.agents})
    assert env.render() is None
    env.close()
    env.close()  # idempotent
    env.reset(seed=1)  # reopens after close
    assert env.render() is None
    env.close()


def test_render_errors():
    env = auv_hunt_env.parallel_env("one_target", render_mode="rgb_array")
    with pytest.raises(RuntimeError):
        env.render()
    quiet = auv_hunt_env.parallel_env("one_target")
    quiet.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert quiet.render() is None
    with pytest.raises(ValueError, match="render_mode"):
        R.Renderer("ansi", 20)


def test_renderer_on_plain_snapshot_and_long_trails():
    env = auv_hunt_env.parallel_env("comparison", collision="penalty")
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(1500):
        if not env.agents:
            break
        env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
    snap = env.snapshot()
    r = R.Renderer("rgb_array", 20)
    frame = r.draw(snap)
    assert frame.shape == (R.FRAME_SIZE, R.FRAME_SIZE, 3)
    r.reset()
    assert np.array_equal(r.draw(snap), frame)  # drawing is a pure function of the snapshot
    r.close()
