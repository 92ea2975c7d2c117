"""PSO baseline planner (SPEC 6.3).

Keeps IPF's assignment, staged ring slots and exploration goals; replaces
the potential field by a particle swarm that picks each AUV's next waypoint
every `replan_period` s within `v_A * horizon` of it. Fitness of a waypoint:
distance to the goal + `inside_penalty` if the AUV's body there would overlap
a sensed obstacle point (remembered sonar hits, walls, broken AUVs) +
`near_penalty` per metre of clearance below `near_margin`. Only waypoints are
scored, not the segment flown to them, and there is no safety filter, so it
can clip obstacles (as the paper reports). The swarm runs in a numba kernel;
deterministic for a seed. The local-minimum escape (SPEC 6.1 item 6) is kept:
while escaping, the goal is a point ahead along the obstacle's tangent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_hunt_env.jit import zeros2

from ..protocol import TeamView, helper, njit
from .ring import RingMixin, RingParams
from .team import FieldParams, ScriptedTeam

__all__ = ["PSO", "PSOParams", "pso_waypoints"]


@dataclass(frozen=True)
class PSOParams(FieldParams, RingParams):
    """PSO parameters (SPEC 6.3 defaults)."""

    particles: int = 20
    iterations: int = 30
    inertia_start: float = 0.9
    inertia_end: float = 0.4
    c1: float = 1.5
    c2: float = 1.5
    horizon: float = 4.0  # s: waypoint within v_A * horizon
    replan_period: float = 1.0  # s
    inside_penalty: float = 100.0
    near_penalty: float = 5.0
    near_margin: float = 0.5  # m of clearance beyond the body (IPF keeps 0.4)
    k_waypoint: float = 1.0  # 1/s: velocity demand k (w - p)

    _RANGES = {
        "particles": (1, 10000), "iterations": (1, 10000), "inertia_start": (0.0, 2.0),
        "inertia_end": (0.0, 2.0), "c1": (0.0, 10.0), "c2": (0.0, 10.0), "horizon": (0.1, 600.0),
        "replan_period": (0.01, 600.0), "inside_penalty": (0.0, 1e9), "near_penalty": (0.0, 1e9),
        "near_margin": (0.0, 20.0), "k_waypoint": (0.01, 100.0)}
    _INTS = ("particles", "iterations")


def pso_waypoints(rng: np.random.Generator, pos: np.ndarray, goal: np.ndarray, points: np.ndarray,
                  valid: np.ndarray, body: np.ndarray, radius: float, p: PSOParams) -> np.ndarray:
    """(A, 2) best waypoint per AUV in the disc of `radius` around `pos` (A, 2), by particle swarm.
    Obstacle points (A, Q, 2) with `valid` (A, Q) and body distances (A, Q); only those within reach of
    the disc count."""
    a = len(pos)
    r = radius * np.sqrt(rng.random((a, p.particles)))
    th = rng.uniform(0, 2 * np.pi, (a, p.particles))
    offsets = np.stack([r * np.cos(th), r * np.sin(th)], axis=2)
    rand = rng.random((p.iterations, 2, a, p.particles))  # r1, r2 of every iteration
    coef = (p.inertia_start, p.inertia_end, p.c1, p.c2, p.inside_penalty, p.near_penalty, p.near_margin)
    pos, goal, points, body = (np.asarray(x, float) for x in (pos, goal, points, body))
    return _swarm(offsets, pos, goal, points, np.asarray(valid, bool), body, float(radius), rand,
                  tuple(map(float, coef)))


class PSO(RingMixin, ScriptedTeam):
    """PSO waypoint planner with IPF's assignment and ring slots; `assignment`, `assignment_log`."""

    params_cls = PSOParams

    def _reset_extra(self) -> None:
        self._reset_ring()
        self.waypoint = np.full((self.config.n_auvs, 2), np.nan)
        self.replan_every = max(1, round(self.params.replan_period / self.config.dt))

    def _velocities(self, view: TeamView) -> np.ndarray:
        c, p = self.config, self.params
        hunting, slots, hunt_vel = self.hunter_goals(view)
        explorer = view.working & (hunting < 0)
        egoal = self.explore_goals(view, explorer)
        self.goal[~explorer] = -1
        goal = np.where(explorer[:, None], egoal, slots)
        escaping = self.update_escape(view, goal)
        pres, pos = view.present, view.present_pos
        g = goal[pres].copy()
        esc_rows = np.flatnonzero(escaping[pres])
        if len(esc_rows):
            g[esc_rows] = pos[esc_rows] + 4.0 * self.escape_velocity(view, esc_rows) / c.auv_speed
        has = np.isfinite(g).all(axis=1)
        if self.steps % self.replan_every == 0 or np.isnan(self.waypoint[pres][has]).any():
            pts, val, body = self.obstacle_points(view, reach=c.auv_speed * p.horizon + p.near_margin + 1.0)
            gg = np.where(has[:, None], g, pos)
            self.waypoint[pres] = pso_waypoints(self.rng, pos, gg, pts, val, body, c.auv_speed * p.horizon, p)
        wp = self.waypoint[pres]
        ff = np.where((hunting[pres] >= 0)[:, None], self.hunt_ff[pres], 0.0)
        v = np.where(has[:, None], p.k_waypoint * (wp - pos) + ff, 0.0)
        mag = np.where(explorer[pres] & ~escaping[pres], self.explore_pull(view), 1.0) * c.auv_speed
        return v * np.minimum(1.0, mag / np.maximum(
            np.sqrt((v * v).sum(axis=1)), 1e-12))[:, None]


# the swarm -------------------------------------------------------------------------------------


@helper
def _fitness(x0, x1, g0, g1, points, body, inside_penalty, near_penalty, near_margin):
    """Waypoint fitness: distance to the goal plus the overlap and near-clearance penalties."""
    f = math.sqrt((x0 - g0) ** 2 + (x1 - g1) ** 2)
    clear = np.inf
    for q in range(len(body)):
        clear = min(clear, math.sqrt((x0 - points[q, 0]) ** 2 + (x1 - points[q, 1]) ** 2) - body[q])
    return f + inside_penalty * (1.0 if clear < 0 else 0.0) + near_penalty * max(near_margin - clear, 0.0)


@helper
def _project(x0, x1, p0, p1, radius):
    """(x0, x1) moved radially into the disc of `radius` around (p0, p1)."""
    r0, r1 = x0 - p0, x1 - p1
    s = min(1.0, radius / max(math.sqrt(r0 * r0 + r1 * r1), 1e-12))
    return p0 + r0 * s, p1 + r1 * s


@njit
def _swarm(offsets, pos, goal, points, valid, body, radius, rand, coef):
    """The swarm of `pso_waypoints`: particles start at `pos` + `offsets` (A, N, 2), particle 0 at the
    goal's direction; `rand` (iterations, 2, A, N) the r1, r2 draws; `coef` = inertia_start, inertia_end,
    c1, c2, inside_penalty, near_penalty, near_margin. Returns the (A, 2) global bests."""
    w_start, w_end, c1, c2, inside_penalty, near_penalty, near_margin = coef
    reach = radius + near_margin + max(0.0, body.max() if body.size else 0.0) + 0.5
    near = np.empty(valid.shape, np.bool_)  # the valid points that can matter anywhere in the disc
    for a in range(len(pos)):
        for q in range(valid.shape[1]):
            near[a, q] = valid[a, q] and ((points[a, q, 0] - pos[a, 0]) ** 2
                                          + (points[a, q, 1] - pos[a, 1]) ** 2) <= reach * reach
    iterations = rand.shape[0]
    A, N = offsets.shape[0], offsets.shape[1]
    out = np.empty((A, 2))
    x = np.empty((A, N, 2))
    for a in range(A):
        for i in range(N):
            x[a, i, 0], x[a, i, 1] = pos[a, 0] + offsets[a, i, 0], pos[a, 1] + offsets[a, i, 1]
        x[a, 0, 0], x[a, 0, 1] = _project(goal[a, 0], goal[a, 1], pos[a, 0], pos[a, 1], radius)
    v = zeros2(N)
    pbest = np.empty((N, 2))
    pf = np.empty(N)
    for a in range(A):
        p0, p1, g0, g1 = pos[a, 0], pos[a, 1], goal[a, 0], goal[a, 1]
        pts, bd = points[a][near[a]], body[a][near[a]]
        v[:] = 0.0
        best = 0
        for i in range(N):
            pbest[i, 0], pbest[i, 1] = x[a, i, 0], x[a, i, 1]
            pf[i] = _fitness(x[a, i, 0], x[a, i, 1], g0, g1, pts, bd, inside_penalty, near_penalty, near_margin)
            if pf[i] < pf[best]:
                best = i
        b0, b1 = pbest[best, 0], pbest[best, 1]
        for k in range(iterations):
            w = w_start + (w_end - w_start) * k / max(iterations - 1, 1)
            for i in range(N):
                r1, r2 = rand[k, 0, a, i], rand[k, 1, a, i]
                xi0, xi1 = x[a, i, 0], x[a, i, 1]
                v0 = w * v[i, 0] + c1 * r1 * (pbest[i, 0] - xi0) + c2 * r2 * (b0 - xi0)
                v1 = w * v[i, 1] + c1 * r1 * (pbest[i, 1] - xi1) + c2 * r2 * (b1 - xi1)
                s = min(1.0, radius / max(math.sqrt(v0 * v0 + v1 * v1), 1e-12))
                v[i, 0], v[i, 1] = v0 * s, v1 * s
                xi0, xi1 = _project(xi0 + v[i, 0], xi1 + v[i, 1], p0, p1, radius)
                x[a, i, 0], x[a, i, 1] = xi0, xi1
                f = _fitness(xi0, xi1, g0, g1, pts, bd, inside_penalty, near_penalty, near_margin)
                if f < pf[i]:
                    pbest[i, 0], pbest[i, 1], pf[i] = xi0, xi1, f
            best = 0
            for i in range(1, N):
                if pf[i] < pf[best]:
                    best = i
            b0, b1 = pbest[best, 0], pbest[best, 1]
        out[a, 0], out[a, 1] = b0, b1
    return out
