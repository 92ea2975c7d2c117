"""`ScriptedTeam`, the base of the scripted team policies, and the field parameters they share.

A team remembers what its observations show: a shared obstacle memory built
from the sonar hits (`ObstacleMemory`), per-AUV exploration goals on the
coarse explored map (kept until explored), and the local-minimum escape of
SPEC 6.1 item 6. Subclasses turn the decoded `TeamView` into demanded
velocities (`_velocities`); `field_velocity` adds the obstacle field
(`fields.field_velocity`) to their attraction. The exploration and escape
loops run in the numba kernels at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_hunt_env import HuntConfig, ObservationLayout
from auv_hunt_env.jit import falses, zeros2
from auv_hunt_env.sensing import ray_directions

from ..protocol import TeamView, check_params, decode_team, njit, to_actions, validate_ranges
from . import fields as F
from .current import CurrentEstimator, CurrentParams
from .fields import unit_xy
from .memory import ObstacleMemory
from .search import DriftSearch
from .sightings import SightingFilter

__all__ = ["ScriptedTeam", "FieldParams", "MEMORY_TTL"]

MEMORY_TTL = 60.0  # s a remembered sonar hit stays valid (FieldParams.sonar_memory)


@dataclass(frozen=True)
class FieldParams(CurrentParams):
    """Shared by PF and IPF (SPEC 6.1 items 2, 5, 6; current compensation: `current`). Speeds are fractions
    of v_A, lengths metres."""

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
    # rules beyond the paper (switches for the ablation; docs/design.md "Deviations from the paper")
    goal_exclusion: bool = True  # explorers avoid the cells other explorers head for
    sonar_memory: bool = True  # remember sonar hits for `MEMORY_TTL` s (off: this step's hits only)
    safety_filter: bool = True  # hard velocity filter near remembered surfaces, walls and broken AUVs
    local_escape: bool = True  # the local-minimum escape (SPEC 6.1 item 6; the paper leaves it to the degrees)
    # sensor limits (beyond the paper): filter noisy target sightings (`sightings.py`; only with position_noise)
    sighting_filter: bool = True
    sighting_q: float = 0.02  # m^2/s: growth of the estimate's variance per second between sightings

    _RANGES = {
        "k_explore": (0.0, 10.0), "k_pursuit": (0.01, 10.0), "d1": (0.5, 15.0), "eta": (0.0, 100.0),
        "agent_reach": (0.0, 20.0), "safety_margin": (0.0, 5.0), "safety_tau": (0.1, 60.0),
        "explored_threshold": (0.05, 1.0), "stale_time": (0.0, 1e6), "escape_window": (1.0, 600.0),
        "escape_progress": (0.0, 1.0), "escape_far": (0.0, 200.0), "escape_time": (0.0, 600.0),
        "escape_ban": (0.0, 6000.0), "sighting_q": (0.0, 100.0),
    }

    _BOOLS = ("goal_exclusion", "sonar_memory", "safety_filter", "local_escape", "sighting_filter")

    def __post_init__(self) -> None:
        """Every params class in the hierarchy validates the fields it declares (`_RANGES`, integers `_INTS`,
        switches `_BOOLS`)."""
        for cls in reversed(type(self).__mro__):  # bases first
            if "_RANGES" in vars(cls):
                validate_ranges(self, cls._RANGES, vars(cls).get("_INTS", ()))
            for name in vars(cls).get("_BOOLS", ()):
                if not isinstance(getattr(self, name), bool):
                    raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")


class ScriptedTeam:
    """Base of the scripted team policies: decoding, memory, explore goals, escape, the obstacle field."""

    params_cls: type = FieldParams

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
        self.memory = ObstacleMemory(c, ttl=MEMORY_TTL if self.params.sonar_memory else 1e-9)
        self.cell_seen = np.full(m * m, -np.inf)
        self.goal = np.full(c.n_auvs, -1)
        self.banned_until = np.zeros((c.n_auvs, m * m))
        self.hist = np.zeros((c.n_auvs, self.hist_len, 2))
        self.hist_n = np.zeros(c.n_auvs, int)
        self.hist_k = 0
        self.escape_until = np.full(c.n_auvs, -np.inf)
        self.escape_sense = np.ones(c.n_auvs)
        self.steps = 0
        self.exploring = np.zeros(c.n_auvs, bool)  # the AUVs `explore_goals` served this step
        p = self.params
        use_current = p.current_compensation or p.current_search
        self.current = CurrentEstimator(c, p.current_gain, p.current_boost, p.current_clip) if use_current else None
        self.search = DriftSearch(c, p.search_particles, p.search_diffusion, p.search_threshold, p.search_weight,
                                  seed) if p.current_search else None
        noisy = p.sighting_filter and c.position_noise > 0
        self.sightings = SightingFilter(c.n_targets, c.position_noise, p.sighting_q, c.dt) if noisy else None
        self._reset_extra()

    def _reset_extra(self) -> None:
        pass

    def act(self, observations: dict) -> dict:
        return self.act_view(decode_team(observations, self.layout, self.config.n_auvs))

    def act_view(self, view: TeamView) -> dict:
        """Actions of the present AUVs from a decoded view (`act` without the decoding)."""
        if self.sightings is not None:
            self.sightings.apply(view)
        self._observe(view)
        self.exploring[:] = False
        vel = self._velocities(view)
        self.steps += 1
        if self.current is None:
            return to_actions(view, vel, self.config)
        self.current.observe(view)
        if self.params.current_compensation:
            comp = self.current.compensate(view, vel)
            if self.params.compensate_explorers:
                vel = comp
            else:
                vel = np.where(self.exploring[view.present][:, None], vel, comp)
        actions = to_actions(view, vel, self.config)
        self.current.commanded(view, actions)
        return actions

    def _velocities(self, view: TeamView) -> np.ndarray:
        raise NotImplementedError

    def _observe(self, view: TeamView) -> None:
        c = self.config
        self.memory.update(view.present_pos, view.sonar, self.dirs, view.time)
        _mark_seen(self.cell_seen, self.cell_centres, view.pos[view.working], float(c.sensing_range), view.time)
        k = self.hist_k % self.hist_len
        self.hist[:, k] = view.pos
        self.hist_n = np.where(view.working, self.hist_n + 1, 0)
        self.hist_k += 1
        if self.search is not None:
            who = np.flatnonzero(view.working & (self.current.samples > 1))
            if not self.params.search_drift:
                who = who[:0]
            self.search.update(view.pos[view.working], view.pos[who], self.current.estimate[who], view.time)

    # knowledge helpers ----------------------------------------------------------
    def target_estimate(self, view: TeamView) -> np.ndarray:
        """(T, 2) last known target positions, extrapolated by the velocity for at most 4 s (with current
        compensation, then carried by the current estimated nearest to it, within the area)."""
        est = view.t_pos + view.t_vel * np.minimum(view.t_age, 4.0)[:, None]
        if self.current is None:
            return est
        return self.current.drift(view, est, self.config.area_size)

    def explore_pull(self, view: TeamView) -> float:
        """Eq. 2 first-case magnitude (fraction of v_A): k (N_u/N) / max(A_u/A, 0.05), clipped to [0, 1]. With
        the drift-aware search, A_u/A is the fraction of the cells where a target not found yet may be."""
        a_u = view.unexplored_fraction
        if self.search is not None and self.params.search_pull and self.search.support > 0:
            a_u = self.search.support
        return min(max(self.params.k_explore * view.unknown_fraction / max(a_u, 0.05), 0.0), 1.0)

    def explore_attraction(self, view: TeamView, goal: np.ndarray) -> np.ndarray:
        """(A, 2) eq. 2 first-case pull (m/s) toward each AUV's explore `goal` (A, 2); zero where it is NaN."""
        return _pull_toward(goal, view.pos, self.explore_pull(view) * self.config.auv_speed)

    def explore_goals(self, view: TeamView, who: np.ndarray) -> np.ndarray:
        """(A, 2) goal point of each AUV in `who` (NaN where none): the nearest unexplored coarse cell,
        kept until it is explored (or banned by an escape); if every cell is explored, cells unseen for
        `stale_time`."""
        p, t = self.params, view.time
        self.exploring = who.copy()
        cand, searching = None, None  # searching: the drift-aware search's costs of the cells (A, C)
        if self.search is not None:
            cand = self.search.candidates()
            if cand.any():
                searching = self.search.costs(view.pos, self.current.estimate, self.config.auv_speed)
        if searching is None:
            cand = view.explored.ravel() < p.explored_threshold
            if not cand.any():
                cand = t - self.cell_seen > p.stale_time
        g = np.maximum(self.goal, 0)
        keep = (self.goal >= 0) & cand[g] & (self.banned_until[self.rows, g] <= t) & who
        self.goal = np.where(keep, self.goal, -1)
        need = who & (self.goal < 0)
        if need.any():
            cost = _BY_DISTANCE if searching is None else searching
            self.goal = _explore_assign(self.goal, need, cost, view.pos, self.cell_centres, cand, self.banned_until, t,
                                        self.params.goal_exclusion)
        out = np.full((len(self.goal), 2), np.nan)
        sel = who & (self.goal >= 0)
        out[sel] = self.cell_centres[self.goal[sel]]
        return out

    # escape ----------------------------------------------------------------------
    def update_escape(self, view: TeamView, goal: np.ndarray) -> np.ndarray:
        """(A,) bool AUVs escaping a local minimum now; starts escapes for AUVs that made less than
        `escape_progress` of the possible progress over the window while far from their goal."""
        p, c, t = self.params, self.config, view.time
        if not p.local_escape:
            return np.zeros(c.n_auvs, bool)
        oldest = self.hist[:, self.hist_k % self.hist_len]
        eligible = view.working & (self.hist_n >= self.hist_len) & (t >= self.escape_until)
        stuck = _stuck(goal, view.pos, oldest, eligible, p.escape_progress * c.auv_speed * p.escape_window,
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
        broken = ~view.working if view.known is None else ~view.working & view.known  # not the unknown ones
        return self.memory.obstacle_points(view.present_pos, reach, view.time, c.area_size, view.pos[broken],
                                           c.auv_radius)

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
        if not p.safety_filter:
            val = np.zeros_like(val)
        return F.field_velocity(v, goal[view.present], esc, pos, view.sonar, self.dirs, view.pos[view.working], pts,
                                val, body, c.auv_radius, p.d1, p.eta, p.agent_reach, c.auv_speed, p.safety_margin,
                                p.safety_tau)


# kernels ---------------------------------------------------------------------------------------

_BY_DISTANCE = np.empty((0, 0))  # `_explore_assign`'s cost: the distance to the cells


@njit
def _mark_seen(cell_seen, centres, pos, reach, time):
    """Stamp `time` on every coarse cell whose centre is within `reach` of one of `pos` (m, 2)."""
    r2 = reach ** 2
    for c in range(len(centres)):
        for i in range(len(pos)):
            dx, dy = centres[c, 0] - pos[i, 0], centres[c, 1] - pos[i, 1]
            if dx * dx + dy * dy <= r2:
                cell_seen[c] = time
                break


@njit
def _explore_assign(goal, need, cost, pos, centres, cand, banned_until, time, exclusive):
    """New goal cells (A,) for the AUVs in `need` (see `ScriptedTeam.explore_goals`): the cheapest
    allowed cell (`cand` and not banned) by `cost` (A, C) (the drift-aware search's cost; `_BY_DISTANCE`: the
    distance from `pos` (A, 2) to the cell `centres` (C, 2));
    `exclusive`: one at a time, cheapest pair first, cells others head for cost 1e6 more (so they are taken
    only when nothing else is left)."""
    A, C = banned_until.shape
    by_distance = cost.shape[0] == 0
    goal = goal.copy()
    d = np.empty((A, C))
    for i in range(A):
        for c in range(C):
            if not (cand[c] and banned_until[i, c] <= time):
                d[i, c] = np.inf
            elif by_distance:
                d[i, c] = math.sqrt((pos[i, 0] - centres[c, 0]) ** 2 + (pos[i, 1] - centres[c, 1]) ** 2)
            else:
                d[i, c] = cost[i, c]
    if not exclusive:
        for i in range(A):
            if need[i]:
                best = 0
                for c in range(1, C):
                    if d[i, c] < d[i, best]:
                        best = c
                if math.isfinite(d[i, best]):
                    goal[i] = best
        return goal
    taken = falses(C)
    for i in range(A):
        if goal[i] >= 0:
            taken[goal[i]] = True
    for c in range(C):
        if taken[c]:
            for i in range(A):
                d[i, c] += 1e6
    need = need.copy()
    n_need = 0
    for i in range(A):
        n_need += need[i]
    for _ in range(n_need):
        bi, bc, bd = -1, 0, np.inf
        for i in range(A):  # first minimum in row-major order
            if need[i]:
                for c in range(C):
                    if bi < 0 or d[i, c] < bd:
                        bi, bc, bd = i, c, d[i, c]
        goal[bi] = bc if math.isfinite(bd) else -1
        need[bi] = False
        if goal[bi] >= 0:
            for i in range(A):
                d[i, bc] += 1e6
    return goal


@njit
def _pull_toward(goal, pos, mag):
    """(A, 2) `mag` times the unit vector from `pos` toward `goal` (A, 2); zero where the goal is not finite."""
    out = zeros2(len(pos))
    for i in range(len(pos)):
        u0, u1 = unit_xy(goal[i, 0] - pos[i, 0], goal[i, 1] - pos[i, 1])
        if math.isfinite(goal[i, 0]):
            out[i, 0] = mag * u0
        if math.isfinite(goal[i, 1]):
            out[i, 1] = mag * u1
    return out


@njit
def _stuck(goal, pos, oldest, eligible, min_move, far):
    """(A,) bool: `eligible` AUVs that moved less than `min_move` since `oldest` (A, 2) while farther than
    `far` from their `goal` (A, 2) (NaN: no goal, not stuck)."""
    out = falses(len(pos))
    for i in range(len(pos)):
        if eligible[i]:
            moved = math.sqrt((pos[i, 0] - oldest[i, 0]) ** 2 + (pos[i, 1] - oldest[i, 1]) ** 2)
            gd = math.sqrt((goal[i, 0] - pos[i, 0]) ** 2 + (goal[i, 1] - pos[i, 1]) ** 2)
            out[i] = moved < min_move and gd > far
    return out
