"""Placing obstacles and start positions for one episode (pure, seeded)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import Circle, HuntConfig, Polygon
from .geometry import PolygonSet, nearest_surface

__all__ = ["Layout", "make_layout"]

_ATTEMPTS = 4000  # candidate draws per placement before giving up


@dataclass(frozen=True)
class Layout:
    """Static geometry and start state of one episode (metres)."""

    circles: np.ndarray  # (C, 3) static circles x, y, r
    polygons: list[np.ndarray]  # each (V, 2), convex, counter-clockwise
    dynamic: np.ndarray  # (D, 5) moving circles x, y, r, vx, vy
    auv_starts: np.ndarray  # (A, 2)
    target_starts: np.ndarray  # (T, 2)
    polys: PolygonSet  # the polygons as edge arrays, built once

    def obstacle_bounds(self) -> np.ndarray:
        """(O, 3) bounding circle of every static obstacle, circles first."""
        polys = np.hstack([self.polys.centres, self.polys.radii[:, None]])
        return np.concatenate([self.circles.reshape(-1, 3), polys])


def make_layout(cfg: HuntConfig, rng: np.random.Generator) -> Layout:
    """Obstacles first (fixed or random), then starts in free space."""
    fixed_starts = [np.asarray(s, float) for s in (cfg.auv_starts, cfg.target_starts) if s is not None]
    keep_clear = np.concatenate(fixed_starts) if fixed_starts else np.zeros((0, 2))
    if cfg.obstacles is not None:
        circles = np.array([[o.x, o.y, o.radius] for o in cfg.obstacles if isinstance(o, Circle)]).reshape(-1, 3)
        polygons = [np.asarray(o.vertices, float) for o in cfg.obstacles if isinstance(o, Polygon)]
    else:
        circles, polygons = _random_obstacles(cfg, rng, keep_clear)
    dynamic = np.array([[o.x, o.y, o.radius, o.vx, o.vy] for o in cfg.dynamic_obstacles]).reshape(-1, 5)
    polys = PolygonSet.build(polygons)
    blockers = np.concatenate([circles, dynamic[:, :3]])
    for name, starts, radius in (("auv_starts", cfg.auv_starts, cfg.auv_radius),
                                 ("target_starts", cfg.target_starts, cfg.target_radius)):
        if starts is not None:
            dist, _ = nearest_surface(np.asarray(starts, float), blockers, polys, cfg.area_size)
            if (dist < radius).any():
                k = int(np.argmax(dist < radius))
                raise ValueError(f"{name}: start {tuple(starts[k])} is inside or touching an obstacle or wall "
                                 f"(needs {radius} m clearance)")
    if cfg.auv_starts is not None:
        auvs = np.asarray(cfg.auv_starts, float)
    else:
        auvs = _free_points(cfg, rng, cfg.n_auvs, blockers, polys, np.zeros((0, 2)), "n_auvs", 0.0)
    if cfg.target_starts is not None:
        targets = np.asarray(cfg.target_starts, float)
    else:
        away = cfg.sensing_range + cfg.start_clearance
        targets = _free_points(cfg, rng, cfg.n_targets, blockers, polys, auvs, "n_targets", away)
    return Layout(circles, polygons, dynamic, auvs, targets, polys)


def _random_obstacles(cfg: HuntConfig, rng: np.random.Generator, keep_clear: np.ndarray):
    lo, hi = cfg.obstacle_count_range
    count = int(rng.integers(lo, hi + 1))
    size, gap = cfg.area_size, cfg.obstacle_gap
    placed: list[tuple[float, float, float]] = []
    circles, polygons = [], []
    for _ in range(count):
        radius = rng.uniform(*cfg.obstacle_size) / 2
        for _ in range(_ATTEMPTS):
            c = rng.uniform(radius + gap, size - radius - gap, size=2)
            ok = all(np.hypot(*(c - p[:2])) >= radius + p[2] + gap for p in placed)
            ok = ok and (len(keep_clear) == 0 or np.hypot(*(keep_clear - c).T).min() >= radius + gap + cfg.auv_radius)
            if ok:
                break
        else:
            raise ValueError(
                f"n_obstacles: could not place {count} obstacles of size {cfg.obstacle_size} m with "
                f"{gap} m gaps in a {size} m area; use fewer or smaller obstacles"
            )
        placed.append((c[0], c[1], radius))
        if rng.random() < 0.5:
            circles.append((c[0], c[1], radius))
        else:
            polygons.append(_random_convex(rng, c, radius))
    return np.asarray(circles, float).reshape(-1, 3), polygons


def _random_convex(rng: np.random.Generator, centre: np.ndarray, radius: float) -> np.ndarray:
    """A convex polygon of 3-6 vertices inscribed in the circle (centre, radius)."""
    n = int(rng.integers(3, 7))
    base = np.linspace(0, 2 * np.pi, n, endpoint=False)
    jitter = rng.uniform(-0.25, 0.25, size=n) * (2 * np.pi / n)
    angles = np.sort(base + jitter + rng.uniform(0, 2 * np.pi))
    return centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def _free_points(cfg, rng, count, circles, polys, others, field, min_to_others) -> np.ndarray:
    """`count` points clear of obstacles and walls, spaced apart, and at least
    `min_to_others` from every point in `others`."""
    size = cfg.area_size
    clearance = max(cfg.auv_radius, cfg.target_radius) + cfg.obstacle_gap / 2
    spacing = 4 * max(cfg.auv_radius, cfg.target_radius)
    chosen: list[np.ndarray] = []
    for _ in range(_ATTEMPTS // 64):
        cand = rng.uniform(clearance, size - clearance, size=(64, 2))
        dist, _ = nearest_surface(cand, circles[:, :3], polys, None)
        good = dist >= clearance
        if len(others):
            good &= np.linalg.norm(cand[:, None] - others[None], axis=2).min(axis=1) >= min_to_others
        for p in cand[good]:
            if all(np.hypot(*(p - q)) >= spacing for q in chosen):
                chosen.append(p)
                if len(chosen) == count:
                    return np.asarray(chosen)
    raise ValueError(
        f"{field}: could not place {count} start positions in free space "
        f"(area {size} m, {min_to_others:.1f} m from the other team); use a larger area_size or fewer obstacles"
    )
