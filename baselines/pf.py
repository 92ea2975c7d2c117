"""PF baseline (SPEC 6.2) and the machinery every scripted team shares.

`ScriptedTeam` holds what a team remembers from its observations: a shared
obstacle memory built from the sonar hits (rays passing through a cell clear
it, so moving obstacles leave no ghosts), per-AUV exploration goals on the
coarse explored map (kept until explored), and the local-minimum escape of
SPEC 6.1 item 6. `PF` adds the plain potential field: every AUV that knows an
uncaught target is attracted to the nearest one, the others explore toward
their own nearest unexplored cell; Ge-Cui obstacle repulsion, AUV-AUV safety
repulsion and the safety filter apply in every mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_hunt_env import HuntConfig, ObservationLayout

from . import fields as F
from .protocol import TeamView, check_params, decode_team, to_actions, validate_ranges

__all__ = ["PF", "PFParams", "ScriptedTeam", "ObstacleMemory", "FieldParams"]


@dataclass(frozen=True)
class FieldParams:
    """Shared by PF and IPF (SPEC 6.1 items 2, 5, 6). Speeds are fractions of v_A, lengths metres."""

    k_explore: float = 1.0  # eq. 2 first case gain on (N_u/N) / max(A_u/A, 0.05); result clipped to 1
    k_pursuit: float = 0.4  # 1/s, eq. 2 second case pull k (h - p)
    d1: float = 6.0  # obstacle influence range
    eta: float = 0.3  # Ge-Cui gain (m^3/s)
    agent_reach: float = 2.5  # AUV-AUV safety repulsion range (centre distance)
    safety_margin: float = 0.4  # closest approach (clearance) to a sensed surface
    safety_tau: float = 1.0  # s: approach speed allowed per metre of clearance above the margin
    explored_threshold: float = 0.95  # coarse cell counts as explored at this fraction
    stale_time: float = 200.0  # s: when everything is explored, revisit cells unseen this long
    escape_window: float = 20.0  # s
    escape_progress: float = 0.3  # fraction of v_A * window
    escape_far: float = 6.0  # m: only when farther than this from the goal
    escape_time: float = 10.0  # s following the tangent
    escape_ban: float = 60.0  # s the dropped explore goal stays banned

    _RANGES = {
        "k_explore": (0.0, 10.0), "k_pursuit": (0.01, 10.0), "d1": (0.5, 15.0), "eta": (0.0, 100.0),
        "agent_reach": (0.0, 20.0), "safety_margin": (0.0, 5.0), "safety_tau": (0.1, 60.0),
        "explored_threshold": (0.05, 1.0), "stale_time": (0.0, 1e6), "escape_window": (1.0, 600.0),
        "escape_progress": (0.0, 1.0), "escape_far": (0.0, 200.0), "escape_time": (0.0, 600.0),
        "escape_ban": (0.0, 6000.0),
    }

    def __post_init__(self) -> None:
        validate_ranges(self, self._RANGES)


@dataclass(frozen=True)
class PFParams(FieldParams):
    """PF parameters (same field as IPF, no cooperation terms)."""


class ObstacleMemory:
    """Sonar hit points on a fine grid (cell 0.5 m), shared by the team; a cell is forgotten when a ray
    passes through it or after `ttl` seconds."""

    def __init__(self, config: HuntConfig, cell: float = 0.5, ttl: float = 60.0):
        self.cell, self.ttl, self.range = cell, ttl, config.sensing_range
        self.n = math.ceil(config.area_size / cell)
        self.seen = np.full(self.n * self.n, -np.inf)
        self.point = np.zeros((self.n * self.n, 2))
        self.samples = np.arange(cell, self.range, cell)
        self._windows: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _index(self, pts: np.ndarray) -> np.ndarray:
        ij = np.clip(np.floor(pts / self.cell).astype(np.intp), 0, self.n - 1)
        return ij[..., 1] * self.n + ij[..., 0]

    def update(self, pos: np.ndarray, sonar: np.ndarray, dirs: np.ndarray, time: float) -> None:
        s = self.samples
        free = s[None, None, :] < sonar[:, :, None] - 2 * self.cell  # (P, R, S)
        pts = pos[:, None, None, :] + s[None, None, :, None] * dirs[None, :, None, :]
        self.seen[self._index(pts[free])] = -np.inf
        hit = sonar < self.range - 1e-3
        hp = (pos[:, None, :] + sonar[..., None] * dirs[None])[hit]
        idx = self._index(hp)
        self.seen[idx] = time
        self.point[idx] = hp

    def near(self, pos: np.ndarray, reach: float, time: float) -> tuple[np.ndarray, np.ndarray]:
        """Remembered points within a square window of half-side `reach` around each position:
        (P, W, 2) points and (P, W) valid mask."""
        w = math.ceil(reach / self.cell)
        if w not in self._windows:
            o = np.arange(-w, w + 1)
            self._windows[w] = tuple(a.ravel() for a in np.meshgrid(o, o))
        ox, oy = self._windows[w]
        ij = np.floor(pos / self.cell).astype(np.intp)
        ix, iy = ij[:, :1] + ox, ij[:, 1:] + oy
        inside = (ix >= 0) & (ix < self.n) & (iy >= 0) & (iy < self.n)
        idx = np.where(inside, iy * self.n + ix, 0)
        valid = inside & (time - self.seen[idx] < self.ttl)
        return self.point[idx], valid


def ray_directions(n_rays: int) -> np.ndarray:
    a = np.arange(n_rays) * (2 * math.pi / n_rays)
    return np.stack([np.cos(a), np.sin(a)], axis=1)


class ScriptedTeam:
    """Base of the scripted team policies: decoding, memory, explore goals, escape, the obstacle field."""

    params_cls: type = FieldParams
    exclusive_goals = False  # True: explorers avoid the cells other explorers head for

    def __init__(self, config: HuntConfig | None = None, **params):
        self.config = config if config is not None else HuntConfig()
        self.params = check_params(self.params_cls, params)
        self.layout = ObservationLayout("pursuers", self.config)
        self.dirs = ray_directions(self.config.n_rays)
        c = self.config
        m = c.map_cells
        side = c.area_size / m
        g = (np.arange(m) + 0.5) * side
        xx, yy = np.meshgrid(g, g)  # [iy, ix]
        self.cell_centres = np.stack([xx.ravel(), yy.ravel()], axis=1)
        self.hist_len = max(1, round(self.params.escape_window / c.dt))
        self.reset()

    # state -------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        c, m = self.config, self.config.map_cells
        self.rng = np.random.default_rng(seed)
        self.memory = ObstacleMemory(c)
        self.cell_seen = np.full(m * m, -np.inf)
        self.goal = np.full(c.n_auvs, -1)
        self.banned_until = np.zeros((c.n_auvs, m * m))
        self.hist = np.zeros((c.n_auvs, self.hist_len, 2))
        self.hist_n = np.zeros(c.n_auvs, int)
        self.hist_k = 0
        self.escape_until = np.full(c.n_auvs, -np.inf)
        self.escape_sense = np.ones(c.n_auvs)
        self.steps = 0
        self._reset_extra()

    def _reset_extra(self) -> None:
        pass

    def act(self, observations: dict) -> dict:
        view = decode_team(observations, self.layout, self.config.n_auvs)
        self._observe(view)
        vel = self._velocities(view)
        self.steps += 1
        return to_actions(view, vel, self.config)

    def _velocities(self, view: TeamView) -> np.ndarray:
        raise NotImplementedError

    def _observe(self, view: TeamView) -> None:
        c = self.config
        p = view.pos[view.present]
        self.memory.update(p, view.sonar, self.dirs, view.time)
        w = view.pos[view.working]
        if len(w):
            d2 = ((self.cell_centres[:, None] - w[None]) ** 2).sum(axis=2).min(axis=1)
            self.cell_seen[d2 <= c.sensing_range ** 2] = view.time
        k = self.hist_k % self.hist_len
        self.hist[:, k] = view.pos
        self.hist_n = np.where(view.working, self.hist_n + 1, 0)
        self.hist_k += 1

    # knowledge helpers ----------------------------------------------------------
    def target_estimate(self, view: TeamView) -> np.ndarray:
        """(T, 2) last known target positions, extrapolated by the velocity for at most 4 s."""
        return view.t_pos + view.t_vel * np.minimum(view.t_age, 4.0)[:, None]

    def explore_pull(self, view: TeamView) -> float:
        """Eq. 2 first-case magnitude (fraction of v_A): k (N_u/N) / max(A_u/A, 0.05), clipped to [0, 1]."""
        nu = 1.0 - view.t_found.mean()
        au = 1.0 - float(view.explored.mean())
        return float(np.clip(self.params.k_explore * nu / max(au, 0.05), 0.0, 1.0))

    def explore_goals(self, view: TeamView, who: np.ndarray) -> np.ndarray:
        """(A, 2) goal point of each AUV in `who` (NaN where none): the nearest unexplored coarse cell,
        kept until it is explored (or banned by an escape); if every cell is explored, cells unseen for
        `stale_time`."""
        p, t = self.params, view.time
        cand = view.explored.ravel() < p.explored_threshold
        if not cand.any():
            cand = t - self.cell_seen > p.stale_time
        ok = cand[None, :] & (self.banned_until <= t)  # (A, C)
        keep = (self.goal >= 0) & ok[np.arange(len(self.goal)), np.maximum(self.goal, 0)] & who
        self.goal = np.where(keep, self.goal, -1)
        need = who & (self.goal < 0)
        if need.any():
            d = np.sqrt(((view.pos[:, None] - self.cell_centres[None]) ** 2).sum(axis=2))
            d = np.where(ok, d, np.inf)
            if self.exclusive_goals:
                taken = self.goal[self.goal >= 0]
                d[:, taken] += 1e6  # avoid, but allow when nothing else is left
                for _ in range(int(need.sum())):
                    rows = np.flatnonzero(need)
                    sub = d[rows]
                    r, cidx = np.unravel_index(np.argmin(sub), sub.shape)
                    i = rows[r]
                    self.goal[i] = cidx if np.isfinite(sub[r, cidx]) else -1
                    need[i] = False
                    if self.goal[i] >= 0:
                        d[:, cidx] += 1e6
            else:
                best = d.argmin(axis=1)
                has = np.isfinite(d[np.arange(len(d)), best])
                self.goal = np.where(need & has, best, self.goal)
        out = np.full((len(self.goal), 2), np.nan)
        sel = who & (self.goal >= 0)
        out[sel] = self.cell_centres[self.goal[sel]]
        return out

    # escape ----------------------------------------------------------------------
    def update_escape(self, view: TeamView, goal: np.ndarray) -> np.ndarray:
        """(A,) bool AUVs escaping a local minimum now; starts escapes for AUVs that made less than
        `escape_progress` of the possible progress over the window while far from their goal."""
        p, c, t = self.params, self.config, view.time
        gd = np.sqrt(((goal - view.pos) ** 2).sum(axis=1))
        oldest = self.hist[:, self.hist_k % self.hist_len]
        moved = np.sqrt(((view.pos - oldest) ** 2).sum(axis=1))
        stuck = (view.working & (self.hist_n >= self.hist_len) & (t >= self.escape_until)
                 & (moved < p.escape_progress * c.auv_speed * p.escape_window)
                 & (np.nan_to_num(gd, nan=0) > p.escape_far))
        for i in np.flatnonzero(stuck):
            n_away, _ = self._nearest_normal(view, i)
            tang = np.array([-n_away[1], n_away[0]])
            to_goal = goal[i] - view.pos[i]
            s = float(np.sign(tang @ to_goal)) if abs(tang @ to_goal) > 1e-9 else float(self.rng.choice([-1, 1]))
            self.escape_sense[i] = s
            self.escape_until[i] = t + p.escape_time
            if self.goal[i] >= 0:
                self.banned_until[i, self.goal[i]] = t + p.escape_ban
                self.goal[i] = -1
            self.hist_n[i] = 0
        return view.working & (t < self.escape_until)

    def _nearest_normal(self, view: TeamView, i: int) -> tuple[np.ndarray, float]:
        """Unit vector away from AUV i's nearest sonar hit, and that ray's distance."""
        row = int(np.flatnonzero(view.present == i)[0]) if i in view.present else None
        if row is None:
            return np.array([1.0, 0.0]), np.inf
        k = int(view.sonar[row].argmin())
        return -self.dirs[k], float(view.sonar[row, k])

    def escape_velocity(self, view: TeamView, rows: np.ndarray) -> np.ndarray:
        """(len(rows), 2) wall-following velocity for present rows: along the nearest obstacle's tangent
        (sense fixed at the start), holding about 2 m clearance."""
        c = self.config
        idx = view.present[rows]
        k = view.sonar[rows].argmin(axis=1)
        n_away = -self.dirs[k]
        d = view.sonar[rows, k]
        tang = self.escape_sense[idx, None] * np.stack([-n_away[:, 1], n_away[:, 0]], axis=1)
        corr = np.where(d < c.sensing_range, np.clip(0.5 * (2.0 - (d - c.auv_radius)), -0.5, 0.5), 0.0)
        return c.auv_speed * F.unit(tang + corr[:, None] * n_away)

    # obstacle field -----------------------------------------------------------------
    def obstacle_points(self, view: TeamView, reach: float = 3.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For each present AUV: points (P, Q, 2), valid (P, Q), body distance (P, Q) of the remembered
        hits, the nearest point of each wall and the broken AUVs."""
        c = self.config
        p = view.pos[view.present]
        pts, valid = self.memory.near(p, reach, view.time)
        S = c.area_size
        walls = np.stack([np.stack([np.zeros(len(p)), p[:, 1]], 1), np.stack([np.full(len(p), S), p[:, 1]], 1),
                          np.stack([p[:, 0], np.zeros(len(p))], 1), np.stack([p[:, 0], np.full(len(p), S)], 1)], 1)
        broken = view.pos[~view.working]
        bk = np.broadcast_to(broken[None], (len(p), len(broken), 2))
        allp = np.concatenate([pts, walls, bk], axis=1)
        val = np.concatenate([valid, np.ones((len(p), 4), bool), np.ones((len(p), len(broken)), bool)], axis=1)
        body = np.concatenate([np.full(pts.shape[:2], c.auv_radius), np.full((len(p), 4), c.auv_radius),
                               np.full((len(p), len(broken)), 2 * c.auv_radius)], axis=1)
        return allp, val, body

    def field_velocity(self, view: TeamView, attract: np.ndarray, goal: np.ndarray,
                       escaping: np.ndarray) -> np.ndarray:
        """(P, 2) velocity of the present AUVs: attraction (+ pushes) (P, 2) or the escape, plus Ge-Cui
        repulsion with the goal factor, AUV-AUV repulsion, clipped to v_A, then the safety filter."""
        c, p = self.config, self.params
        rows = np.arange(len(view.present))
        pos = view.pos[view.present]
        esc = escaping[view.present]
        v = attract.copy()
        if esc.any():
            v[esc] = self.escape_velocity(view, rows[esc])
        gd = np.sqrt(((goal[view.present] - pos) ** 2).sum(axis=1))
        gd = np.where(np.isfinite(gd) & ~esc, gd, p.d1)
        v = v + F.sonar_repulsion(view.sonar, self.dirs, c.auv_radius, p.d1, p.eta, gd)
        mates = view.pos[view.working]
        v = v + F.agent_repulsion(pos, mates, p.agent_reach, 2 * c.auv_radius, c.auv_speed)
        v = F.clip_norm(v, c.auv_speed)
        # points farther than this can never bind: allowed approach (d - body - margin) / tau > v_A
        reach = 2 * c.auv_radius + p.safety_margin + c.auv_speed * p.safety_tau + 0.1
        pts, val, body = self.obstacle_points(view, reach)
        return F.safety_filter(v, pos, pts, val, body, p.safety_margin, p.safety_tau)


class PF(ScriptedTeam):
    """Plain potential field: no degrees, no assignment, no ring slots (SPEC 6.2)."""

    params_cls = PFParams

    def _velocities(self, view: TeamView) -> np.ndarray:
        c, p = self.config, self.params
        n = c.n_auvs
        est = self.target_estimate(view)
        known = view.t_found & ~view.t_caught
        attract = np.zeros((n, 2))
        goal = np.full((n, 2), np.nan)
        if known.any():
            d = np.sqrt(((view.pos[:, None] - est[None]) ** 2).sum(axis=2))
            d[:, ~known] = np.inf
            goal = est[d.argmin(axis=1)]
            attract = F.clip_norm(p.k_pursuit * (goal - view.pos), c.auv_speed)
            self.goal[:] = -1
        else:
            goal = self.explore_goals(view, view.working.copy())
            mag = self.explore_pull(view) * c.auv_speed
            attract = np.where(np.isfinite(goal), mag * F.unit(np.nan_to_num(goal - view.pos)), 0.0)
        escaping = self.update_escape(view, goal)
        return self.field_velocity(view, attract[view.present], goal, escaping)


def make_pf(config: HuntConfig | None = None, **params) -> PF:
    return PF(config, **params)
