"""Drift-aware search: where the targets not found yet can be, when a current carries them.

Targets drift with the water like the AUVs do. A target that was outside the
sensed area when the team swept it can be carried into swept ground afterwards,
and targets pile up against downstream walls that were explored long before.
The explore goals of `ScriptedTeam` (the nearest unexplored coarse cell, then
cells unseen for `stale_time`) cannot see that; in a 0.1 m/s current that is
where uncompensated IPF loses its time (README, current-aware IPF).

`DriftSearch` keeps a particle belief of the position of a target not found
yet: `search_particles` particles drawn uniformly over the area at reset. Each
step every particle moves with the current estimated at its coarse cell
(`CurrentMap`: the latest own-motion estimate of an AUV in that cell, else that of
the nearest cell with one), plus a random walk of diffusion
`search_diffusion` (the targets' wander); it stays inside the area (a particle
pressed against a wall stays there, like a target), and it is removed once a
working AUV is within `sensing_range` of it (no target was seen there).
Obstacles are ignored (particles pass through them). A coarse cell holding at
least `search_threshold` times its initial share of the particles
(`search_particles / map_cells^2`) is a search candidate: the explore goals
are the nearest candidate cells; with no candidate left, the usual rule
(unexplored, then stale cells) takes over.

No oracle: the current comes from `CurrentEstimator` (own commands against own
observed velocity), the particles' removal from the team's own positions.
"""

from __future__ import annotations

import math

import numpy as np

from auv_hunt_env import HuntConfig
from auv_hunt_env.jit import zeros2

from ..protocol import njit
from .memory import cell_index

__all__ = ["DriftSearch", "CurrentMap", "RESAMPLE_BELOW"]

RESAMPLE_BELOW = 0.5  # fraction of the particles alive below which they are drawn again from the live ones


class CurrentMap:
    """The current on the coarse map cells, from the AUVs' own estimates: each cell keeps the latest estimate
    of a working AUV inside it (`value`, `stamp` the time, -inf: never); `field` fills the others from the
    nearest cell that has one."""

    def __init__(self, config: HuntConfig):
        m = config.map_cells
        self.m, self.side = m, config.area_size / m
        self.value = np.zeros((m * m, 2))
        self.stamp = np.full(m * m, -np.inf)

    def update(self, pos: np.ndarray, estimate: np.ndarray, time: float) -> None:
        """Store each AUV's `estimate` (K, 2) in the cell of its position `pos` (K, 2)."""
        _store(self.value, self.stamp, pos, estimate, self.side, self.m, time)

    def field(self, centres: np.ndarray) -> np.ndarray:
        """(m*m, 2) the current in every cell: its own estimate, else that of the nearest cell (by centre
        distance, `centres` (m*m, 2)) that has one; zero while none has."""
        return _nearest_fill(self.value, self.stamp, centres)

    def merge(self, other: CurrentMap) -> None:
        """Keep the newer value of each cell."""
        newer = other.stamp > self.stamp
        self.value[newer] = other.value[newer]
        self.stamp[newer] = other.stamp[newer]


class DriftSearch:
    """Particles for a target not found yet, carried by the estimated current (see the module docstring)."""

    def __init__(self, config: HuntConfig, n: int, diffusion: float, threshold: float, weight: float,
                 seed: int | None):
        c = config
        self.weight = weight
        g = (np.arange(c.map_cells) + 0.5) * (c.area_size / c.map_cells)
        xx, yy = np.meshgrid(g, g)  # [iy, ix]
        self.centres = np.stack([xx.ravel(), yy.ravel()], axis=1)
        self.config = c
        self.m, self.side = c.map_cells, c.area_size / c.map_cells
        self.lo, self.hi = c.target_radius, c.area_size - c.target_radius
        self.sigma = math.sqrt(2.0 * diffusion * c.dt)  # random-walk step (m) per control step
        self.min_count = threshold * n / (self.m * self.m)
        self.rng = np.random.default_rng(seed)
        self.pos = self.rng.uniform(self.lo, self.hi, (n, 2))
        self.alive = np.ones(n, bool)
        self.currents = CurrentMap(c)
        self.support = 1.0  # fraction of the cells that are candidates (after the last update)

    def update(self, sensors: np.ndarray, at: np.ndarray, estimate: np.ndarray, time: float) -> None:
        """One control step: record the current `estimate` (K, 2) AUVs made at positions `at` (K, 2) (K = 0:
        nothing known yet; the particles then only wander), move the particles and remove those within
        sensing range of the working AUVs' positions `sensors` (W, 2)."""
        self.currents.update(at, estimate, time)
        field = self.currents.field(self.centres)
        jitter = self.rng.standard_normal(self.pos.shape) * self.sigma if self.sigma > 0 else _NO_JITTER
        _advance(self.pos, self.alive, field, jitter, self.side, self.m, self.config.dt, self.lo, self.hi, sensors,
                 self.config.sensing_range ** 2)
        n_alive = int(self.alive.sum())
        if n_alive < RESAMPLE_BELOW * len(self.alive):
            self._resample(n_alive)
        self.support = float(self.candidates().mean())

    def _resample(self, n_alive: int) -> None:
        """Draw every particle again from the live ones, spread by a quarter cell (uniform over the area
        when none is left: the belief was wrong, start over)."""
        n = len(self.alive)
        if n_alive == 0:
            self.pos = self.rng.uniform(self.lo, self.hi, (n, 2))
        else:
            live = self.pos[self.alive]
            pick = live[self.rng.integers(0, n_alive, n)]
            self.pos = np.clip(pick + self.rng.standard_normal((n, 2)) * (self.side / 4), self.lo, self.hi)
        self.alive = np.ones(n, bool)

    def counts(self) -> np.ndarray:
        """(m*m,) particles alive in each coarse cell (row-major, [iy * m + ix], as the explored map)."""
        return _count(self.pos, self.alive, self.side, self.m)

    def candidates(self) -> np.ndarray:
        """(m*m,) bool: cells holding at least `search_threshold` of their initial share of the particles."""
        return self.counts() >= self.min_count

    def costs(self, pos: np.ndarray, current: np.ndarray, speed: float) -> np.ndarray:
        """(A, C) cost of sending each AUV (positions `pos` (A, 2), own current estimates `current` (A, 2)) to
        each coarse cell: (travel time + the time to cross one cell at `speed`) / (the cell's share of the
        live particles)^weight. Travel time: the distance over the fastest ground speed toward the cell centre
        (full thrust, the cross-track current cancelled; inf where the current is too strong)."""
        counts = self.counts()
        share = counts / max(int(counts.sum()), 1)
        return _costs(pos, current, self.centres, share, float(speed), self.side / speed, self.weight)

    def merge(self, other: DriftSearch) -> None:
        """Join another group's belief (the same particles from the same reset): a particle removed by either
        is removed; positions stay this belief's; the current maps keep each cell's newer value."""
        self.alive &= other.alive
        self.currents.merge(other.currents)


_NO_JITTER = np.zeros((0, 2))


@njit
def _store(value, stamp, pos, estimate, side, m, time):
    """`CurrentMap.update`."""
    for i in range(len(pos)):
        k = cell_index(pos[i, 0], pos[i, 1], side, m)
        value[k, 0], value[k, 1] = estimate[i, 0], estimate[i, 1]
        stamp[k] = time


@njit
def _nearest_fill(value, stamp, centres):
    """`CurrentMap.field`."""
    C = len(value)
    out = zeros2(C)
    for k in range(C):
        best, bd = -1, np.inf
        for q in range(C):
            if stamp[q] > -np.inf:
                d = (centres[q, 0] - centres[k, 0]) ** 2 + (centres[q, 1] - centres[k, 1]) ** 2
                if d < bd:
                    best, bd = q, d
        if best >= 0:
            out[k, 0], out[k, 1] = value[best, 0], value[best, 1]
    return out


@njit
def _advance(pos, alive, field, jitter, side, m, dt, lo, hi, auvs, r2):
    """`DriftSearch.update` after the map: move each live particle by its cell's current `field` (m*m, 2)
    times `dt` plus `jitter` (empty: none), clip it to [lo, hi], remove it if within sqrt(r2) of one of `auvs`."""
    for q in range(len(pos)):
        if not alive[q]:
            continue
        k = cell_index(pos[q, 0], pos[q, 1], side, m)
        x, y = pos[q, 0] + field[k, 0] * dt, pos[q, 1] + field[k, 1] * dt
        if len(jitter):
            x, y = x + jitter[q, 0], y + jitter[q, 1]
        x, y = min(max(x, lo), hi), min(max(y, lo), hi)
        pos[q, 0], pos[q, 1] = x, y
        for i in range(len(auvs)):
            if (x - auvs[i, 0]) ** 2 + (y - auvs[i, 1]) ** 2 <= r2:
                alive[q] = False
                break


@njit
def _count(pos, alive, side, m):
    out = np.empty(m * m, np.int64)
    for k in range(m * m):
        out[k] = 0
    for q in range(len(pos)):
        if alive[q]:
            out[cell_index(pos[q, 0], pos[q, 1], side, m)] += 1
    return out


@njit
def _costs(pos, current, centres, share, speed, cross, weight):
    """`DriftSearch.costs`."""
    A, C = len(pos), len(centres)
    out = np.empty((A, C))
    for i in range(A):
        c0, c1 = current[i, 0], current[i, 1]
        for k in range(C):
            dx, dy = centres[k, 0] - pos[i, 0], centres[k, 1] - pos[i, 1]
            dist = math.sqrt(dx * dx + dy * dy)
            if dist > 1e-9:
                par = (c0 * dx + c1 * dy) / dist
                perp2 = c0 * c0 + c1 * c1 - par * par
                g = math.sqrt(max(speed * speed - perp2, 0.0)) + par
            else:
                g = speed
            if g <= 1e-9 or share[k] <= 0.0:
                out[i, k] = np.inf
            else:
                out[i, k] = (dist / g + cross) / share[k] ** weight
    return out
