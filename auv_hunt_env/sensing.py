"""Sonar rays, target detection, the explored-area grid and shared team knowledge."""

from __future__ import annotations

import math

import numpy as np

from .config import HuntConfig
from .geometry import PolygonSet, nearest_surface

__all__ = ["ray_directions", "ExploredMap", "TeamKnowledge"]


def ray_directions(n_rays: int) -> np.ndarray:
    """(n_rays, 2) unit vectors, ray k at angle 2*pi*k/n_rays from +x (world frame:
    the vehicles are omnidirectional and have no body heading)."""
    a = np.arange(n_rays) * (2 * math.pi / n_rays)
    return np.stack([np.cos(a), np.sin(a)], axis=1)


class ExploredMap:
    """Fine explored-area grid: a cell is explored once a working AUV has been
    within the sonar range of its centre. Cells whose centre lies inside a
    static obstacle are not part of the area `A`."""

    def __init__(self, cfg: HuntConfig, circles: np.ndarray, polys: PolygonSet):
        self.cell = cfg.explore_cell
        self.n = math.ceil(cfg.area_size / self.cell)
        centres_1d = (np.arange(self.n) + 0.5) * self.cell
        xx, yy = np.meshgrid(centres_1d, centres_1d)  # [iy, ix]
        pts = np.stack([xx.ravel(), yy.ravel()], axis=1)
        dist = np.concatenate([nearest_surface(chunk, circles, polys, None, reach=0.0)[0]  # bounded memory
                               for chunk in np.array_split(pts, max(1, len(pts) // 4096))])
        inside = (pts < cfg.area_size).all(axis=1)  # the last row/column may overhang the area
        self.free = ((dist > 0) & inside).reshape(self.n, self.n)
        self.n_free = max(int(self.free.sum()), 1)
        self.range2 = cfg.sensing_range ** 2
        k = math.ceil(cfg.sensing_range / self.cell) + 1  # search window half-width in cells
        self._pad, self._stride = k, self.n + 2 * k
        # grids padded by k never-free cells on every side, so window indices need no bounds checks
        padded = np.zeros((self._stride, self._stride), bool)
        self._flat = padded.ravel()
        self.explored = padded[k:k + self.n, k:k + self.n]  # view: marks land here
        free = np.zeros_like(padded)
        free[k:k + self.n, k:k + self.n] = self.free
        self._free_flat = free.ravel()
        self.n_explored = 0
        o = np.arange(-k, k + 1)
        ox, oy = np.meshgrid(o, o)
        self._win = (oy * self._stride + ox).ravel()  # (W,) flat offsets of the window
        self._wx, self._wy = ox.ravel() * self.cell, oy.ravel() * self.cell  # (W,) metres
        m = cfg.map_cells
        edges = np.linspace(0, self.n, m + 1).astype(int)
        coarse_of = np.searchsorted(edges, np.arange(self.n), side="right") - 1  # fine -> coarse index
        coarse_pad = np.zeros((self._stride, self._stride), np.intp)
        coarse_pad[k:k + self.n, k:k + self.n] = coarse_of[:, None] * m + coarse_of[None, :]
        self._coarse_of_cell = coarse_pad.ravel()
        self._coarse_free = np.bincount(self._coarse_of_cell[self._free_flat], minlength=m * m)
        self._coarse_explored = np.zeros(m * m, np.int64)
        self._coarse = np.where(self._coarse_free > 0, 0.0, 1.0).astype(np.float32).reshape(m, m)

    def mark(self, positions: np.ndarray) -> int:
        """Mark cells within range of `positions` (P, 2); returns how many free
        cells became explored."""
        if not len(positions):
            return 0
        base = np.floor(positions * (1.0 / self.cell))
        np.maximum(base, 0, out=base)
        np.minimum(base, self.n - 1, out=base)
        centre = (base + 0.5) * self.cell - positions  # (P, 2) own cell centre relative to the position
        dx = centre[:, :1] + self._wx  # (P, W)
        dy = centre[:, 1:] + self._wy
        ok = dx * dx + dy * dy <= self.range2
        flat = ((base[:, 1] + self._pad) * self._stride + base[:, 0] + self._pad).astype(np.intp)
        idx = (flat[:, None] + self._win)[ok]
        idx = idx[~self._flat[idx]]
        if not len(idx):
            return 0
        if len(positions) > 1:
            idx = np.unique(idx)
        self._flat[idx] = True
        idx = idx[self._free_flat[idx]]
        if len(idx):
            self.n_explored += len(idx)
            self._coarse_explored += np.bincount(self._coarse_of_cell[idx], minlength=len(self._coarse_explored))
            frac = np.where(self._coarse_free > 0, self._coarse_explored / np.maximum(self._coarse_free, 1), 1.0)
            self._coarse = frac.astype(np.float32).reshape(self._coarse.shape)
        return len(idx)

    @property
    def coverage(self) -> float:
        """Explored fraction of the free area, A_alpha / A."""
        return self.n_explored / self.n_free

    @property
    def coarse(self) -> np.ndarray:
        """(map_cells, map_cells) explored fraction per coarse cell, rows = y."""
        return self._coarse


class TeamKnowledge:
    """What the pursuer team knows about the targets (global, instant sharing)."""

    def __init__(self, n_targets: int, sensing_range: float):
        self.range2 = sensing_range * sensing_range
        self.found = np.zeros(n_targets, bool)
        self.sensed = np.zeros(n_targets, bool)
        self.pos = np.zeros((n_targets, 2))
        self.vel = np.zeros((n_targets, 2))
        self.seen_at = np.zeros(n_targets)

    def update(self, d2: np.ndarray, working: np.ndarray, target_pos: np.ndarray, target_vel: np.ndarray,
               time: float) -> np.ndarray:
        """Sense targets within range of working AUVs, given squared target-AUV
        distances `d2` (T, A); returns the newly found mask."""
        self.sensed = ((d2 <= self.range2) & working).any(axis=1)
        new = self.sensed & ~self.found
        s = self.sensed
        if s.any():
            self.found |= s
            self.pos[s] = target_pos[s]
            self.vel[s] = target_vel[s]
            self.seen_at[s] = time
        return new
