"""A cheap scripted pursuer team: head for the nearest known free target, spread around it.

Much faster than IPF; used as the opponent when training targets. No memory
beyond one random sweep waypoint per AUV, no assignment, no safety filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_hunt_env import HuntConfig, ObservationLayout
from auv_hunt_env.sensing import ray_directions

from ..protocol import check_params, validate_ranges

__all__ = ["ChasePolicy", "ChaseParams"]


@dataclass(frozen=True)
class ChaseParams:
    """Chase parameters (lengths in metres)."""

    spread: float = 0.6  # AUV i aims at spread * capture_radius from the target, at bearing 2 pi i / n_auvs
    avoid_range: float = 4.0  # sonar returns closer than this (at most the sensing range) push away
    avoid_gain: float = 1.5  # push per unit of closeness, summed over the rays
    waypoint_margin: float = 5.0  # sweep waypoints stay this far inside the area
    waypoint_reached: float = 3.0  # a new sweep waypoint is drawn this close to the current one

    _RANGES = {"spread": (0.0, 10.0), "avoid_range": (0.1, 100.0), "avoid_gain": (0.0, 100.0),
               "waypoint_margin": (0.0, 1e4), "waypoint_reached": (0.0, 1e4)}

    def __post_init__(self) -> None:
        validate_ranges(self, self._RANGES)


class ChasePolicy:
    """Every AUV heads for the nearest target it knows is free (found, not caught), at an offset
    `spread * capture_radius` at bearing 2 pi i / n_auvs so the team spreads around it; before any is
    known, each sweeps toward its own random waypoint. Close sonar returns push it away. Full-speed
    unit actions, or the nearest of the 8 discrete headings."""

    def __init__(self, config: HuntConfig | None = None, **params):
        self.config = config if config is not None else HuntConfig()
        self.params = check_params(ChaseParams, params)
        self.layout = ObservationLayout("pursuers", self.config)
        self.dirs = ray_directions(self.config.n_rays)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)
        self.way: dict[str, np.ndarray] = {}

    def act(self, observations: dict) -> dict:
        if not observations:
            return {}
        c, p = self.config, self.params
        names = sorted(observations, key=lambda k: int(k.split("_")[1]))
        idx = np.array([int(n.split("_")[1]) for n in names])
        ph = self.layout.physical(np.stack([np.asarray(observations[n]) for n in names]))
        pos, t = ph["position"], ph["targets"]
        free = (t["found"] > 0.5) & (t["caught"] < 0.5)  # (N, T)
        d2 = np.where(free, t["dx"] ** 2 + t["dy"] ** 2, np.inf)
        j = d2.argmin(axis=1)
        rows = np.arange(len(names))
        ang = 2 * np.pi * idx / c.n_auvs
        chase = np.stack([t["dx"][rows, j], t["dy"][rows, j]], 1) + c.capture_radius * p.spread * np.stack(
            [np.cos(ang), np.sin(ang)], 1)
        for k, n in enumerate(names):  # sweep waypoints while nothing is known
            w = self.way.get(n)
            if w is None or np.linalg.norm(w - pos[k]) < p.waypoint_reached:
                self.way[n] = self.rng.uniform(p.waypoint_margin, c.area_size - p.waypoint_margin, 2)
        way = np.stack([self.way[n] for n in names]) - pos
        goal = np.where(free.any(axis=1)[:, None], chase, way)
        v = goal / np.maximum(np.linalg.norm(goal, axis=1, keepdims=True), 1e-9)
        reach = min(p.avoid_range, c.sensing_range)
        near = np.clip((reach - ph["sonar"]) / reach, 0.0, 1.0)  # (N, R)
        v = v - p.avoid_gain * near @ self.dirs
        v = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-9)
        if c.action_type == "discrete":
            heading = np.round(np.arctan2(v[:, 1], v[:, 0]) / (math.pi / 4)).astype(int) % 8
            return dict(zip(names, np.where(v.any(axis=1), heading, 8).tolist()))
        return dict(zip(names, v.astype(np.float32)))
