"""The three cooperation degrees of IPF and the descent of their potential (Applied Sciences 8(6) 973, 2018,
eqs. 3-11; SPEC 6.1 item 3).

The degrees (team-level scalars over the working AUVs):

- `dispersion_degree` H_D = exp(-(delta - mu)^2 / (2 sigma^2)), delta = mean
  pairwise distance / diagonal, mu, sigma = running mean and half-range of
  delta (sigma floored).
- `homodromous_degree` H_H = mean over pairs of the circular difference of
  the 45-degree heading sectors, divided by its maximum (4), so in [0, 1].
- `district_degree` H_DD: our reading of eq. 10 (whose terms are not defined
  precisely in the paper): the number of districts occupied by AUVs divided by
  the most that could be occupied, min(m, N_d); 1 = spread out, 1/min(m, N_d)
  = all in one district.

Eq. 3 (first case): an exploring AUV's repulsive potential is
U = w_D/H_D + w_H/H_H + w_DD/H_DD. `degree_descent` gives each AUV the descent
of each term with respect to its own position (positions in units of the area
side) and heading (radians), per unit weight, as a velocity demand in fractions
of v_A. The one bounded change: H is floored at `FLOOR` (0.05) where 1/H is
undefined (H_H = 0 when every heading shares a sector). Closed forms and finite
differences per degree:

- dispersion: d(1/H_D)/d p_i in closed form, holding the running mu and sigma
  fixed; only while delta < mu (the team is tighter than usual, SPEC), so the
  push is apart, along the gradient of the mean pairwise distance.
- homodromous: H_H is a step function of the heading, so the finite difference
  of turning one sector (45 deg) left or right; the push is lateral toward the
  better turn, magnitude (decrease of 1/H_H) / (pi/4). Equal turns (a
  maximum of 1/H_H): away from the nearest moving teammate in the same sector,
  else left for even indices, right for odd.
- district: H_DD is a step function of the position, so the finite difference
  of moving into each other district that still has unexplored area
  (>= `DISTRICT_OPEN`), over the distance to its centre; the push goes toward
  the steepest (ties: the most unexplored, then the lowest index).

NumPy keeps the transcendental functions and the means; the per-AUV loops run
in the numba kernels beside each function.
"""

from __future__ import annotations

import math

import numpy as np

from auv_hunt_env.jit import entry, falses, helper, zeros2

from ..protocol import mean, njit
from .fields import f64, unit_xy

__all__ = [
    "FLOOR", "SECTORS", "MOVING", "DISTRICT_OPEN", "dispersion_degree", "heading_sectors", "homodromous_degree",
    "district_of", "district_degree", "district_unexplored", "dispersion_descent", "homodromous_descent",
    "district_descent", "degree_descent", "degree_step",
]

FLOOR = 0.05  # H is floored here where 1/H is undefined
SECTORS = 8  # heading sectors of the homodromous degree
MOVING = 0.02  # m/s: slower AUVs have no heading for the homodromous degree
DISTRICT_OPEN = 0.05  # a district with less unexplored fraction is no destination of the district push


# the degrees -------------------------------------------------------------------


def dispersion_degree(pos: np.ndarray, history: np.ndarray, diagonal: float, sigma_floor: float = 0.02):
    """(H_D, delta): `pos` (m, 2) working AUVs; `history` (k,) earlier deltas (this step's delta is appended)."""
    h, delta, _, _ = dispersion_state(pos, history, diagonal, sigma_floor)
    return h, delta


def dispersion_state(pos: np.ndarray, history: np.ndarray, diagonal: float, sigma_floor: float = 0.02):
    """(H_D, delta, mu, sigma) of `dispersion_degree`."""
    m = len(pos)
    if m < 2:
        return 1.0, 0.0, 0.0, sigma_floor
    delta = float(mean(_pair_distances(f64(pos))) / diagonal)
    hist = np.append(history, delta)
    mu = mean(hist)
    sigma = max(0.5 * float(hist.max() - hist.min()), sigma_floor)
    return math.exp(-((delta - mu) ** 2) / (2 * sigma * sigma)), delta, mu, sigma


@njit
def _pair_distances(pos):
    """(m (m - 1) / 2,) distances between the rows of `pos` (m, 2), pairs i < j in row-major order."""
    m = len(pos)
    out = np.empty(m * (m - 1) // 2)
    k = 0
    for i in range(m):
        for j in range(i + 1, m):
            d0, d1 = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1]
            out[k] = math.sqrt(d0 * d0 + d1 * d1)
            k += 1
    return out


def heading_sectors(vel: np.ndarray, n_sectors: int = SECTORS) -> np.ndarray:
    """(m,) sector index of each heading (sector k covers [k, k+1) * 360/n_sectors deg from +x)."""
    return entry(_heading_sectors)(np.arctan2(vel[:, 1], vel[:, 0]), int(n_sectors))


@helper
def _heading_sectors(angle, n_sectors):
    """`heading_sectors` from the headings' atan2 `angle` (m,)."""
    out = np.empty(len(angle), np.int64)
    for i in range(len(angle)):
        a = angle[i] % (2 * math.pi)
        out[i] = math.floor(a / (2 * math.pi / n_sectors) + 1e-9) % n_sectors  # numba's floor is an int
    return out


def homodromous_degree(sectors: np.ndarray, n_sectors: int = SECTORS) -> float:
    """H_H in [0, 1]: mean pairwise circular sector difference / (n_sectors // 2); 1 if fewer than 2 AUVs."""
    m = len(sectors)
    if m < 2:
        return 1.0
    return entry(_sector_sum)(np.asarray(sectors, np.int64), int(n_sectors)) / (m * (m - 1) // 2) / (n_sectors // 2)


@helper
def _circ(a, b, n_sectors):
    d = abs(a - b) % n_sectors
    return min(d, n_sectors - d)


@helper
def _sector_sum(sectors, n_sectors):
    """Sum over pairs of the circular difference of the `sectors` (m,) (exact: integer sum)."""
    m = len(sectors)
    total = 0
    for i in range(m):
        for j in range(i + 1, m):
            total += _circ(sectors[i], sectors[j], n_sectors)
    return total


def district_of(pos: np.ndarray, area: float, n_districts: int = 4) -> np.ndarray:
    """(m,) district index (row-major, rows = y) of each position; `n_districts` must be a square."""
    return entry(_district_of)(f64(pos).reshape(-1, 2), float(area), math.isqrt(n_districts))


@helper
def _district_of(pos, area, k):
    """`district_of` with `k` districts a side."""
    side = area / k
    out = np.empty(len(pos), np.int64)
    for i in range(len(pos)):
        ix = min(max(math.floor(pos[i, 0] / side), 0), k - 1)  # numba's floor is an int
        iy = min(max(math.floor(pos[i, 1] / side), 0), k - 1)
        out[i] = iy * k + ix
    return out


def district_degree(districts: np.ndarray, n_districts: int = 4) -> float:
    """H_DD in (0, 1]: occupied districts / min(m, N_d)."""
    m = len(districts)
    if m == 0:
        return 1.0
    return len(set(np.asarray(districts).tolist())) / min(m, n_districts)


def district_unexplored(explored: np.ndarray, n_districts: int = 4) -> np.ndarray:
    """(N_d,) unexplored fraction of each district from the coarse map [iy, ix]."""
    return entry(_district_unexplored)(f64(explored), math.isqrt(n_districts), int(n_districts))


@helper
def _district_unexplored(explored, k, n_districts):
    """`district_unexplored` with `k` districts a side."""
    m = explored.shape[0]
    w, c = np.empty(n_districts), np.empty(n_districts)
    for d in range(n_districts):
        w[d] = c[d] = 0.0
    for iy in range(m):
        by = min((iy * k) // m, k - 1)
        for ix in range(m):
            d = by * k + min((ix * k) // m, k - 1)
            w[d] += explored[iy, ix]
            c[d] += 1.0
    for d in range(n_districts):
        w[d] = 1.0 - w[d] / c[d]
    return w


# descent of U = w_D / H_D + w_H / H_H + w_DD / H_DD (per unit weight) ----------------------------


def dispersion_descent(pos: np.ndarray, delta: float, mu: float, sigma: float, h_d: float, diagonal: float,
                       scale: float) -> np.ndarray:
    """(m, 2) -d(1/max(H_D, FLOOR))/d(p_i / scale) for each AUV, zero unless delta < mu."""
    return entry(_dispersion_descent)(f64(pos), float(delta), float(mu), float(sigma), float(h_d), float(diagonal),
                                      float(scale))


@helper
def _dispersion_descent(pos, delta, mu, sigma, h_d, diagonal, scale):
    m = len(pos)
    out = zeros2(m)
    if m < 2 or not delta < mu or h_d < FLOOR:
        return out
    # 1/H = exp((delta - mu)^2 / (2 sigma^2)); d(1/H)/d delta = (delta - mu) / (sigma^2 H);
    # d delta / d p_i = (2 / (m (m - 1) diagonal)) sum_j unit(p_i - p_j)
    c = (mu - delta) / (sigma * sigma * h_d) * 2.0 / (m * (m - 1) * diagonal) * scale
    for i in range(m):
        s0 = s1 = 0.0
        for j in range(m):
            if j != i:
                u0, u1 = unit_xy(pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1])
                s0, s1 = s0 + u0, s1 + u1
        out[i, 0], out[i, 1] = c * s0, c * s1
    return out


def homodromous_descent(pos: np.ndarray, vel: np.ndarray, sectors: np.ndarray | None = None,
                        n_sectors: int = SECTORS, min_speed: float = MOVING) -> np.ndarray:
    """(m, 2) lateral descent of 1/max(H_H, FLOOR) w.r.t. each moving AUV's heading (finite difference of one
    sector; see the module docstring). `sectors`: `heading_sectors(vel, n_sectors)` if known."""
    vel = f64(vel)
    sectors = heading_sectors(vel, n_sectors) if sectors is None else np.asarray(sectors, np.int64)
    return entry(_homodromous_descent)(f64(pos), vel, sectors, int(n_sectors), float(min_speed))


@helper
def _homodromous_descent(pos, vel, sectors, n_sectors, min_speed):
    m = len(pos)
    out = zeros2(m)
    moving = falses(m)
    for i in range(m):
        moving[i] = math.sqrt(vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1]) > min_speed
    n = 0
    for i in range(m):
        n += moving[i]
    if n < 2:
        return out
    pairs = n * (n - 1) // 2
    half = n_sectors // 2
    total = 0
    for i in range(m):
        for j in range(i + 1, m):
            if moving[i] and moving[j]:
                total += _circ(sectors[i], sectors[j], n_sectors)
    u_now = 1.0 / max(total / pairs / half, FLOOR)
    step = 2 * math.pi / n_sectors
    for i in range(m):
        if not moving[i]:
            continue
        own = left = right = 0
        for j in range(m):
            if j != i and moving[j]:
                own += _circ(sectors[i], sectors[j], n_sectors)
                left += _circ(sectors[i] + 1, sectors[j], n_sectors)
                right += _circ(sectors[i] - 1, sectors[j], n_sectors)
        gain_l = u_now - 1.0 / max((total - own + left) / pairs / half, FLOOR)
        gain_r = u_now - 1.0 / max((total - own + right) / pairs / half, FLOOR)
        best = max(gain_l, gain_r)
        if best <= 0.0:
            continue
        h0, h1 = unit_xy(vel[i, 0], vel[i, 1])
        l0, l1 = -h1, h0
        if gain_l > gain_r:
            sense = 1.0
        elif gain_r > gain_l:
            sense = -1.0
        else:  # tie: away from the nearest moving teammate in the same sector
            near, side = np.inf, 0.0
            for j in range(m):
                if j != i and moving[j] and sectors[j] == sectors[i]:
                    r0, r1 = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]
                    d = math.sqrt(r0 * r0 + r1 * r1)
                    if d < near:
                        near, side = d, l0 * r0 + l1 * r1
            if abs(side) > 1e-6:
                sense = -1.0 if side > 0 else 1.0
            else:
                sense = 1.0 if i % 2 == 0 else -1.0
        mag = sense * best / step
        out[i, 0], out[i, 1] = mag * l0, mag * l1
    return out


def district_descent(pos: np.ndarray, area: float, unexplored: np.ndarray, n_districts: int = 4,
                     scale: float | None = None) -> np.ndarray:
    """(m, 2) finite-difference descent of 1/H_DD w.r.t. each AUV's position (units of `scale`, default the
    area side): toward the district whose entry lowers 1/H_DD most per unit distance to its centre."""
    return entry(_district_descent)(f64(pos), float(area), f64(unexplored), math.isqrt(n_districts), int(n_districts),
                                    float(area if scale is None else scale))


@helper
def _district_descent(pos, area, unexplored, k, n_districts, scale):
    m = len(pos)
    out = zeros2(m)
    if m < 2:
        return out
    side = area / k
    dist = _district_of(pos, area, k)
    counts = np.empty(n_districts, np.int64)
    for d in range(n_districts):
        counts[d] = 0
    for i in range(m):
        counts[dist[i]] += 1
    occupied = 0
    for d in range(n_districts):
        if counts[d] > 0:
            occupied += 1
    cap = min(m, n_districts)
    u_now = cap / occupied
    for i in range(m):
        own = dist[i]
        best, best_d, best_dist = 0.0, -1, 1.0
        for d in range(n_districts):
            if d == own or unexplored[d] < DISTRICT_OPEN:
                continue
            after = occupied - (1 if counts[own] == 1 else 0) + (1 if counts[d] == 0 else 0)
            c0, c1 = (d % k + 0.5) * side, (d // k + 0.5) * side
            r = max(math.sqrt((c0 - pos[i, 0]) ** 2 + (c1 - pos[i, 1]) ** 2), 1e-9)
            rate = (u_now - cap / after) / r * scale
            if rate > best + 1e-12 or (best_d >= 0 and abs(rate - best) <= 1e-12
                                        and unexplored[d] > unexplored[best_d]):
                best, best_d, best_dist = rate, d, r
        if best_d >= 0 and best > 0.0:
            c0, c1 = (best_d % k + 0.5) * side, (best_d // k + 0.5) * side
            out[i, 0] = best * (c0 - pos[i, 0]) / best_dist
            out[i, 1] = best * (c1 - pos[i, 1]) / best_dist
    return out


def degree_descent(pos: np.ndarray, vel: np.ndarray, state: tuple[float, float, float, float], area: float,
                   unexplored: np.ndarray, n_districts: int = 4, sectors: np.ndarray | None = None) -> np.ndarray:
    """(3, m, 2) the descents of 1/H_D, 1/H_H, 1/H_DD per unit weight (fractions of v_A) for the working AUVs
    `pos`, `vel` (m, 2); `state` = `dispersion_state(...)`; positions in units of the `area` side."""
    h_d, delta, mu, sigma = state
    out = np.empty((3, len(pos), 2))
    out[0] = dispersion_descent(pos, delta, mu, sigma, h_d, math.hypot(area, area), area)
    out[1] = homodromous_descent(pos, vel, sectors)
    out[2] = district_descent(pos, area, unexplored, n_districts)
    return out


@njit
def degree_step(pos, vel, angle, moving, state, area, diagonal, explored, k, n_districts, coef, explorer):
    """`degree_descent` and the degrees' values in one call, scaled by `coef` (3,) (the weights times v_A;
    the district weight also times its gate): `pos`, `vel` (m, 2) the working AUVs, `angle` (m,) their
    headings' atan2, `moving` (m,) faster than `MOVING`, `state` = `dispersion_state(...)`, `diagonal` of the
    `area`, the coarse `explored` map, `k` districts a side, `explorer` (m,) bool. Returns (pushes (3, m, 2)
    in m/s, H_H, H_DD, (4,) each degree's |push| and their sum's |push| summed over the explorers, m/s)."""
    m = len(pos)
    h_d, delta, mu, sigma = state
    sectors = _heading_sectors(angle, SECTORS)
    n = 0
    for i in range(m):
        n += moving[i]
    moved = np.empty(n, np.int64)  # sectors[moving], without compiling boolean indexing
    q = 0
    for i in range(m):
        if moving[i]:
            moved[q] = sectors[i]
            q += 1
    h_h = _sector_sum(moved, SECTORS) / (n * (n - 1) // 2) / (SECTORS // 2) if n >= 2 else 1.0
    dist = _district_of(pos, area, k)
    seen = falses(n_districts)
    n_occ = 0
    for i in range(m):
        if not seen[dist[i]]:
            seen[dist[i]] = True
            n_occ += 1
    h_dd = n_occ / min(m, n_districts) if m > 0 else 1.0
    p0 = _dispersion_descent(pos, delta, mu, sigma, h_d, diagonal, area)
    p1 = _homodromous_descent(pos, vel, sectors, SECTORS, MOVING)
    p2 = _district_descent(pos, area, _district_unexplored(explored, k, n_districts), k, n_districts, area)
    out = np.empty((3, m, 2))
    for i in range(m):  # element copies: an array slice assignment would compile numba's error formatter
        for c in range(2):
            out[0, i, c], out[1, i, c], out[2, i, c] = p0[i, c], p1[i, c], p2[i, c]
    sums = np.empty(4)
    for d in range(4):
        sums[d] = 0.0
    for d in range(3):
        for i in range(m):
            out[d, i, 0] *= coef[d]
            out[d, i, 1] *= coef[d]
    for i in range(m):
        if explorer[i]:
            t0 = t1 = 0.0
            for d in range(3):
                sums[d] += math.sqrt(out[d, i, 0] * out[d, i, 0] + out[d, i, 1] * out[d, i, 1])
                t0, t1 = t0 + out[d, i, 0], t1 + out[d, i, 1]
            sums[3] += math.sqrt(t0 * t0 + t1 * t1)
    return out, h_h, h_dd, sums
