"""The obstacle field of the scripted teams (SPEC 6.1 item 5): repulsions and the safety filter.

Ge & Cui (2000) repulsion from the sonar rays with a normalised goal-distance
factor, a short-range AUV-AUV repulsion, and a hard velocity filter that never
lets an AUV approach a sensed surface below a margin; `field_velocity` (the
kernel behind `ScriptedTeam.field_velocity`) combines them. Plus the vector
helpers the other modules share (`unit`, `unit_xy`, `clip_norm`).

Each public function converts its arguments and calls the numba kernel beside it.
"""

from __future__ import annotations

import math

import numpy as np

from auv_hunt_env.jit import zeros2

from ..protocol import entry, helper, njit

__all__ = ["f64", "unit", "unit_xy", "clip_norm", "sonar_repulsion", "agent_repulsion", "safety_filter",
           "field_velocity"]


def f64(a) -> np.ndarray:
    """`a` as a float64 array (no copy if it is one)."""
    return np.asarray(a, dtype=np.float64)


def _shaped(a, shape: tuple[int, ...]) -> np.ndarray:
    """`a` as float64 broadcast to `shape` (no copy)."""
    a = f64(a)
    return a if a.shape == shape else np.broadcast_to(a, shape)


# vectors --------------------------------------------------------------------------


def unit(v: np.ndarray) -> np.ndarray:
    """`v` (..., 2) scaled to unit norm (zero vectors stay zero)."""
    n = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return np.where(n > 1e-12, v / np.maximum(n, 1e-12), 0.0)


@helper
def unit_xy(x, y):
    """`unit` of one 2-vector (x, y), in kernels. The cached kernels in degrees.py, ring.py and team.py hold its
    code: numba's cache does not see a change here from those files, so clear `__pycache__` after editing it."""
    n = math.sqrt(x * x + y * y)
    if n > 1e-12:
        return x / n, y / n
    return 0.0, 0.0


def clip_norm(v: np.ndarray, vmax: float) -> np.ndarray:
    """`v` (..., 2) with each vector's norm clipped to `vmax`."""
    v = f64(v)
    return _clip_norm(v.reshape(-1, 2), float(vmax)).reshape(v.shape)


@njit
def _clip_norm(v, vmax):
    """`clip_norm` of (n, 2) float64 vectors."""
    out = np.empty((len(v), 2))
    for i in range(len(v)):
        s = min(1.0, vmax / max(math.sqrt(v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]), 1e-12))
        out[i, 0], out[i, 1] = v[i, 0] * s, v[i, 1] * s
    return out


# repulsions -------------------------------------------------------------------------


def sonar_repulsion(sonar: np.ndarray, dirs: np.ndarray, body_radius: float, d1: float, eta: float,
                    goal_dist: np.ndarray, n: float = 2.0) -> np.ndarray:
    """(P, 2) Ge-Cui repulsion from every ray whose clearance c = d - body_radius is below `d1`:
    eta (1/c - 1/d1) / c^2 * g away from the hit, with the goal factor g = min(goal_dist / d1, 1)^n
    (so the field's minimum stays at a goal near an obstacle), plus the factor's own pull toward the goal
    is left to the attraction term (it is zero beyond d1 of the goal)."""
    return entry(_sonar_repulsion)(f64(sonar), f64(dirs), float(body_radius), float(d1), float(eta),
                                   _shaped(goal_dist, (len(sonar),)), float(n))


@helper
def _sonar_repulsion(sonar, dirs, body_radius, d1, eta, goal_dist, n):
    """`sonar_repulsion` of (P, R) float64 ranges (`goal_dist` (P,)); c floored at 0.05 m."""
    P, R = sonar.shape
    out = np.empty((P, 2))
    for r in range(P):
        s0 = s1 = 0.0
        for q in range(R):
            c = max(sonar[r, q] - body_radius, 0.05)
            mag = eta * (1.0 / c - 1.0 / d1) / (c * c) if c < d1 else 0.0
            t0, t1 = mag * dirs[q, 0], mag * dirs[q, 1]
            if q == 0:
                s0, s1 = t0, t1
            else:
                s0, s1 = s0 + t0, s1 + t1
        g = min(goal_dist[r] / d1, 1.0)
        g = g * g if n == 2.0 else g ** n
        out[r, 0], out[r, 1] = -s0 * g, -s1 * g
    return out


def agent_repulsion(pos: np.ndarray, others: np.ndarray, reach: float, body: float, vmax: float) -> np.ndarray:
    """(P, 2) push of each of `pos` away from `others` (Q, 2) closer than `reach` (centre distance),
    growing linearly to `vmax` at contact distance `body`; identical points are ignored."""
    return entry(_agent_repulsion)(f64(pos), f64(others).reshape(-1, 2), float(reach), float(body), float(vmax))


@helper
def _agent_repulsion(pos, others, reach, body, vmax):
    """`agent_repulsion` of float64 (P, 2) `pos` and (Q, 2) `others`."""
    P, Q = len(pos), len(others)
    out = zeros2(P)
    span = max(reach - body, 1e-6)
    for r in range(P):
        s0 = s1 = 0.0
        for q in range(Q):
            d0, d1 = pos[r, 0] - others[q, 0], pos[r, 1] - others[q, 1]
            nd = math.sqrt(d0 * d0 + d1 * d1)
            w = min(max((reach - nd) / span, 0.0), 1.0) if nd < reach and nd > 1e-6 else 0.0
            t0, t1 = w * d0 / max(nd, 1e-9), w * d1 / max(nd, 1e-9)
            if q == 0:
                s0, s1 = t0, t1
            else:
                s0, s1 = s0 + t0, s1 + t1
        out[r, 0], out[r, 1] = vmax * s0, vmax * s1
    return out


# safety filter ------------------------------------------------------------------------


def safety_filter(vel: np.ndarray, pos: np.ndarray, points: np.ndarray, valid: np.ndarray, body: np.ndarray,
                  margin: float, tau: float, iterations: int = 4) -> np.ndarray:
    """Limit each velocity so that its approach speed toward every obstacle point (P, Q, 2) is at most
    max(0, (clearance - margin) / tau), clearance = distance - body (P, Q). Projects the worst violation
    away, `iterations` times."""
    return entry(_safety_filter)(f64(vel), f64(pos), f64(points), np.asarray(valid, bool),
                                 _shaped(body, np.shape(valid)), float(margin), float(tau), int(iterations))


@helper
def _safety_filter(vel, pos, points, valid, body, margin, tau, iterations):
    """`safety_filter` of float64 arrays; the worst valid violation (first on ties) each iteration."""
    P, Q = valid.shape
    out = vel.copy()
    if Q == 0:
        return out
    away = np.empty((Q, 2))
    allowed = np.empty(Q)
    for r in range(P):
        for q in range(Q):
            rx, ry = pos[r, 0] - points[r, q, 0], pos[r, 1] - points[r, q, 1]
            dist = math.sqrt(rx * rx + ry * ry)
            away[q, 0], away[q, 1] = rx / max(dist, 1e-9), ry / max(dist, 1e-9)
            allowed[q] = max(0.0, (dist - body[r, q] - margin) / tau)
        v0, v1 = out[r, 0], out[r, 1]
        for _ in range(iterations):
            worst, k = -np.inf, 0
            for q in range(Q):
                if valid[r, q]:
                    viol = -(away[q, 0] * v0 + away[q, 1] * v1) - allowed[q]
                    if viol > worst:
                        worst, k = viol, q
            fix = worst if worst > 0 else 0.0
            v0, v1 = v0 + fix * away[k, 0], v1 + fix * away[k, 1]
        out[r, 0], out[r, 1] = v0, v1
    return out


# the whole field -------------------------------------------------------------------------


@njit
def field_velocity(v, goal, escaping, pos, sonar, dirs, mates, points, valid, body, radius, d1, eta, agent_reach,
                   speed, margin, tau):
    """`ScriptedTeam.field_velocity` after the escapes: attraction `v` (P, 2) plus the sonar repulsion
    (goal factor from `goal` (P, 2), none while `escaping`) and the repulsion from the working `mates`,
    clipped to `speed`, through the safety filter of the obstacle `points`."""
    P = len(pos)
    gd = np.empty(P)
    for r in range(P):
        g = math.sqrt((goal[r, 0] - pos[r, 0]) ** 2 + (goal[r, 1] - pos[r, 1]) ** 2)
        gd[r] = g if math.isfinite(g) and not escaping[r] else d1
    sonar_push = _sonar_repulsion(sonar, dirs, radius, d1, eta, gd, 2.0)
    mates_push = _agent_repulsion(pos, mates, agent_reach, 2 * radius, speed)
    total = np.empty((P, 2))
    for r in range(P):  # (v + sonar_push) + mates_push, element by element (no array expressions to compile)
        for k in range(2):
            total[r, k] = (v[r, k] + sonar_push[r, k]) + mates_push[r, k]
    return _safety_filter(_clip_norm(total, speed), pos, points, valid, body, margin, tau, 4)
