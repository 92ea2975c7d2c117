"""The built-in target behaviour: its random walk draws and the demands planned a step ahead."""

from __future__ import annotations

import math

import numpy as np
import pytest

import auv_hunt_env
from auv_hunt_env.targets import REPULSION_RANGE, TURN_DEG, TargetBehaviour


def test_wander_draws_are_rng_uniform_speed_and_turn():
    """One rng.random(2T) call gives the numbers of rng.uniform(0, wander) then rng.uniform(-TURN, TURN)."""
    cfg = auv_hunt_env.HuntConfig(n_targets=3)
    targets = TargetBehaviour(cfg)
    targets.reset(np.random.default_rng(1))
    heading0 = targets.heading.copy()
    far = np.full((3, 4), 1e3)  # every AUV out of sensing range
    rel, d2 = np.zeros((3, 4, 2)), far
    rays = np.full((3, cfg.n_rays), REPULSION_RANGE + 1.0)  # nothing repels
    dirs = np.stack([np.cos(np.arange(cfg.n_rays)), np.sin(np.arange(cfg.n_rays))], axis=1)
    assert targets.draws_next()
    out = targets.act(np.random.default_rng(7), rel, d2, np.ones(4, bool), rays, dirs)
    twin = np.random.default_rng(7)
    speed = twin.uniform(0, cfg.target_wander_speed, 3)
    heading = heading0 + np.radians(twin.uniform(-TURN_DEG, TURN_DEG, 3))
    np.testing.assert_array_equal(targets.speed, speed)
    np.testing.assert_array_equal(targets.heading, heading)
    np.testing.assert_array_equal(out, np.stack([np.cos(heading), np.sin(heading)], axis=1) * speed[:, None])
    assert not targets.draws_next() and math.isclose(float(np.hypot(*out[0])), speed[0])


@pytest.mark.parametrize("scenario, overrides", [("comparison", {}), ("two_targets", {"breakdown_rate": 0.002}),
                                                 ("dynamic_obstacle", {"current": "vortex"})])
def test_planned_demands_give_the_same_episode_as_computed_ones(scenario, overrides):
    """Perception plans the targets' next demands; an env that never plans them runs the same episode."""
    planned = auv_hunt_env.parallel_env(scenario, collision="penalty", **overrides)
    computed = auv_hunt_env.parallel_env(scenario, collision="penalty", **overrides)
    rng = np.random.default_rng(0)
    steps = plans = 0
    for seed in (3, 4):
        planned.reset(seed=seed)
        computed.reset(seed=seed)
        computed.unwrapped.perception.targets = None  # TargetBehaviour.act computes every demand itself
        while planned.agents and steps < 700:
            plans += planned.unwrapped.targets.planned is not None
            actions = {a: rng.uniform(-1, 1, 2) for a in planned.agents}
            a, b = planned.step(actions), computed.step(actions)
            assert computed.unwrapped.targets.planned is None
            for x, y in zip(a[0].values(), b[0].values()):
                np.testing.assert_array_equal(x, y)
            assert a[1:] == b[1:]
            np.testing.assert_array_equal(planned.unwrapped.world.pos, computed.unwrapped.world.pos)
            steps += 1
    assert plans > steps // 2  # most steps used planned demands
