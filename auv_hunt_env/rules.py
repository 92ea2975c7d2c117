"""The task's rules as pure functions: capture, breakdowns, rewards."""

from __future__ import annotations

import math

import numpy as np

from .config import HuntConfig
from .jit import entry, helper, njit

__all__ = ["encircled", "capture_step", "due_breakdowns", "pursuer_team_terms", "pursuer_own_terms",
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


def capture_step(cfg: HuntConfig, auv_pos, working, target_pos, free, hold, d2=None) -> tuple[np.ndarray, np.ndarray]:
    """One step of the capture rule.

    A free target is *surrounded* when at least `capture_count` working AUVs lie
    within `capture_radius` and encircle it. `hold` counts consecutive
    surrounded steps; a target is caught when it reaches `capture_hold_steps`.
    `d2` (T, A), the squared target-AUV distances, may be passed if known.
    Returns (new hold counts, newly caught mask).
    """
    if d2 is None:
        d = auv_pos[None, :, :] - target_pos[:, None, :]  # (T, A, 2)
        d2 = (d * d).sum(axis=2)
    new_hold, caught = np.array(hold, np.int64), np.zeros(len(target_pos), bool)
    entry(_capture)(d2, working, free, target_pos, auv_pos, cfg.capture_radius ** 2, cfg.capture_count,
                    cfg.capture_hold_steps, new_hold, caught)
    return new_hold, caught


@helper
def _capture(d2, working, free, target_pos, auv_pos, radius2, count, hold_steps, hold, caught) -> int:
    """`capture_step` in place: advance the hold counts `hold`, fill the newly
    caught mask `caught`; returns how many targets were caught."""
    n_caught = 0
    n_auvs = d2.shape[1]
    near, ang = np.empty(n_auvs, np.int64), np.empty(n_auvs)
    for j in range(d2.shape[0]):
        caught[j] = False
        if free[j]:
            n_near = np.int64(0)  # not a literal 0: _encircles compiles once, for int64
            for i in range(n_auvs):
                if d2[j, i] <= radius2 and working[i]:
                    near[n_near] = i
                    n_near += 1
            if n_near >= count and _encircles(target_pos[j, 0], target_pos[j, 1], auv_pos, near, n_near, ang, 1e-9):
                hold[j] += 1
                caught[j] = hold[j] >= hold_steps
                n_caught += caught[j]
                continue
        hold[j] = 0
    return n_caught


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
