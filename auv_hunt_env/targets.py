"""Built-in target behaviour (SPEC 3): random walk until an AUV is sensed, then flee."""

from __future__ import annotations

import math

import numpy as np

from .config import HuntConfig

__all__ = ["TargetBehaviour", "widest_gap_bisector"]

WANDER_PERIOD = 2.0  # s between random-walk draws
TURN_DEG = 30.0
REPULSION_RANGE = 5.0  # m: walls and obstacles push targets inside this distance
REPULSION_GAIN = 2.0


def widest_gap_bisector(bearings: np.ndarray) -> float:
    """Angle (rad) bisecting the widest gap between `bearings` (rad)."""
    ang = np.sort(np.mod(bearings, 2 * math.pi))
    gaps = np.diff(ang, append=ang[0] + 2 * math.pi)
    k = int(gaps.argmax())
    return float(ang[k] + gaps[k] / 2)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return np.where(n > 1e-12, v / np.maximum(n, 1e-12), 0.0)


class TargetBehaviour:
    """Velocity demands for every target; uncooperative, seeded by the env's rng."""

    def __init__(self, cfg: HuntConfig):
        self.cfg = cfg
        self.range2 = cfg.target_sensing_range ** 2
        self.draw_every = max(1, round(WANDER_PERIOD / cfg.dt))

    def reset(self, rng: np.random.Generator) -> None:
        n = self.cfg.n_targets
        self.heading = rng.uniform(0, 2 * math.pi, n)
        self.speed = rng.uniform(0, self.cfg.target_wander_speed, n)
        self.step_count = 0

    def act(self, rng: np.random.Generator, rel: np.ndarray, d2: np.ndarray, working: np.ndarray,
            rays: np.ndarray, ray_dirs: np.ndarray) -> np.ndarray:
        """Velocity demands (T, 2) from what the targets sense: `rel` (T, A, 2)
        target-minus-AUV vectors with squared lengths `d2` (T, A), and the
        targets' sonar `rays` (T, R) in metres along `ray_dirs` (R, 2)."""
        cfg = self.cfg
        n = cfg.n_targets
        if self.step_count % self.draw_every == 0:
            self.speed = rng.uniform(0, cfg.target_wander_speed, n)
            self.heading = self.heading + np.radians(rng.uniform(-TURN_DEG, TURN_DEG, n))
        self.step_count += 1
        # walls and obstacles seen by the sonar push back (inverse distance inside REPULSION_RANGE)
        near = rays < REPULSION_RANGE  # (T, R)
        repelled = near.any(axis=1)
        if repelled.any():
            push = np.where(near, 1.0 / np.maximum(rays, 1e-3) - 1.0 / REPULSION_RANGE, 0.0)
            repulsion = -(REPULSION_GAIN * 4.0 / len(ray_dirs)) * (push @ ray_dirs)
        else:
            repulsion = 0.0
        sensed = (d2 <= self.range2) & working
        fleeing = sensed.any(axis=1)
        wander = np.stack([np.cos(self.heading), np.sin(self.heading)], axis=1)
        if fleeing.any():
            flee = _unit((rel * (sensed / np.maximum(d2, 1e-9))[..., None]).sum(axis=1))
            for j in np.flatnonzero(sensed.sum(axis=1) >= 2):
                r = -rel[j, sensed[j]]  # target -> AUV
                b = widest_gap_bisector(np.arctan2(r[:, 1], r[:, 0]))
                flee[j] = _unit(0.5 * flee[j] + 0.5 * np.array([math.cos(b), math.sin(b)]))
            direction = np.where(fleeing[:, None], flee, wander)
            speed = np.where(fleeing, cfg.target_speed, self.speed)
        else:
            direction, speed = wander, self.speed
        if repelled.any():
            direction = _unit(direction + repulsion)
            # a wandering target turns away from what repels it instead of pushing into it
            turned = ~fleeing & repelled
            self.heading = np.where(turned, np.arctan2(direction[:, 1], direction[:, 0]), self.heading)
        return direction * speed[:, None]
