"""The env's fused perception call agrees, bit for bit, with the modules' own Python APIs."""

from __future__ import annotations

import numpy as np
import pytest

import auv_hunt_env
from auv_hunt_env.geometry import Sonar
from auv_hunt_env.rules import capture_step
from auv_hunt_env.sensing import ExploredMap, TeamKnowledge, comm_groups, ray_directions


@pytest.mark.parametrize("scenario, overrides", [
    ("comparison", {}),
    ("breakdown", {}),
    ("dynamic_obstacle", {"comm_range": 30.0}),
    ("two_targets", {"comm_range": 20.0, "breakdown_rate": 0.002}),
])
def test_perception_matches_the_module_apis(scenario, overrides):
    env = auv_hunt_env.parallel_env(scenario, collision="penalty", **overrides)
    env.reset(seed=5)
    cfg, u = env.config, env.unwrapped
    sonar = Sonar(ray_directions(cfg.n_rays), cfg.sensing_range, u.polys, cfg.area_size)
    views = 0 if cfg.comm_range is None else cfg.n_auvs
    explored = ExploredMap(cfg, u.layout.circles, u.polys, views)
    knowledge = TeamKnowledge(cfg.n_auvs, cfg.n_targets, cfg.sensing_range)
    comm = np.inf if cfg.comm_range is None else cfg.comm_range
    groups = np.zeros(cfg.n_auvs, np.int64)
    hold = np.zeros(cfg.n_targets, np.int64)
    rng = np.random.default_rng(0)

    def shadow(capture: bool):
        nonlocal groups, hold
        w = u.world
        previous, groups = groups, comm_groups(w.auv_pos, w.auv_working, comm)
        if views:
            explored.mark_views(w.auv_pos, w.auv_working, groups, previous)
        explored.mark(w.auv_pos[w.auv_working])
        d2 = ((w.target_pos[:, None] - w.auv_pos[None]) ** 2).sum(axis=2)
        knowledge.update(d2, w.auv_working, w.target_pos, w.target_vel, w.time, groups)
        if capture:
            hold, _ = capture_step(cfg, w.auv_pos, w.auv_working, w.target_pos, w.target_free, hold, d2=d2)
        np.testing.assert_array_equal(u.perception.rays, sonar.sweep(w.pos, w.obstacle_circles()))
        np.testing.assert_array_equal(u.perception.d2, d2)
        np.testing.assert_array_equal(u.perception.groups, groups)
        for name in ("found", "known", "pos", "vel", "seen_at"):
            np.testing.assert_array_equal(getattr(u.knowledge, name), getattr(knowledge, name))
        np.testing.assert_array_equal(u.explored.coarse_views(), explored.coarse_views())
        assert u.explored.n_explored == explored.n_explored
        np.testing.assert_array_equal(u.hold, hold)

    shadow(capture=False)
    for _ in range(400):
        if not env.agents:
            break
        # breakdowns and captures happen inside step before perception; the shadow sees the same world
        env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
        shadow(capture=True)
