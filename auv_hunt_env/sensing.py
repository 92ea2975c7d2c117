"""What the AUVs perceive beyond their sonar: communication groups, the explored-area grid (and each
group's view of it), and what each AUV knows of the targets (sensed, then shared in its group).

The sonar itself (ray casts against walls and obstacles) is `geometry.Sonar`."""

from __future__ import annotations

import math

import numpy as np

from .config import HuntConfig
from .geometry import PolygonSet, covered, ray_directions  # ray_directions: re-exported (its old home)
from .jit import entry, helper, inline, njit
from .structs import KernelData, LazyBundle, bundle

__all__ = ["ray_directions", "pair_offsets", "comm_groups", "ExploredMap", "MapData", "TeamKnowledge",
           "KnowledgeData", "sense_targets", "mark_explored", "merge_views", "mark_group_views"]


@inline
def pair_offsets(a: np.ndarray, b: np.ndarray, rel: np.ndarray, d2: np.ndarray) -> None:
    """Fill `rel` (J, I, 2) with a[j] - b[i] for every pair (j, i) and `d2` (J, I) with their squared lengths."""
    for j in range(a.shape[0]):
        for i in range(b.shape[0]):
            x, y = a[j, 0] - b[i, 0], a[j, 1] - b[i, 1]
            rel[j, i, 0], rel[j, i, 1] = x, y
            d2[j, i] = x * x + y * y


@njit
def comm_groups(pos: np.ndarray, working: np.ndarray, comm_range: float) -> np.ndarray:
    """(A,) label of each AUV's communication group: working AUVs linked by
    chains of hops of at most `comm_range` (inf: one group of every AUV) share a
    label, the smallest index in the group; a broken AUV is alone."""
    n = pos.shape[0]
    label = np.arange(n)
    if comm_range == np.inf:
        label[:] = 0
        return label
    r2 = comm_range * comm_range
    for i in range(n):  # flood fill from the lowest unlabelled working AUV
        if not working[i] or label[i] != i:
            continue
        stack = [i]
        while stack:
            k = stack.pop()
            for m in range(i + 1, n):
                if working[m] and label[m] == m and m != k:
                    dx, dy = pos[m, 0] - pos[k, 0], pos[m, 1] - pos[k, 1]
                    if dx * dx + dy * dy <= r2:
                        label[m] = i
                        stack.append(m)
    return label


class MapData(KernelData):
    """What the marking kernels read and update of an `ExploredMap`.

    Window geometry: `cell` (m), `n` cells a side, `range2` (m^2), `pad` cells of padding, `stride` of
    the padded grid, `win` (W,) flat offsets of the search window and `wx`, `wy` (W,) their metres.
    Shared: `free` (padded flat) cell mask, `coarse_of` each cell's coarse index, `coarse_free` free
    cells per coarse cell. The team's map: `explored` (padded flat), `coarse_explored` counts, `coarse`
    fractions. Per-AUV views (none without them): `views` (V, cells), `view_counts`, `view_coarse`.
    """

    FIELDS = ("cell", "n", "range2", "pad", "stride", "win", "wx", "wy", "free", "coarse_of", "coarse_free",
              "explored", "coarse_explored", "coarse", "views", "view_counts", "view_coarse")


make_map_data = bundle(MapData)


class ExploredMap:
    """Fine explored-area grid: a cell is explored once a working AUV has been
    within the sonar range of its centre. Cells whose centre lies inside a
    static obstacle are not part of the area `A`.

    With `n_views` (a finite communication range), each AUV also keeps its own
    view: the cells explored by its communication group, merged when groups join.
    """

    def __init__(self, cfg: HuntConfig, circles: np.ndarray, polys: PolygonSet, n_views: int = 0):
        self.cell = cfg.explore_cell
        self.n = math.ceil(cfg.area_size / self.cell)
        centres_1d = (np.arange(self.n) + 0.5) * self.cell
        xx, yy = np.meshgrid(centres_1d, centres_1d)  # [iy, ix]
        pts = np.stack([xx.ravel(), yy.ravel()], axis=1)
        inside = (pts < cfg.area_size).all(axis=1)  # the last row/column may overhang the area
        self.free = (~covered(pts, circles, polys) & inside).reshape(self.n, self.n)
        self.n_free = max(int(self.free.sum()), 1)
        self.range2 = cfg.sensing_range ** 2
        # search window half-width in cells: a position lies within half a cell of its cell's centre,
        # so the cells in range are at most range / cell + 1/2 cells away
        k = math.ceil(cfg.sensing_range / self.cell + 0.5)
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
        self.n_views = n_views
        self._view_coarse = np.repeat(self._coarse.reshape(1, -1), n_views, axis=0)
        self.kernel_fields = MapData.values(
            cell=self.cell, n=self.n, range2=self.range2, pad=self._pad, stride=self._stride, win=self._win,
            wx=self._wx, wy=self._wy, free=self._free_flat, coarse_of=self._coarse_of_cell,
            coarse_free=self._coarse_free, explored=self._flat, coarse_explored=self._coarse_explored,
            coarse=self._coarse.reshape(-1), views=np.zeros((n_views, len(self._flat)), bool),
            view_counts=np.zeros((n_views, m * m), np.int64), view_coarse=self._view_coarse)

    kernel_data = LazyBundle(MapData)

    def mark(self, positions: np.ndarray) -> int:
        """Mark cells within range of `positions` (P, 2); returns how many free
        cells became explored."""
        positions = np.ascontiguousarray(positions, float).reshape(-1, 2)
        new = entry(mark_explored)(positions, np.ones(len(positions), bool), self.kernel_data)
        self.n_explored += new
        return new

    def mark_views(self, positions: np.ndarray, working: np.ndarray, groups: np.ndarray,
                   previous_groups: np.ndarray) -> None:
        """Update every AUV's view (`n_views` AUVs): groups that joined since
        `previous_groups` pool their views, then each working AUV's cells within
        range land in the views of its whole group."""
        merge_views(groups, previous_groups, self.kernel_data)
        mark_group_views(np.ascontiguousarray(positions, float), working, groups, self.kernel_data)

    def coarse_views(self) -> np.ndarray:
        """(n_views or 1, map_cells**2) coarse explored fractions each AUV sees (one shared row without views)."""
        return self._view_coarse if self.n_views else self._coarse.reshape(1, -1)

    @property
    def coverage(self) -> float:
        """Explored fraction of the free area, A_alpha / A."""
        return self.n_explored / self.n_free

    @property
    def coarse(self) -> np.ndarray:
        """(map_cells, map_cells) explored fraction per coarse cell, rows = y."""
        return self._coarse


class KnowledgeData(KernelData):
    """A `TeamKnowledge`'s arrays (updated in place by `sense_targets`) and its `range2` (m^2)."""

    FIELDS = ("range2", "found", "sensed", "known", "pos", "vel", "seen_at")


make_knowledge_data = bundle(KnowledgeData)


class TeamKnowledge:
    """What each AUV knows about the targets. An AUV senses the targets within
    `sensing_range`; its communication group (all AUVs by default: global,
    instant sharing) shares the latest information of each target.

    `found` (T,): sensed by some AUV at least once; `sensed` (T,): sensed now.
    Per AUV: `known` (A, T), last `pos` and `vel` (A, T, 2), `seen_at` (A, T)."""

    def __init__(self, n_auvs: int, n_targets: int, sensing_range: float):
        self.range2 = sensing_range * sensing_range
        self.found = np.zeros(n_targets, bool)
        self.sensed = np.zeros(n_targets, bool)
        self.known = np.zeros((n_auvs, n_targets), bool)
        self.pos = np.zeros((n_auvs, n_targets, 2))
        self.vel = np.zeros((n_auvs, n_targets, 2))
        self.seen_at = np.zeros((n_auvs, n_targets))
        self.kernel_fields = KnowledgeData.values(range2=self.range2, found=self.found, sensed=self.sensed,
                                                  known=self.known, pos=self.pos, vel=self.vel, seen_at=self.seen_at)

    kernel_data = LazyBundle(KnowledgeData)

    def update(self, d2: np.ndarray, working: np.ndarray, target_pos: np.ndarray, target_vel: np.ndarray,
               time: float, groups: np.ndarray, limits=None) -> np.ndarray:
        """Sense targets within range of working AUVs, given squared target-AUV
        distances `d2` (T, A), then share within the communication `groups`
        (A,); returns the newly found mask. `limits`: a `limits.LimitsData` (default None: no limits)."""
        new = np.zeros(len(self.found), bool)
        entry(sense_targets)(d2, working, target_pos, target_vel, time, groups, self.kernel_data, new, limits)
        return new


@helper
def sense_targets(d2, working, target_pos, target_vel, time, groups, knowledge, new, limits):
    """`TeamKnowledge.update` in place (`knowledge`: its `KnowledgeData`): each AUV's own sightings,
    then every member of a group takes the group's latest information of each target. `limits`
    (`limits.LimitsData`, or None when every limit is off: that code is then not compiled): detections,
    position noise, and sharing what the members knew `delay` steps ago."""
    range2, found, sensed, known = knowledge.range2, knowledge.found, knowledge.sensed, knowledge.known
    pos, vel, seen_at = knowledge.pos, knowledge.vel, knowledge.seen_at
    n_targets, n_auvs = d2.shape
    for j in range(n_targets):
        sensed[j] = False
        for i in range(n_auvs):
            if not (working[i] and d2[j, i] <= range2):
                continue
            if limits is not None and not limits.detect[j, i]:
                continue
            sensed[j] = True
            known[i, j] = True
            pos[i, j, 0], pos[i, j, 1] = target_pos[j, 0], target_pos[j, 1]
            if limits is not None and limits.noisy:
                pos[i, j, 0] += limits.target_noise[i, j, 0]
                pos[i, j, 1] += limits.target_noise[i, j, 1]
            vel[i, j, 0], vel[i, j, 1] = target_vel[j, 0], target_vel[j, 1]
            seen_at[i, j] = time
        if sensed[j]:
            new[j] = not found[j]
            found[j] = True
        if limits is not None and limits.delay > 0 and limits.filled[0]:
            _share_delayed(j, groups, known, pos, vel, seen_at, limits)
            continue
        for i in range(n_auvs):
            best = -1
            for k in range(n_auvs):
                if groups[k] == groups[i] and known[k, j] and (best < 0 or seen_at[k, j] > seen_at[best, j]):
                    best = k
            if best >= 0 and best != i:
                known[i, j] = True
                pos[i, j, 0], pos[i, j, 1] = pos[best, j, 0], pos[best, j, 1]
                vel[i, j, 0], vel[i, j, 1] = vel[best, j, 0], vel[best, j, 1]
                seen_at[i, j] = seen_at[best, j]


@njit
def _share_delayed(j, groups, known, pos, vel, seen_at, limits):
    """Target `j`: each AUV takes its group members' information as it was `limits.delay` steps ago,
    where it is newer than its own."""
    h = limits.head[0]
    k_known, k_pos, k_vel, k_seen = limits.hist_known[h], limits.hist_kpos[h], limits.hist_kvel[h], limits.hist_seen[h]
    n_auvs = groups.shape[0]
    for i in range(n_auvs):
        best = -1
        for k in range(n_auvs):
            if k != i and groups[k] == groups[i] and k_known[k, j] and (best < 0 or k_seen[k, j] > k_seen[best, j]):
                best = k
        if best >= 0 and (not known[i, j] or k_seen[best, j] > seen_at[i, j]):
            known[i, j] = True
            pos[i, j, 0], pos[i, j, 1] = k_pos[best, j, 0], k_pos[best, j, 1]
            vel[i, j, 0], vel[i, j, 1] = k_vel[best, j, 0], k_vel[best, j, 1]
            seen_at[i, j] = k_seen[best, j]


@inline
def _window(position, m):
    """(x, y) of the centre of the cell holding `position`, relative to it, and
    that cell's flat index in the padded grid of `m` (`MapData`)."""
    cell, n, pad, stride = m.cell, m.n, m.pad, m.stride
    bx = min(max(math.floor(position[0] * (1.0 / cell)), 0), n - 1)
    by = min(max(math.floor(position[1] * (1.0 / cell)), 0), n - 1)
    return (bx + 0.5) * cell - position[0], (by + 0.5) * cell - position[1], (by + pad) * stride + bx + pad


@helper
def mark_explored(positions, use, m):
    """Mark the window cells within range of each position `positions[p]` with `use[p]` in the team's map
    of `m` (`MapData`); update the coarse counts and fractions; return the number of free cells newly explored."""
    range2, win, wx, wy = m.range2, m.win, m.wx, m.wy
    explored, free, coarse_of, coarse_explored, coarse_free, coarse = (
        m.explored, m.free, m.coarse_of, m.coarse_explored, m.coarse_free, m.coarse)
    new = 0
    for p in range(positions.shape[0]):
        if not use[p]:
            continue
        cx, cy, base = _window(positions[p], m)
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


@inline
def _set_view(k, idx, views, free, coarse_of, counts, coarse_free, coarse):
    """Mark cell `idx` in view `k` (with its coarse count) if it is not yet."""
    if not views[k, idx]:
        views[k, idx] = True
        if free[idx]:
            c = coarse_of[idx]
            counts[k, c] += 1
            coarse[k, c] = counts[k, c] / coarse_free[c]


@njit
def merge_views(groups, previous, m):
    """Pool the views (of `m`, `MapData`) of each group whose members were in different groups before."""
    views, free, coarse_of, counts, coarse_free, coarse = (
        m.views, m.free, m.coarse_of, m.view_counts, m.coarse_free, m.view_coarse)
    n = groups.shape[0]
    for g in range(n):
        members = np.flatnonzero(groups == g)
        if len(members) < 2 or (previous[members] == previous[members[0]]).all():
            continue
        for idx in range(views.shape[1]):
            seen = False
            for k in members:
                seen = seen or views[k, idx]
            if seen:
                for k in members:
                    _set_view(k, idx, views, free, coarse_of, counts, coarse_free, coarse)


@njit
def mark_group_views(positions, working, groups, m):
    """`mark_explored` for the views of `m` (`MapData`): each working AUV's cells go to every member of its group."""
    range2, win, wx, wy = m.range2, m.win, m.wx, m.wy
    views, free, coarse_of, counts, coarse_free, coarse = (
        m.views, m.free, m.coarse_of, m.view_counts, m.coarse_free, m.view_coarse)
    for p in range(positions.shape[0]):
        if not working[p]:
            continue
        members = np.flatnonzero(groups == groups[p])
        cx, cy, base = _window(positions[p], m)
        for w in range(win.shape[0]):
            dx, dy = cx + wx[w], cy + wy[w]
            if dx * dx + dy * dy <= range2 and not views[p, base + win[w]]:
                for k in members:
                    _set_view(k, base + win[w], views, free, coarse_of, counts, coarse_free, coarse)
