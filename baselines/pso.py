"""PSO baseline planner (SPEC 6.3).

Keeps IPF's assignment, staged ring slots and exploration goals; replaces
the potential field by a particle swarm that picks each AUV's next waypoint
every `replan_period` s within `v_A * horizon` of it. Fitness of a waypoint:
distance to the goal + `inside_penalty` if the AUV's body there would overlap
a sensed obstacle point (remembered sonar hits, walls, broken AUVs) +
`near_penalty` per metre of clearance below `near_margin`. Only waypoints are
scored, not the segment flown to them, and there is no safety filter, so it
can clip obstacles (as the paper reports). Vectorised over AUVs and particles;
deterministic for a seed. The local-minimum escape (SPEC 6.1 item 6) is kept:
while escaping, the goal is a point ahead along the obstacle's tangent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels as K
from .ipf import RingMixin, RingParams
from .pf import FieldParams, ScriptedTeam
from .protocol import TeamView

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
    return K.pso_swarm(offsets, pos, goal, points, np.asarray(valid, bool), body, float(radius), rand,
                       tuple(map(float, coef)))


class PSO(RingMixin, ScriptedTeam):
    """PSO waypoint planner with IPF's assignment and ring slots; `assignment`, `assignment_log`."""

    params_cls = PSOParams
    exclusive_goals = True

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
