"""PF baseline (SPEC 6.2) and the machinery every scripted team shares.

`ScriptedTeam` holds what a team remembers from its observations: a shared
obstacle memory built from the sonar hits (rays passing through a cell clear
it, so moving obstacles leave no ghosts), per-AUV exploration goals on the
coarse explored map (kept until explored), and the local-minimum escape of
SPEC 6.1 item 6. `PF` adds the plain potential field: every AUV that knows an
uncaught target is attracted to the nearest one, the others explore toward
their own nearest unexplored cell; Ge-Cui obstacle repulsion, AUV-AUV safety
repulsion and the safety filter apply in every mode. The memory, exploration
and field loops run in numba kernels (`kernels.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_hunt_env import HuntConfig, ObservationLayout
from auv_hunt_env.sensing import ray_directions

from . import fields as F
from . import kernels as K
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
        """Every params class in the hierarchy validates the fields it declares (`_RANGES`, integers `_INTS`)."""
        for cls in reversed(type(self).__mro__):  # bases first
            if "_RANGES" in vars(cls):
                validate_ranges(self, cls._RANGES, vars(cls).get("_INTS", ()))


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

    def update(self, pos: np.ndarray, sonar: np.ndarray, dirs: np.ndarray, time: float) -> None:
        """Clear the cells the rays (P, R) from `pos` (P, 2) pass through, then remember their hits."""
        K.memory_update(self.seen, self.point, pos, sonar, dirs, self.samples, self.cell, self.n, self.range, time)

    def _cells(self, reach: float) -> int:
        return math.ceil(reach / self.cell)

    def near(self, pos: np.ndarray, reach: float, time: float) -> tuple[np.ndarray, np.ndarray]:
        """Remembered points within a square window of half-side `reach` around each position:
        (P, W, 2) points and (P, W) valid mask."""
        return K.memory_window(self.seen, self.point, self.cell, self.n, self.ttl, np.asarray(pos, float),
                               self._cells(reach), time)

    def valid_near(self, point: np.ndarray, reach: float, time: float) -> np.ndarray:
        """(Q, 2) the valid remembered points in the window of half-side `reach` around one `point` (2,)."""
        return K.memory_points(self.seen, self.point, self.cell, self.n, self.ttl, np.asarray(point, float),
                               self._cells(reach), time)

    def obstacle_points(self, pos: np.ndarray, reach: float, time: float, area: float, broken: np.ndarray,
                        radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per position (P, 2): the `near` points, the nearest point of each wall and the `broken` AUVs,
        as points (P, Q, 2), valid (P, Q) and body distances (P, Q) (`radius`; 2 `radius` for AUVs)."""
        return K.obstacle_points(self.seen, self.point, self.cell, self.n, self.ttl, pos, self._cells(reach),
                                 time, area, broken, radius)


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
        self.rows = np.arange(c.n_auvs)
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
        self.memory.update(view.present_pos, view.sonar, self.dirs, view.time)
        K.mark_seen(self.cell_seen, self.cell_centres, view.pos[view.working], float(c.sensing_range), view.time)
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
        return min(max(self.params.k_explore * view.unknown_fraction / max(view.unexplored_fraction, 0.05), 0.0), 1.0)

    def explore_attraction(self, view: TeamView, goal: np.ndarray) -> np.ndarray:
        """(A, 2) eq. 2 first-case pull (m/s) toward each AUV's explore `goal` (A, 2); zero where it is NaN."""
        return K.pull_toward(goal, view.pos, self.explore_pull(view) * self.config.auv_speed)

    def explore_goals(self, view: TeamView, who: np.ndarray) -> np.ndarray:
        """(A, 2) goal point of each AUV in `who` (NaN where none): the nearest unexplored coarse cell,
        kept until it is explored (or banned by an escape); if every cell is explored, cells unseen for
        `stale_time`."""
        p, t = self.params, view.time
        cand = view.explored.ravel() < p.explored_threshold
        if not cand.any():
            cand = t - self.cell_seen > p.stale_time
        g = np.maximum(self.goal, 0)
        keep = (self.goal >= 0) & cand[g] & (self.banned_until[self.rows, g] <= t) & who
        self.goal = np.where(keep, self.goal, -1)
        need = who & (self.goal < 0)
        if need.any():
            self.goal = K.explore_assign(self.goal, need, view.pos, self.cell_centres, cand, self.banned_until, t,
                                         self.exclusive_goals)
        out = np.full((len(self.goal), 2), np.nan)
        sel = who & (self.goal >= 0)
        out[sel] = self.cell_centres[self.goal[sel]]
        return out

    # escape ----------------------------------------------------------------------
    def update_escape(self, view: TeamView, goal: np.ndarray) -> np.ndarray:
        """(A,) bool AUVs escaping a local minimum now; starts escapes for AUVs that made less than
        `escape_progress` of the possible progress over the window while far from their goal."""
        p, c, t = self.params, self.config, view.time
        oldest = self.hist[:, self.hist_k % self.hist_len]
        eligible = view.working & (self.hist_n >= self.hist_len) & (t >= self.escape_until)
        stuck = K.stuck(goal, view.pos, oldest, eligible, p.escape_progress * c.auv_speed * p.escape_window,
                        p.escape_far)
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
        return self.memory.obstacle_points(view.present_pos, reach, view.time, c.area_size,
                                           view.pos[~view.working], c.auv_radius)

    def field_velocity(self, view: TeamView, attract: np.ndarray, goal: np.ndarray,
                       escaping: np.ndarray) -> np.ndarray:
        """(P, 2) velocity of the present AUVs: attraction (+ pushes) (P, 2) or the escape, plus Ge-Cui
        repulsion with the goal factor, AUV-AUV repulsion, clipped to v_A, then the safety filter."""
        c, p = self.config, self.params
        pos = view.present_pos
        esc = escaping[view.present]
        v = attract
        if esc.any():
            v = v.copy()
            v[esc] = self.escape_velocity(view, np.flatnonzero(esc))
        # points farther than this can never bind: allowed approach (d - body - margin) / tau > v_A
        reach = 2 * c.auv_radius + p.safety_margin + c.auv_speed * p.safety_tau + 0.1
        pts, val, body = self.obstacle_points(view, reach)
        return K.field_velocity(v, goal[view.present], esc, pos, view.sonar, self.dirs, view.pos[view.working], pts,
                                val, body, c.auv_radius, p.d1, p.eta, p.agent_reach, c.auv_speed, p.safety_margin,
                                p.safety_tau)


class PF(ScriptedTeam):
    """Plain potential field: no degrees, no assignment, no ring slots (SPEC 6.2)."""

    params_cls = PFParams

    def _velocities(self, view: TeamView) -> np.ndarray:
        c, p = self.config, self.params
        est = self.target_estimate(view)
        known = view.t_found & ~view.t_caught
        if known.any():
            d = np.sqrt(((view.pos[:, None] - est[None]) ** 2).sum(axis=2))
            d[:, ~known] = np.inf
            goal = est[d.argmin(axis=1)]
            attract = F.clip_norm(p.k_pursuit * (goal - view.pos), c.auv_speed)
            self.goal[:] = -1
        else:
            goal = self.explore_goals(view, view.working.copy())
            attract = self.explore_attraction(view, goal)
        escaping = self.update_escape(view, goal)
        return self.field_velocity(view, attract[view.present], goal, escaping)
