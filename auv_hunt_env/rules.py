"""The task's rules as pure functions: capture, breakdowns, rewards."""

from __future__ import annotations

import math

import numpy as np

from .config import HuntConfig
from .jit import entry, helper, njit

__all__ = ["encircled", "capture_step", "surface_arcs", "due_breakdowns", "pursuer_team_terms", "pursuer_own_terms",
           "target_reward_terms"]


@helper
def sort_prefix(a: np.ndarray, n: int) -> None:
    """Sort `a[:n]` in place, ascending, NaN last: the insertion sort numba's `np.sort` runs on arrays of
    fewer than 15 elements (the same order), without compiling its quicksort."""
    for i in range(1, n):
        v = a[i]
        j = i
        while j > 0 and (v < a[j - 1] or (math.isnan(a[j - 1]) and not math.isnan(v))):
            a[j] = a[j - 1]
            j -= 1
        a[j] = v


@helper
def _encircles(tx: float, ty: float, hunters: np.ndarray, rows: np.ndarray, n: int, ang: np.ndarray,
               margin: float) -> bool:
    """`encircled` for the hunters `hunters[rows[:n]]` around (tx, ty); `ang` (>= n,) is scratch space."""
    for k in range(n):
        ang[k] = math.atan2(hunters[rows[k], 1] - ty, hunters[rows[k], 0] - tx)
    sort_prefix(ang, n)
    widest = ang[0] + 2 * math.pi - ang[n - 1]
    for m in range(n - 1):
        widest = max(widest, ang[m + 1] - ang[m])
    return widest < math.pi - margin


@njit
def encircled(target: np.ndarray, hunters: np.ndarray, margin: float = 1e-9) -> bool:
    """True when the largest angular gap between the hunters' bearings around
    `target` is below 180 degrees minus `margin` radians (the target lies inside
    their hull)."""
    n = hunters.shape[0]
    rows = np.empty(n, np.int64)  # np.arange(n), without compiling it
    for k in range(n):
        rows[k] = k
    return _encircles(target[0], target[1], hunters, rows, n, np.empty(n), margin)


def capture_step(cfg: HuntConfig, auv_pos, working, target_pos, free, hold, d2=None, circles=None, edges=None,
                 counts=None) -> tuple[np.ndarray, np.ndarray]:
    """One step of the capture rule (`cfg.capture_rule`, SPEC 4).

    A free target is *surrounded* when at least `capture_count` working AUVs lie
    within `capture_radius` and the largest gap of the bearings around it that
    neither they nor (rule "surround") a surface within `capture_wall_radius`
    covers is below 180 degrees. Surfaces: the area's walls, the obstacle
    `circles` (C, 3) (static, moving and broken AUVs) and the polygon `edges`
    (E, 4). `hold` counts consecutive surrounded steps; a target is caught when
    it reaches `capture_hold_steps`. `d2` (T, A), the squared target-AUV
    distances, may be passed if known; `counts` (2, T) int64, if given, gets
    each free target's free step and (second row) pinned step added.
    Returns (new hold counts, newly caught mask).
    """
    if d2 is None:
        d = auv_pos[None, :, :] - target_pos[:, None, :]  # (T, A, 2)
        d2 = (d * d).sum(axis=2)
    circles = np.zeros((0, 3)) if circles is None else np.ascontiguousarray(circles, float).reshape(-1, 3)
    edges = np.zeros((0, 4)) if edges is None else np.ascontiguousarray(edges, float).reshape(-1, 4)
    counts = np.zeros((2, len(target_pos)), np.int64) if counts is None else counts
    new_hold, caught = np.array(hold, np.int64), np.zeros(len(target_pos), bool)
    entry(_capture)(d2, working, free, target_pos, auv_pos, cfg.capture_radius ** 2, cfg.capture_count,
                    cfg.capture_hold_steps, cfg.capture_rule == "surround", cfg.capture_wall_radius, cfg.area_size,
                    circles, edges, new_hold, caught, counts)
    return new_hold, caught


@helper
def _capture(d2, working, free, target_pos, auv_pos, radius2, count, hold_steps, surround, wall_radius, size, circles,
             edges, hold, caught, counts) -> int:
    """`capture_step` in place: advance the hold counts `hold`, fill the newly
    caught mask `caught`, add the free and pinned steps to `counts` (2, T);
    returns how many targets were caught. `surround`: the surfaces within
    `wall_radius` of a target (walls of the area `size`, `circles`, `edges`)
    close bearings too."""
    n_caught = 0
    n_auvs = d2.shape[1]
    near, ang = np.empty(n_auvs, np.int64), np.empty(n_auvs)
    arcs = np.empty((4 + circles.shape[0] + edges.shape[0], 2))
    spans = np.empty((n_auvs + 2 * arcs.shape[0], 2))
    for j in range(d2.shape[0]):
        caught[j] = False
        if free[j]:
            tx, ty = target_pos[j, 0], target_pos[j, 1]
            n_arcs = surface_arcs(tx, ty, wall_radius, size, circles, edges, arcs)
            counts[0, j] += 1
            counts[1, j] += n_arcs > 0
            n_near = np.int64(0)  # not a literal 0: _encircles compiles once, for int64
            for i in range(n_auvs):
                if d2[j, i] <= radius2 and working[i]:
                    near[n_near] = i
                    n_near += 1
            if n_near >= count and (_encircles(tx, ty, auv_pos, near, n_near, ang, 1e-9) or (
                    surround and n_arcs > 0 and _closed(tx, ty, auv_pos, near, n_near, arcs, n_arcs, spans, 1e-9))):
                hold[j] += 1
                caught[j] = hold[j] >= hold_steps
                n_caught += caught[j]
                continue
        hold[j] = 0
    return n_caught


@helper
def surface_arcs(tx: float, ty: float, reach: float, size: float, circles: np.ndarray, edges: np.ndarray,
                 arcs: np.ndarray) -> int:
    """Fill `arcs[:n]` with (first bearing, width) in radians of the bearings from (tx, ty) whose ray meets a
    surface within `reach`: the walls of `[0, size]^2`, the solid `circles` (C, 3) and the convex polygons'
    `edges` (E, 4); returns n. A ray meets a solid convex body within `reach` exactly when a point of its
    surface at that bearing lies within `reach`, so each arc is exact: a wall at distance d covers
    +-acos(d / reach) about its normal; a circle at centre distance D, radius r, +-asin(r / D) when its
    tangent points lie within reach, else +-acos((D^2 + reach^2 - r^2) / (2 D reach)) (the points of its
    rim at distance `reach`); an edge, the bearings between the ends of its part inside the disc."""
    n = 0
    for k in range(4):  # left, right, bottom, top: distance and the bearing of the wall's normal
        d = tx if k == 0 else size - tx if k == 1 else ty if k == 2 else size - ty
        if d <= reach:
            half = math.acos(max(d, 0.0) / reach) if reach > 0.0 else 0.0
            centre = math.pi if k == 0 else 0.0 if k == 1 else -0.5 * math.pi if k == 2 else 0.5 * math.pi
            arcs[n, 0], arcs[n, 1] = centre - half, 2.0 * half
            n += 1
    for c in range(circles.shape[0]):
        cx, cy, r = circles[c, 0] - tx, circles[c, 1] - ty, circles[c, 2]
        dist = math.sqrt(cx * cx + cy * cy)
        if dist - r > reach:
            continue
        if dist <= r:  # inside it: every bearing
            arcs[n, 0], arcs[n, 1] = 0.0, 2.0 * math.pi
        else:
            if dist * dist - r * r <= reach * reach:
                half = math.asin(r / dist)
            else:
                half = math.acos(min(1.0, (dist * dist + reach * reach - r * r) / (2.0 * dist * reach)))
            arcs[n, 0], arcs[n, 1] = math.atan2(cy, cx) - half, 2.0 * half
        n += 1
    for e in range(edges.shape[0]):
        ax, ay = edges[e, 0] - tx, edges[e, 1] - ty
        ex, ey = edges[e, 2] - edges[e, 0], edges[e, 3] - edges[e, 1]
        a = ex * ex + ey * ey
        b = ax * ex + ay * ey
        disc = b * b - a * (ax * ax + ay * ay - reach * reach)
        if a <= 0.0 or disc < 0.0:
            continue
        root = math.sqrt(disc)
        u0, u1 = max(0.0, (-b - root) / a), min(1.0, (-b + root) / a)
        if u0 > u1:
            continue
        px, py, qx, qy = ax + u0 * ex, ay + u0 * ey, ax + u1 * ex, ay + u1 * ey
        cross = px * qy - py * qx
        if cross >= 0.0:
            arcs[n, 0], arcs[n, 1] = math.atan2(py, px), math.atan2(cross, px * qx + py * qy)
        else:
            arcs[n, 0], arcs[n, 1] = math.atan2(qy, qx), math.atan2(-cross, px * qx + py * qy)
        n += 1
    return n


@helper
def _closed(tx: float, ty: float, hunters: np.ndarray, rows: np.ndarray, n: int, arcs: np.ndarray, n_arcs: int,
            spans: np.ndarray, margin: float) -> bool:
    """True when the largest gap of the bearings around (tx, ty) covered neither by the hunters
    `hunters[rows[:n]]` (points, n >= 1) nor by `arcs[:n_arcs]` (first bearing, width) is below 180
    degrees minus `margin`. Bearings are measured from the first hunter's, so no span crosses it once
    a span over it is split in two; `spans` (>= n + 2 n_arcs, 2) is scratch space."""
    two_pi = 2.0 * math.pi
    base = math.atan2(hunters[rows[0], 1] - ty, hunters[rows[0], 0] - tx)
    m = 0
    for k in range(n):
        a = (math.atan2(hunters[rows[k], 1] - ty, hunters[rows[k], 0] - tx) - base) % two_pi
        spans[m, 0], spans[m, 1] = a, a
        m += 1
    for k in range(n_arcs):
        if arcs[k, 1] >= two_pi:
            return True
        a = (arcs[k, 0] - base) % two_pi
        b = a + arcs[k, 1]
        spans[m, 0], spans[m, 1] = a, min(b, two_pi)
        m += 1
        if b > two_pi:
            spans[m, 0], spans[m, 1] = 0.0, b - two_pi
            m += 1
    for i in range(1, m):  # insertion sort by first bearing (a few spans)
        s0, s1 = spans[i, 0], spans[i, 1]
        j = i
        while j > 0 and spans[j - 1, 0] > s0:
            spans[j, 0], spans[j, 1] = spans[j - 1, 0], spans[j - 1, 1]
            j -= 1
        spans[j, 0], spans[j, 1] = s0, s1
    widest, reached = 0.0, 0.0
    for i in range(m):
        widest = max(widest, spans[i, 0] - reached)
        reached = max(reached, spans[i, 1])
    widest = max(widest, two_pi - reached)
    return widest < math.pi - margin


def due_breakdowns(cfg: HuntConfig, time: float, working: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """AUVs that break down in the control step ending at `time` (scheduled
    entries with time in (time - dt, time], [0, dt] for the first step so that
    t = 0 fires, plus random ones at `breakdown_rate`)."""
    out = np.zeros(len(working), bool)
    first = time - cfg.dt < 1e-9
    for i, t in cfg.breakdowns:
        if (first or time - cfg.dt < t) and t <= time + 1e-9:
            out[i] = True
    if cfg.breakdown_rate > 0:
        out |= rng.random(len(working)) < 1.0 - math.exp(-cfg.breakdown_rate * cfg.dt)
    return out & working


def pursuer_team_terms(cfg: HuntConfig, n_caught: int, n_found: int, new_explored: float) -> dict[str, float]:
    """Named reward terms every pursuer shares this step."""
    return {
        "capture": cfg.reward_capture * n_caught,
        "detection": cfg.reward_detection * n_found,
        "explore": cfg.reward_explore * new_explored,
        "time": cfg.reward_time,
    }


def pursuer_own_terms(cfg: HuntConfig, contacts: list[float], approach: list[float]) -> list[dict[str, float]]:
    """Each AUV's own named reward terms from its `contacts` (0/1) and `approach` (m) entries."""
    wc, wa = cfg.reward_collision, cfg.reward_approach
    return [{"collision": wc * c, "approach": wa * a} for c, a in zip(contacts, approach)]


def target_reward_terms(cfg: HuntConfig, alive: np.ndarray, caught_now: np.ndarray) -> dict[str, np.ndarray]:
    """Named reward terms for the targets, each (T,)."""
    return {
        "survival": cfg.reward_survival * alive,
        "caught": cfg.reward_caught * caught_now,
    }
