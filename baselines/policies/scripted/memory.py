"""The team's obstacle memory: sonar hits on a fine grid, and the obstacle points the fields avoid."""

from __future__ import annotations

import math

import numpy as np

from auv_hunt_env import HuntConfig

from ..protocol import entry, helper, njit

__all__ = ["ObstacleMemory"]


class ObstacleMemory:
    """Sonar hit points on a fine grid (cell 0.5 m), shared by the team; a cell is forgotten when a ray
    passes through it or after `ttl` seconds."""

    def __init__(self, config: HuntConfig, cell: float = 0.5, ttl: float = 60.0):
        self.cell, self.ttl, self.range = cell, ttl, config.sensing_range
        self.n = math.ceil(config.area_size / cell)
        self.seen = np.full(self.n * self.n, -np.inf)
        self.point = np.zeros((self.n * self.n, 2))
        self.samples = np.arange(cell, self.range, cell)

    def update(self, pos: np.ndarray, sonar: np.ndarray, dirs: np.ndarray, time: float) -> None:
        """Clear the cells the rays (P, R) from `pos` (P, 2) pass through, then remember their hits."""
        _update(self.seen, self.point, pos, sonar, dirs, self.samples, self.cell, self.n, self.range, time)

    def _cells(self, reach: float) -> int:
        return math.ceil(reach / self.cell)

    def near(self, pos: np.ndarray, reach: float, time: float) -> tuple[np.ndarray, np.ndarray]:
        """Remembered points within a square window of half-side `reach` around each position:
        (P, W, 2) points and (P, W) valid mask."""
        return entry(_window)(self.seen, self.point, self.cell, self.n, self.ttl, np.asarray(pos, float),
                              self._cells(reach), time)

    def valid_near(self, point: np.ndarray, reach: float, time: float) -> np.ndarray:
        """(Q, 2) the valid remembered points in the window of half-side `reach` around one `point` (2,)."""
        return _points(self.seen, self.point, self.cell, self.n, self.ttl, np.asarray(point, float),
                       self._cells(reach), time)

    def obstacle_points(self, pos: np.ndarray, reach: float, time: float, area: float, broken: np.ndarray,
                        radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per position (P, 2): the `near` points, the nearest point of each wall and the `broken` AUVs,
        as points (P, Q, 2), valid (P, Q) and body distances (P, Q) (`radius`; 2 `radius` for AUVs)."""
        return _obstacle_points(self.seen, self.point, self.cell, self.n, self.ttl, pos, self._cells(reach),
                                time, area, broken, radius)


# kernels (the grid is flat, row-major: cell iy * n + ix) ------------------------------------------


@helper
def cell_index(x, y, cell, n):
    """Flat index of the grid cell of (x, y), clamped to the grid."""
    ix = min(max(math.floor(x / cell), 0), n - 1)  # math.floor gives an int in numba
    iy = min(max(math.floor(y / cell), 0), n - 1)
    return iy * n + ix


@njit
def _update(seen, point, pos, sonar, dirs, samples, cell, n, sense_range, time):
    """Forget the cells the rays pass through (up to 2 cells short of the hit), then store the hits."""
    P, R = sonar.shape
    for r in range(P):
        for q in range(R):
            lim = sonar[r, q] - 2 * cell
            for s in samples:
                if s < lim:
                    seen[cell_index(pos[r, 0] + s * dirs[q, 0], pos[r, 1] + s * dirs[q, 1], cell, n)] = -np.inf
    for r in range(P):
        for q in range(R):
            if sonar[r, q] < sense_range - 1e-3:
                hx = pos[r, 0] + sonar[r, q] * dirs[q, 0]
                hy = pos[r, 1] + sonar[r, q] * dirs[q, 1]
                k = cell_index(hx, hy, cell, n)
                seen[k] = time
                point[k, 0] = hx
                point[k, 1] = hy


@helper
def _window(seen, point, cell, n, ttl, pos, w, time):
    """(P, (2w+1)^2, 2) remembered points of the cells within `w` cells of each position (row-major,
    y outer) and their (P, W) validity (inside the grid and seen less than `ttl` ago)."""
    side = 2 * w + 1
    P = len(pos)
    pts = np.empty((P, side * side, 2))
    valid = np.empty((P, side * side), np.bool_)
    for r in range(P):
        cx = math.floor(pos[r, 0] / cell)
        cy = math.floor(pos[r, 1] / cell)
        for a in range(side):
            iy = cy + a - w
            for b in range(side):
                ix = cx + b - w
                inside = ix >= 0 and ix < n and iy >= 0 and iy < n
                k = iy * n + ix if inside else 0
                q = a * side + b
                pts[r, q, 0] = point[k, 0]
                pts[r, q, 1] = point[k, 1]
                valid[r, q] = inside and time - seen[k] < ttl
    return pts, valid


@njit
def _points(seen, point, cell, n, ttl, pos, w, time):
    """(Q, 2) the valid remembered points within `w` cells of the single position `pos` (2,), in window order."""
    pts, valid = _window(seen, point, cell, n, ttl, pos.reshape((1, 2)), w, time)
    return pts[0][valid[0]]


@njit
def _obstacle_points(seen, point, cell, n, ttl, pos, w, time, area, broken, radius):
    """Per position (P, 2): the window's remembered points, the nearest point of each of the four walls and
    the `broken` AUVs (B, 2), as points (P, Q, 2), valid (P, Q) and body distances (P, Q)
    (`radius`, `radius` and 2 `radius`)."""
    mem, mval = _window(seen, point, cell, n, ttl, pos, w, time)
    P, W = mval.shape
    B = len(broken)
    Q = W + 4 + B
    pts = np.empty((P, Q, 2))
    valid = np.empty((P, Q), np.bool_)
    body = np.empty((P, Q))
    for r in range(P):
        for q in range(W):
            pts[r, q, 0], pts[r, q, 1] = mem[r, q, 0], mem[r, q, 1]
            valid[r, q] = mval[r, q]
        for q in range(W, Q):
            valid[r, q] = True
        for q in range(W + 4):
            body[r, q] = radius
        x, y = pos[r, 0], pos[r, 1]
        pts[r, W, 0], pts[r, W, 1] = 0.0, y
        pts[r, W + 1, 0], pts[r, W + 1, 1] = area, y
        pts[r, W + 2, 0], pts[r, W + 2, 1] = x, 0.0
        pts[r, W + 3, 0], pts[r, W + 3, 1] = x, area
        for b in range(B):
            pts[r, W + 4 + b, 0], pts[r, W + 4 + b, 1] = broken[b, 0], broken[b, 1]
            body[r, W + 4 + b] = 2 * radius
    return pts, valid, body
