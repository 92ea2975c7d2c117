"""Built-in target behaviour (SPEC 3): random walk until an AUV is sensed, then flee."""

from __future__ import annotations

import math

import numpy as np

from .config import HuntConfig
from .jit import helper, njit
from .rules import sort_prefix
from .structs import KernelData, LazyBundle, bundle

__all__ = ["TargetBehaviour", "TargetData", "widest_gap_bisector", "target_demands", "idle_target_fields"]

WANDER_PERIOD = 2.0  # s between random-walk draws
TURN_DEG = 30.0
REPULSION_RANGE = 5.0  # m: walls and obstacles push targets inside this distance
REPULSION_GAIN = 2.0


@njit
def widest_gap_bisector(bearings: np.ndarray) -> float:
    """Angle (rad) bisecting the widest gap between `bearings` (rad)."""
    return _bisect_widest_gap(bearings.copy(), bearings.shape[0])


@helper
def _bisect_widest_gap(ang: np.ndarray, n: int) -> float:
    """`widest_gap_bisector` of `ang[:n]`, which it overwrites (wrapped to [0, 2 pi), sorted)."""
    for m in range(n):
        ang[m] = ang[m] % (2 * math.pi)  # bit for bit np.mod, without compiling the ufunc
    sort_prefix(ang, n)
    best, k = -1.0, 0
    for m in range(n - 1):
        if ang[m + 1] - ang[m] > best:
            best, k = ang[m + 1] - ang[m], m
    if ang[0] + 2 * math.pi - ang[n - 1] > best:  # the gap that wraps around
        best, k = ang[0] + 2 * math.pi - ang[n - 1], n - 1
    return ang[k] + best / 2


class TargetData(KernelData):
    """What `target_demands` reads of a `TargetBehaviour`: each target's wander `heading` (rad) and `speed`
    (T,) (updated in place), the sensing `range2` (m^2), `flee_speed` and `wander_speed` (m/s)."""

    FIELDS = ("heading", "speed", "range2", "flee_speed", "wander_speed")


make_target_data = bundle(TargetData)


class TargetBehaviour:
    """Velocity demands for every target; uncooperative, seeded by the env's rng.

    `planned` may hold the demands of the next `act` computed ahead from the
    same inputs (by `perception.Perception`, when `draws_next()` is False: no
    random draw comes first); `act` then returns them.
    """

    def __init__(self, cfg: HuntConfig):
        self.cfg = cfg
        self.range2 = cfg.target_sensing_range ** 2
        self.draw_every = max(1, round(WANDER_PERIOD / cfg.dt))
        self.heading, self.speed = np.zeros(cfg.n_targets), np.zeros(cfg.n_targets)  # set by reset
        self.step_count = 0
        self.planned: np.ndarray | None = None
        self.kernel_fields = TargetData.values(heading=self.heading, speed=self.speed, range2=float(self.range2),
                                               flee_speed=float(cfg.target_speed),
                                               wander_speed=float(cfg.target_wander_speed))

    kernel_data = LazyBundle(TargetData)

    def reset(self, rng: np.random.Generator) -> None:
        n = self.cfg.n_targets
        self.heading[:] = rng.uniform(0, 2 * math.pi, n)
        self.speed[:] = rng.uniform(0, self.cfg.target_wander_speed, n)
        self.step_count = 0
        self.planned = None

    def draws_next(self) -> bool:
        """Whether the next `act` starts with a random-walk draw."""
        return self.step_count % self.draw_every == 0

    def act(self, rng: np.random.Generator, rel: np.ndarray, d2: np.ndarray, working: np.ndarray,
            rays: np.ndarray, ray_dirs: np.ndarray) -> np.ndarray:
        """Velocity demands (T, 2) from what the targets sense: `rel` (T, A, 2)
        target-minus-AUV vectors with squared lengths `d2` (T, A), and the
        targets' sonar `rays` (T, R) in metres along `ray_dirs` (R, 2)."""
        if self.planned is not None:
            out, self.planned = self.planned, None
            self.step_count += 1
            return out
        cfg = self.cfg
        # every WANDER_PERIOD: a new speed in [0, wander speed) and a turn in [-TURN_DEG, TURN_DEG) per target
        draws = rng.random(2 * cfg.n_targets) if self.draws_next() else NO_DRAWS
        self.step_count += 1
        out = np.empty((cfg.n_targets, 2))
        target_demands(self.kernel_data, draws, rel, d2, working, rays, ray_dirs, out)
        return out


def idle_target_fields() -> tuple:
    """`TargetData` fields for no built-in targets (learning targets): what `perception.Perception` binds then."""
    return TargetData.values(heading=NO_DRAWS, speed=NO_DRAWS, range2=0.0, flee_speed=0.0, wander_speed=0.0)


@helper
def _unit2(x: float, y: float) -> tuple[float, float]:
    n = math.sqrt(x * x + y * y)
    return (x / n, y / n) if n > 1e-12 else (0.0, 0.0)


NO_DRAWS = np.zeros(0)


@njit
def target_demands(targets, draws, rel, d2, working, rays, dirs, out):
    """Fill `out` (T, 2) with each target's velocity demand (`targets`: the `TargetData`); a wandering target
    that is repelled turns its `heading` (updated in place) away. With `draws`
    (2T uniform [0, 1) numbers), each target first takes a new wander `speed`
    and turns its `heading` by up to TURN_DEG (both updated in place).

    Flee: along the inverse-square-weighted sum of the target-minus-AUV vectors
    of the AUVs it senses, averaged with the bisector of the widest gap between
    them when it senses two or more. Sonar repulsion: each ray shorter than
    REPULSION_RANGE pushes back by (1/d - 1/REPULSION_RANGE).
    """
    heading, speed, range2 = targets.heading, targets.speed, targets.range2
    flee_speed, wander_speed = targets.flee_speed, targets.wander_speed
    n_targets, n_auvs, n_rays = d2.shape[0], d2.shape[1], dirs.shape[0]
    if draws.shape[0]:
        for j in range(n_targets):  # as rng.uniform(0, wander_speed) and np.radians(rng.uniform(-TURN, TURN))
            speed[j] = wander_speed * draws[j]
            heading[j] += (-TURN_DEG + 2 * TURN_DEG * draws[n_targets + j]) * (math.pi / 180.0)
    gain = REPULSION_GAIN * 4.0 / n_rays
    for j in range(n_targets):
        rx = ry = 0.0
        repelled = False
        for r in range(n_rays):
            if rays[j, r] < REPULSION_RANGE:
                repelled = True
                push = 1.0 / max(rays[j, r], 1e-3) - 1.0 / REPULSION_RANGE
                rx -= gain * push * dirs[r, 0]
                ry -= gain * push * dirs[r, 1]
        fx = fy = 0.0
        sensed = np.empty(n_auvs)  # bearings target -> sensed AUV
        n_sensed = np.int64(0)  # not a literal 0: the calls below compile once, for int64
        for i in range(n_auvs):
            if working[i] and d2[j, i] <= range2:
                w = 1.0 / max(d2[j, i], 1e-9)
                fx += rel[j, i, 0] * w
                fy += rel[j, i, 1] * w
                sensed[n_sensed] = math.atan2(-rel[j, i, 1], -rel[j, i, 0])
                n_sensed += 1
        if n_sensed:
            dx, dy = _unit2(fx, fy)
            if n_sensed >= 2:
                b = _bisect_widest_gap(sensed, n_sensed)
                dx, dy = _unit2(0.5 * dx + 0.5 * math.cos(b), 0.5 * dy + 0.5 * math.sin(b))
            s = flee_speed
        else:
            dx, dy, s = math.cos(heading[j]), math.sin(heading[j]), speed[j]
        if repelled:
            dx, dy = _unit2(dx + rx, dy + ry)
            if not n_sensed:  # a wandering target turns away from what repels it instead of pushing into it
                heading[j] = math.atan2(dy, dx)
        out[j, 0], out[j, 1] = dx * s, dy * s
