"""Sonar rays, target detection, the explored-area grid and shared team knowledge."""

from __future__ import annotations

import math

import numba
import numpy as np

from .config import HuntConfig
from .geometry import PolygonSet, nearest_surface

__all__ = ["ray_directions", "pair_offsets", "ExploredMap", "TeamKnowledge"]


def ray_directions(n_rays: int) -> np.ndarray:
    """(n_rays, 2) unit vectors, ray k at angle 2*pi*k/n_rays from +x (world frame:
    the vehicles are omnidirectional and have no body heading)."""
    a = np.arange(n_rays) * (2 * math.pi / n_rays)
    return np.stack([np.cos(a), np.sin(a)], axis=1)


@numba.njit(cache=True, nogil=True)
def pair_offsets(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a[j] - b[i] for every pair (j, i), shape (J, I, 2); their squared lengths (J, I))."""
    rel = np.empty((a.shape[0], b.shape[0], 2))
    d2 = np.empty((a.shape[0], b.shape[0]))
    for j in range(a.shape[0]):
        for i in range(b.shape[0]):
            x, y = a[j, 0] - b[i, 0], a[j, 1] - b[i, 1]
            rel[j, i, 0], rel[j, i, 1] = x, y
            d2[j, i] = x * x + y * y
    return rel, d2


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
        new = _mark(np.ascontiguousarray(positions, float), self.cell, self.n, self.range2, self._pad, self._stride,
                    self._win, self._wx, self._wy, self._flat, self._free_flat, self._coarse_of_cell,
                    self._coarse_explored, self._coarse_free, self._coarse.reshape(-1))
        self.n_explored += new
        return new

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
        new = np.zeros(len(self.found), bool)
        _sense_targets(d2, working, self.range2, target_pos, target_vel, time, self.found, self.sensed, self.pos,
                       self.vel, self.seen_at, new)
        return new


@numba.njit(cache=True, nogil=True)
def _sense_targets(d2, working, range2, target_pos, target_vel, time, found, sensed, pos, vel, seen_at, new):
    """Targets within range of a working AUV are sensed: refresh what is known of them in place."""
    for j in range(d2.shape[0]):
        sensed[j] = False
        for i in range(d2.shape[1]):
            if working[i] and d2[j, i] <= range2:
                sensed[j] = True
                break
        if sensed[j]:
            new[j] = not found[j]
            found[j] = True
            pos[j] = target_pos[j]
            vel[j] = target_vel[j]
            seen_at[j] = time


@numba.njit(cache=True, nogil=True)
def _mark(positions, cell, n, range2, pad, stride, win, wx, wy, explored, free, coarse_of, coarse_explored,
          coarse_free, coarse):
    """Mark the window cells within range of each position in the padded flat
    grid `explored`; update the coarse counts and fractions; return the number
    of free cells newly explored."""
    new = 0
    for p in range(positions.shape[0]):
        bx = min(max(math.floor(positions[p, 0] * (1.0 / cell)), 0), n - 1)
        by = min(max(math.floor(positions[p, 1] * (1.0 / cell)), 0), n - 1)
        cx = (bx + 0.5) * cell - positions[p, 0]  # own cell centre relative to the position
        cy = (by + 0.5) * cell - positions[p, 1]
        base = (by + pad) * stride + bx + pad
        for w in range(win.shape[0]):
            dx, dy = cx + wx[w], cy + wy[w]
            idx = base + win[w]
            if dx * dx + dy * dy <= range2 and not explored[idx]:
                explored[idx] = True
                if free[idx]:
                    new += 1
                    k = coarse_of[idx]
                    coarse_explored[k] += 1
                    coarse[k] = coarse_explored[k] / coarse_free[k]
    return new
