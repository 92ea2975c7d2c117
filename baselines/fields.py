"""Potential-field primitives (pure, vectorised over the team).

The three degrees of the paper (Applied Sciences 8(6) 973, 2018), eqs. 4-11, as read in SPEC 6.1:

- `dispersion_degree` H_D = exp(-(delta - mu)^2 / (2 sigma^2)), delta = mean
  pairwise distance / diagonal, mu, sigma = running mean and half-range of
  delta (sigma floored).
- `homodromous_degree` H_H = mean over pairs of the circular difference of
  the 45-degree heading sectors, divided by its maximum (4), so in [0, 1].
- `district_degree` H_DD: our reading of eq. 10 (whose terms are not defined
  precisely in the paper): the number of districts occupied by AUVs divided by
  the most that could be occupied, min(m, N_d); 1 = spread out, 1/min(m, N_d)
  = all in one district. It acts only when both N_u/N and A_u/A are high.

Each degree becomes a per-AUV push with the bounded gain `gain(H)`.
Obstacles: Ge & Cui (2000) repulsion from sonar rays with a normalised
goal-distance factor, a short-range AUV-AUV repulsion, and a hard velocity
filter that never lets an AUV approach a sensed surface below a margin.
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = [
    "gain", "unit", "dispersion_degree", "dispersion_push", "heading_sectors", "homodromous_degree",
    "homodromous_push", "district_of", "district_degree", "district_unexplored", "district_push", "ring_slots",
    "match_slots", "nearest_surface_point", "ring_velocity",
    "sonar_repulsion", "agent_repulsion", "safety_filter", "clip_norm",
]


def gain(h: float) -> float:
    """Bounded push gain G(H) = clip(1/max(H, 0.05) - 1, 0, 1)."""
    return float(np.clip(1.0 / max(h, 0.05) - 1.0, 0.0, 1.0))


def unit(v: np.ndarray) -> np.ndarray:
    n = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return np.where(n > 1e-12, v / np.maximum(n, 1e-12), 0.0)


def clip_norm(v: np.ndarray, vmax: float) -> np.ndarray:
    n = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return v * np.minimum(1.0, vmax / np.maximum(n, 1e-12))


@functools.lru_cache(maxsize=64)
def _triu(m: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(m, 1)


def _pair_distances(pos: np.ndarray) -> np.ndarray:
    d = pos[:, None, :] - pos[None, :, :]
    return np.sqrt((d * d).sum(axis=2))


# dispersion ------------------------------------------------------------------

def dispersion_degree(pos: np.ndarray, history: np.ndarray, diagonal: float, sigma_floor: float = 0.02):
    """(H_D, delta): `pos` (m, 2) working AUVs; `history` (k,) earlier deltas (this step's delta is appended)."""
    m = len(pos)
    if m < 2:
        return 1.0, 0.0
    iu = _triu(m)
    delta = float(_pair_distances(pos)[iu].mean() / diagonal)
    hist = np.append(history, delta)
    mu = float(hist.mean())
    sigma = max(0.5 * float(hist.max() - hist.min()), sigma_floor)
    return math.exp(-((delta - mu) ** 2) / (2 * sigma * sigma)), delta


def dispersion_push(pos: np.ndarray) -> np.ndarray:
    """(m, 2) unit gradient of the mean pairwise distance w.r.t. each AUV (pushes apart)."""
    d = pos[:, None, :] - pos[None, :, :]
    n = np.sqrt((d * d).sum(axis=2, keepdims=True))
    return unit((d / np.maximum(n, 1e-9)).sum(axis=1))


# homodromous -------------------------------------------------------------------

def heading_sectors(vel: np.ndarray, n_sectors: int = 8) -> np.ndarray:
    """(m,) sector index of each heading (sector k covers [k, k+1) * 360/n_sectors deg from +x)."""
    ang = np.mod(np.arctan2(vel[:, 1], vel[:, 0]), 2 * math.pi)
    return np.floor(ang / (2 * math.pi / n_sectors) + 1e-9).astype(int) % n_sectors


def _sector_diff(s: np.ndarray, n_sectors: int) -> np.ndarray:
    d = np.abs(s[:, None] - s[None, :]) % n_sectors
    return np.minimum(d, n_sectors - d)


def homodromous_degree(sectors: np.ndarray, n_sectors: int = 8) -> float:
    """H_H in [0, 1]: mean pairwise circular sector difference / (n_sectors // 2); 1 if fewer than 2 AUVs."""
    m = len(sectors)
    if m < 2:
        return 1.0
    iu = _triu(m)
    return float(_sector_diff(np.asarray(sectors), n_sectors)[iu].mean() / (n_sectors // 2))


def homodromous_push(pos: np.ndarray, vel: np.ndarray, radius: float, n_sectors: int = 8,
                     min_speed: float = 0.02) -> np.ndarray:
    """(m, 2) unit lateral pushes: each moving AUV with a moving neighbour within `radius` whose heading
    is in the same or an adjacent sector turns sideways away from it (neighbour straight ahead or behind:
    the lower index goes left, the higher right)."""
    m = len(pos)
    sec = heading_sectors(vel, n_sectors)
    moving = np.sqrt((vel * vel).sum(axis=1)) > min_speed
    rel = pos[None, :, :] - pos[:, None, :]  # [i, j] = p_j - p_i
    near = (np.sqrt((rel * rel).sum(axis=2)) < radius) & moving[:, None] & moving[None, :] & ~np.eye(m, dtype=bool)
    similar = near & (_sector_diff(sec, n_sectors) <= 1)
    h = unit(vel)
    left = np.stack([-h[:, 1], h[:, 0]], axis=1)
    side = (left[:, None, :] * rel).sum(axis=2)  # > 0: j on i's left
    idx = np.arange(m)
    tie = np.where(idx[:, None] < idx[None, :], -1.0, 1.0)  # sign of "j on the left" when level
    s = np.where(np.abs(side) > 1e-6, np.sign(side), tie)
    push = -(similar * s).sum(axis=1)  # away from the neighbours' side
    return unit(push[:, None] * left)


# district difference -------------------------------------------------------------

def district_of(pos: np.ndarray, area: float, n_districts: int = 4) -> np.ndarray:
    """(m,) district index (row-major, rows = y) of each position; `n_districts` must be a square."""
    k = math.isqrt(n_districts)
    ij = np.clip(np.floor(pos / (area / k)).astype(int), 0, k - 1)
    return ij[:, 1] * k + ij[:, 0]


def district_degree(districts: np.ndarray, n_districts: int = 4) -> float:
    """H_DD in (0, 1]: occupied districts / min(m, N_d)."""
    m = len(districts)
    if m == 0:
        return 1.0
    return len(np.unique(districts)) / min(m, n_districts)


def district_unexplored(explored: np.ndarray, n_districts: int = 4) -> np.ndarray:
    """(N_d,) unexplored fraction of each district from the coarse map [iy, ix]."""
    k = math.isqrt(n_districts)
    m = explored.shape[0]
    band = np.minimum((np.arange(m) * k) // m, k - 1)
    d = band[:, None] * k + band[None, :]
    return 1.0 - np.bincount(d.ravel(), weights=explored.ravel(), minlength=n_districts) / np.bincount(
        d.ravel(), minlength=n_districts)


def district_push(pos: np.ndarray, area: float, unexplored: np.ndarray, n_districts: int = 4) -> np.ndarray:
    """(m, 2) unit pushes: every AUV sharing its district except the lowest-index one there heads for the
    district with the best unexplored / (1 + AUVs there) score (ties: lowest index)."""
    k = math.isqrt(n_districts)
    dist = district_of(pos, area, n_districts)
    counts = np.bincount(dist, minlength=n_districts)
    score = unexplored / (1.0 + counts)
    best = int(np.argmax(score))
    m = len(pos)
    first = np.array([np.flatnonzero(dist == dist[i])[0] == i for i in range(m)]) if m else np.zeros(0, bool)
    movers = (counts[dist] > 1) & ~first & (dist != best)
    side = area / k
    centre = np.array([(best % k + 0.5) * side, (best // k + 0.5) * side])
    return unit(centre[None] - pos) * movers[:, None]


# pursuit ring ---------------------------------------------------------------------

def ring_slots(target: np.ndarray, hunters: np.ndarray) -> np.ndarray:
    """(n,) slot angles evenly spaced 2*pi/n around `target`, in the hunters' bearing order, rotated to
    best match their current bearings (circular mean of the offsets)."""
    rel = hunters - target
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    n = len(phi)
    order = np.argsort(phi, kind="stable")
    base = 2 * math.pi * np.arange(n) / n
    off = phi[order] - base
    theta0 = math.atan2(np.sin(off).mean(), np.cos(off).mean())
    out = np.empty(n)
    out[order] = theta0 + base
    return np.mod(out + math.pi, 2 * math.pi) - math.pi


def match_slots(target: np.ndarray, hunters: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(n,) index into the n fixed slot `angles` for each hunter: both taken in angular order, with the
    cyclic shift that minimises the summed squared bearing deviation."""
    rel = hunters - target
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    n = len(phi)
    h_order = np.argsort(phi, kind="stable")
    s_order = np.argsort(np.mod(angles + math.pi, 2 * math.pi) - math.pi, kind="stable")
    shifts = (np.arange(n)[:, None] + np.arange(n)[None, :]) % n  # [shift, k]
    dev = np.mod(angles[s_order][shifts] - phi[h_order][None, :] + math.pi, 2 * math.pi) - math.pi
    best = int((dev * dev).sum(axis=1).argmin())
    out = np.empty(n, dtype=np.intp)
    out[h_order] = s_order[shifts[best]]
    return out


def nearest_surface_point(point: np.ndarray, area: float, points: np.ndarray, valid: np.ndarray):
    """(distance, unit vector from the surface to `point`) for the nearest of the four walls and the
    valid obstacle `points` (Q, 2)."""
    x, y = point
    cand = np.array([[0.0, y], [area, y], [x, 0.0], [x, area]])
    if len(points):
        cand = np.concatenate([cand, points[valid]])
    d = np.sqrt(((cand - point) ** 2).sum(axis=1))
    k = int(d.argmin())
    return float(d[k]), (point - cand[k]) / max(float(d[k]), 1e-9)


def ring_velocity(target: np.ndarray, hunters: np.ndarray, slots: np.ndarray, k: float,
                  clearance: float = 0.8) -> np.ndarray:
    """(n, 2) pull toward each hunter's slot point (n, 2) around `target`: straight `k (h - p)` when the
    segment to the slot stays outside `clearance` times the slot's radius from the target, otherwise
    polar (radial to the slot's radius, tangential along the ring), so hunters go around the target,
    not through it."""
    rel = hunters - target
    srel = slots - target
    radius = np.sqrt((srel * srel).sum(axis=1))
    angles = np.arctan2(srel[:, 1], srel[:, 0])
    r = np.sqrt((rel * rel).sum(axis=1))
    seg = slots - hunters
    L2 = np.maximum((seg * seg).sum(axis=1), 1e-12)
    s = np.clip(-(rel * seg).sum(axis=1) / L2, 0.0, 1.0)
    closest = rel + s[:, None] * seg
    blocked = np.sqrt((closest * closest).sum(axis=1)) < clearance * radius
    e_r = unit(rel)
    e_t = np.stack([-e_r[:, 1], e_r[:, 0]], axis=1)
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    dphi = np.mod(angles - phi + math.pi, 2 * math.pi) - math.pi
    polar = k * ((radius - r)[:, None] * e_r + (np.maximum(r, radius) * dphi)[:, None] * e_t)
    return np.where(blocked[:, None], polar, k * seg)


# obstacles --------------------------------------------------------------------------

def sonar_repulsion(sonar: np.ndarray, dirs: np.ndarray, body_radius: float, d1: float, eta: float,
                    goal_dist: np.ndarray, n: float = 2.0) -> np.ndarray:
    """(P, 2) Ge-Cui repulsion from every ray whose clearance c = d - body_radius is below `d1`:
    eta (1/c - 1/d1) / c^2 * g away from the hit, with the goal factor g = min(goal_dist / d1, 1)^n
    (so the field's minimum stays at a goal near an obstacle), plus the factor's own pull toward the goal
    is left to the attraction term (it is zero beyond d1 of the goal)."""
    c = np.maximum(sonar - body_radius, 0.05)
    mag = np.where(c < d1, eta * (1.0 / c - 1.0 / d1) / (c * c), 0.0)  # (P, R)
    g = np.minimum(np.asarray(goal_dist, float) / d1, 1.0) ** n
    return -(mag[:, :, None] * dirs[None]).sum(axis=1) * g[:, None]


def agent_repulsion(pos: np.ndarray, others: np.ndarray, reach: float, body: float, vmax: float) -> np.ndarray:
    """(P, 2) push of each of `pos` away from `others` (Q, 2) closer than `reach` (centre distance),
    growing linearly to `vmax` at contact distance `body`; identical points are ignored."""
    d = pos[:, None, :] - others[None, :, :]
    n = np.sqrt((d * d).sum(axis=2))
    w = np.where((n < reach) & (n > 1e-6), np.clip((reach - n) / max(reach - body, 1e-6), 0.0, 1.0), 0.0)
    return vmax * (w[:, :, None] * d / np.maximum(n, 1e-9)[:, :, None]).sum(axis=1)


def safety_filter(vel: np.ndarray, pos: np.ndarray, points: np.ndarray, valid: np.ndarray, body: np.ndarray,
                  margin: float, tau: float, iterations: int = 4) -> np.ndarray:
    """Limit each velocity so that its approach speed toward every obstacle point (P, Q, 2) is at most
    max(0, (clearance - margin) / tau), clearance = distance - body (P, Q). Projects the worst violation
    away, `iterations` times."""
    rel = pos[:, None, :] - points  # away from the points
    dist = np.sqrt((rel * rel).sum(axis=2))
    away = rel / np.maximum(dist, 1e-9)[..., None]
    allowed = np.maximum(0.0, (dist - body - margin) / tau)
    v = vel.copy()
    rows = np.arange(len(v))
    for _ in range(iterations):
        approach = -(away * v[:, None, :]).sum(axis=2)
        viol = np.where(valid, approach - allowed, -np.inf)
        k = viol.argmax(axis=1)
        worst = viol[rows, k]
        fix = np.where(worst > 0, worst, 0.0)
        v = v + fix[:, None] * away[rows, k]
    return v
