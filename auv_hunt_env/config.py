"""Every tunable of the hunting world, as one frozen, validated dataclass.

`HuntConfig` holds the defaults of SPEC.md; `HuntConfig(**fields)` and
`config.replace(**fields)` validate every field and raise `ValueError` naming
the field and the allowed values before anything is built.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Circle", "Polygon", "MovingCircle", "HuntConfig"]


@dataclass(frozen=True)
class Circle:
    """A static circular obstacle (metres)."""

    x: float
    y: float
    radius: float


@dataclass(frozen=True)
class Polygon:
    """A static convex polygon obstacle; vertices counter-clockwise (metres)."""

    vertices: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class MovingCircle:
    """A dynamic circular obstacle moving at constant velocity, bouncing off walls."""

    x: float
    y: float
    radius: float
    vx: float
    vy: float


CURRENTS = ("none", "uniform", "vortex", "shear")
CAPTURE_RULES = ("surround", "hull")
COLLISIONS = ("fail", "penalty")
ACTION_TYPES = ("continuous", "discrete")
LEARNERS = ("pursuers", "targets", "all")


@dataclass(frozen=True)
class HuntConfig:
    """The world, sensing, rules and rewards of one hunting task (SPEC defaults).

    Lengths are metres, times seconds, speeds m/s. Fields left `None` are drawn
    at random per seed (positions, obstacles) or derived (see each comment).
    """

    # world
    n_auvs: int = 6
    n_targets: int = 2
    n_obstacles: int | tuple[int, int] = (4, 6)  # exact count, or inclusive range drawn per seed
    area_size: float = 120.0  # square area side
    auv_radius: float = 0.5
    target_radius: float = 0.5
    obstacle_size: tuple[float, float] = (3.0, 12.0)  # diameter range of random obstacles
    obstacle_gap: float = 3.0  # min gap between obstacles and to start positions
    obstacles: tuple[Circle | Polygon, ...] | None = None  # fixed layout instead of random
    dynamic_obstacles: tuple[MovingCircle, ...] = ()
    auv_starts: tuple[tuple[float, float], ...] | None = None
    target_starts: tuple[tuple[float, float], ...] | None = None
    start_clearance: float = 5.0  # extra target-AUV start distance beyond sensing_range
    # physics
    dt: float = 0.5
    substeps: int = 5  # raised automatically so no body moves > radius/4 per substep
    auv_speed: float = 0.25
    target_speed: float = 0.15  # fleeing
    target_wander_speed: float = 0.10
    accel_time: float | None = None  # time to reach a demanded velocity; None = dt
    current: str = "none"
    current_speed: float = 0.05
    current_heading_deg: float = 0.0  # uniform current direction
    # sensing
    sensing_range: float = 15.0
    target_sensing_range: float = 15.0
    n_rays: int = 16
    explore_cell: float = 2.0
    map_cells: int = 12  # coarse explored map in the observation: map_cells x map_cells
    # fixed observation size across tasks (a curriculum): pad the teammate / target tables to this many AUVs /
    # targets, each row with a last `present` column (1 = a real row); None = today's layout (no padding)
    obs_max_auvs: int | None = None
    obs_max_targets: int | None = None
    comm_range: float | None = None  # None: global, instant sharing; else multi-hop links of at most this length
    position_noise: float = 0.0  # m, Gaussian sigma on sensed target and teammate positions (limits.py)
    sonar_noise: float = 0.0  # m, Gaussian sigma on sonar ranges
    detection_prob: float = 1.0  # chance per step that an AUV detects a target within sensing_range
    share_delay: float = 0.0  # s (whole control steps): age of what teammates share
    # rules
    capture_radius: float = 5.0
    capture_count: int = 4
    capture_hold_steps: int = 3
    # "surround": walls, obstacles and broken AUVs close bearings within capture_wall_radius (SPEC 4); "hull": AUVs only
    capture_rule: str = "surround"
    capture_wall_radius: float = 1.5  # m: surface points this close to a target's centre cover their bearing
    collision: str = "fail"
    max_cycles: int = 4000  # control steps; T_max = max_cycles * dt (2000 s)
    breakdowns: tuple[tuple[int, float], ...] = ()  # scheduled (auv index, time s)
    breakdown_rate: float = 0.0  # random breakdowns per AUV per second
    # agents
    action_type: str = "continuous"
    learners: str = "pursuers"
    # pursuer rewards
    reward_capture: float = 10.0
    reward_time: float = -0.01
    reward_collision: float = -5.0
    reward_explore: float = 5.0  # times the newly explored fraction of free area
    reward_detection: float = 2.0
    reward_approach: float = 0.0  # per metre of progress toward the nearest known target
    # shaping against the crash-early trap (README, Rewards); 0 = off, and the term is then not reported
    reward_crash_remaining: float = 0.0  # x the time cost of the steps a collision ending the episode skips
    reward_encircle: float = 0.0  # potential-based encirclement shaping, gamma * Phi(s') - Phi(s) (Ng et al. 1999)
    shaping_gamma: float = 0.99  # the gamma of that shaping (use the learner's discount)
    # target rewards
    reward_survival: float = 0.01
    reward_caught: float = -10.0
    # free-form tag for the scenario this config came from
    scenario: str = field(default="custom", compare=False)

    def __post_init__(self) -> None:
        _validate(self)

    def replace(self, **changes: Any) -> HuntConfig:
        """A copy with `changes` applied; unknown fields raise `ValueError`.

        Changing a team size drops that team's fixed start positions (unless
        given too), and changing `n_obstacles` drops a fixed obstacle layout, so
        a scenario's other settings still apply with random placement.
        """
        _check_names(changes)
        for count, fixed in (("n_auvs", "auv_starts"), ("n_targets", "target_starts"), ("n_obstacles", "obstacles")):
            if count in changes and fixed not in changes and getattr(self, fixed) is not None \
                    and changes[count] != getattr(self, count):
                changes[fixed] = None
        return dataclasses.replace(self, **changes)

    # derived quantities -------------------------------------------------
    @property
    def time_limit(self) -> float:
        return self.max_cycles * self.dt

    @property
    def max_current(self) -> float:
        return 0.0 if self.current == "none" else self.current_speed

    @property
    def max_body_speed(self) -> float:
        """Largest speed any body can be commanded to, current included."""
        dyn = max((math.hypot(o.vx, o.vy) for o in self.dynamic_obstacles), default=0.0)
        return max(self.auv_speed, self.target_speed, self.target_wander_speed, dyn) + self.max_current

    @property
    def physics_substeps(self) -> int:
        """Substeps per control step: at least `substeps`, and enough that no body
        moves more than a quarter of the smallest radius per substep."""
        step = self.max_body_speed * self.dt
        quarter = min(self.auv_radius, self.target_radius) / 4
        return max(self.substeps, math.ceil(step / quarter - 1e-9))

    @property
    def obstacle_count_range(self) -> tuple[int, int]:
        n = self.n_obstacles
        return (n, n) if isinstance(n, int) else (int(n[0]), int(n[1]))


_dataclass_init = HuntConfig.__init__


def _checked_init(self, *args: Any, **kwargs: Any) -> None:
    _check_names(kwargs)  # ValueError naming the field, not the dataclass's TypeError
    _dataclass_init(self, *args, **kwargs)


HuntConfig.__init__ = _checked_init


# validation ---------------------------------------------------------------


def _check_names(changes: dict) -> None:
    names = {f.name for f in dataclasses.fields(HuntConfig)}
    unknown = sorted(set(changes) - names)
    if unknown:
        raise ValueError(
            f"unknown HuntConfig field(s) {unknown}; allowed fields: {', '.join(sorted(names))}"
        )


def _is_int(v: Any) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_))


def _is_real(v: Any) -> bool:
    if not isinstance(v, numbers.Real) or isinstance(v, (bool, np.bool_)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # an int too large for a float
        return False


def _int(name: str, v: Any, lo: int, hi: int) -> None:
    if not _is_int(v) or not lo <= v <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {v!r}")


def _real(name: str, v: Any, lo: float, hi: float, *, open_lo: bool = False) -> None:
    ok = _is_real(v) and (lo < v if open_lo else lo <= v) and v <= hi
    if not ok:
        lb = "(" if open_lo else "["
        raise ValueError(f"{name} must be a finite number in {lb}{lo}, {hi}], got {v!r}")


def _choice(name: str, v: Any, options: tuple[str, ...]) -> None:
    if not isinstance(v, str) or v not in options:
        raise ValueError(f"{name} must be one of {list(options)}, got {v!r}")


def _points(name: str, v: Any, count: int, area: float) -> None:
    if v is None:
        return
    ok = isinstance(v, (tuple, list)) and len(v) == count
    ok = ok and all(
        isinstance(p, (tuple, list)) and len(p) == 2 and all(_is_real(c) and 0 < c < area for c in p)
        for p in v
    )
    if not ok:
        raise ValueError(
            f"{name} must be None or {count} (x, y) pairs strictly inside (0, {area}), got {v!r}"
        )


def _validate(c: HuntConfig) -> None:
    _int("n_auvs", c.n_auvs, 1, 64)
    _int("n_targets", c.n_targets, 1, 16)
    n = c.n_obstacles
    if _is_int(n):
        _int("n_obstacles", n, 0, 64)
    elif not (
        isinstance(n, (tuple, list)) and len(n) == 2 and all(_is_int(k) and 0 <= k <= 64 for k in n)
        and n[0] <= n[1]
    ):
        raise ValueError(
            f"n_obstacles must be an integer in [0, 64] or a pair (lo, hi) with 0 <= lo <= hi <= 64, got {n!r}")
    _real("area_size", c.area_size, 10.0, 2000.0)
    _real("auv_radius", c.auv_radius, 0.05, 5.0)
    _real("target_radius", c.target_radius, 0.05, 5.0)
    s = c.obstacle_size
    random_obstacles = c.obstacles is None and c.obstacle_count_range[1] > 0
    top = c.area_size / 2 if random_obstacles else math.inf  # only drawn obstacles must fit the area
    if not (isinstance(s, (tuple, list)) and len(s) == 2 and all(_is_real(k) for k in s) and 0 < s[0] <= s[1] <= top):
        raise ValueError(
            f"obstacle_size must be a pair (lo, hi) with 0 < lo <= hi <= area_size/2 = {c.area_size / 2}, got {s!r}")
    _real("obstacle_gap", c.obstacle_gap, 0.0, c.area_size / 4)
    if c.obstacles is not None:
        if not isinstance(c.obstacles, (tuple, list)) or not all(isinstance(o, (Circle, Polygon)) for o in c.obstacles):
            raise ValueError(f"obstacles must be None or a tuple of Circle/Polygon, got {c.obstacles!r}")
        for o in c.obstacles:
            if isinstance(o, Circle):
                _circle("obstacles", o, c.area_size)
            elif not (isinstance(o.vertices, (tuple, list)) and len(o.vertices) >= 3 and all(
                    isinstance(v, (tuple, list)) and len(v) == 2 and all(_is_real(k) for k in v) for v in o.vertices)
                    and _convex_ccw(o.vertices)):
                raise ValueError(f"obstacles: polygon {o.vertices!r} must have >= 3 finite (x, y) vertices, "
                                 "convex, counter-clockwise")
    dyn = c.dynamic_obstacles
    if not isinstance(dyn, (tuple, list)) or not all(isinstance(o, MovingCircle) for o in dyn):
        raise ValueError(f"dynamic_obstacles must be a tuple of MovingCircle, got {c.dynamic_obstacles!r}")
    for o in c.dynamic_obstacles:
        _circle("dynamic_obstacles", o, c.area_size)
        if not (_is_real(o.vx) and _is_real(o.vy) and math.hypot(o.vx, o.vy) <= 20.0):
            raise ValueError(f"dynamic_obstacles: velocity ({o.vx!r}, {o.vy!r}) must be finite with speed <= 20 m/s")
    _points("auv_starts", c.auv_starts, c.n_auvs, c.area_size)
    _points("target_starts", c.target_starts, c.n_targets, c.area_size)
    _real("start_clearance", c.start_clearance, 0.0, c.area_size)
    _real("dt", c.dt, 0.01, 5.0)
    _int("substeps", c.substeps, 1, 100)
    _real("auv_speed", c.auv_speed, 0.0, 20.0, open_lo=True)
    _real("target_speed", c.target_speed, 0.0, 20.0)
    _real("target_wander_speed", c.target_wander_speed, 0.0, 20.0)
    if c.accel_time is not None:
        _real("accel_time", c.accel_time, 0.0, 100.0, open_lo=True)
    _choice("current", c.current, CURRENTS)
    _real("current_speed", c.current_speed, 0.0, 5.0)
    _real("current_heading_deg", c.current_heading_deg, -360.0, 360.0)
    _real("sensing_range", c.sensing_range, 0.5, c.area_size * 1.5)
    _real("target_sensing_range", c.target_sensing_range, 0.0, c.area_size * 1.5)
    _int("n_rays", c.n_rays, 1, 360)
    _real("explore_cell", c.explore_cell, c.area_size / 1000, c.area_size / 4)
    _int("map_cells", c.map_cells, 1, 64)
    if c.obs_max_auvs is not None:
        _int("obs_max_auvs", c.obs_max_auvs, c.n_auvs, 64)
    if c.obs_max_targets is not None:
        _int("obs_max_targets", c.obs_max_targets, c.n_targets, 16)
    _real("shaping_gamma", c.shaping_gamma, 0.0, 1.0)
    if c.comm_range is not None:
        _real("comm_range", c.comm_range, 0.0, c.area_size * 1.5, open_lo=True)
    _real("position_noise", c.position_noise, 0.0, 50.0)
    _real("sonar_noise", c.sonar_noise, 0.0, c.sensing_range)
    _real("detection_prob", c.detection_prob, 0.0, 1.0, open_lo=True)
    _real("share_delay", c.share_delay, 0.0, 600.0)
    if c.sensing_range / c.explore_cell > 100:  # bounds the explored-map window marked per AUV and step
        raise ValueError(f"explore_cell must be >= sensing_range / 100 = {c.sensing_range / 100} m, "
                         f"got {c.explore_cell!r}")
    _real("capture_radius", c.capture_radius, 0.1, c.area_size)
    _int("capture_count", c.capture_count, 1, 64)
    _int("capture_hold_steps", c.capture_hold_steps, 1, 1000)
    _choice("capture_rule", c.capture_rule, CAPTURE_RULES)
    _real("capture_wall_radius", c.capture_wall_radius, 0.0, c.area_size / 2)
    _choice("collision", c.collision, COLLISIONS)
    _int("max_cycles", c.max_cycles, 1, 10_000_000)
    _real("breakdown_rate", c.breakdown_rate, 0.0, 1.0)
    b = c.breakdowns
    if not isinstance(b, (tuple, list)) or not all(
        isinstance(e, (tuple, list)) and len(e) == 2 and _is_int(e[0]) and 0 <= e[0] < c.n_auvs
        and _is_real(e[1]) and e[1] >= 0 for e in b
    ):
        raise ValueError(
            f"breakdowns must be a tuple of (auv index in [0, {c.n_auvs - 1}], time >= 0 s) pairs, got {b!r}"
        )
    _possible(c)
    _choice("action_type", c.action_type, ACTION_TYPES)
    _choice("learners", c.learners, LEARNERS)
    for f in dataclasses.fields(c):
        if f.name.startswith("reward_"):
            _real(f.name, getattr(c, f.name), -1e6, 1e6)
    if not isinstance(c.scenario, str):
        raise ValueError(f"scenario must be a string, got {c.scenario!r}")
    lo, _ = c.obstacle_count_range
    if c.obstacles is None and lo > 0:
        d_min = c.obstacle_size[0] + c.obstacle_gap
        capacity = (c.area_size / d_min) ** 2 * 0.5
        if lo > capacity:
            raise ValueError(
                f"n_obstacles: {lo} obstacles of >= {c.obstacle_size[0]} m with {c.obstacle_gap} m gaps "
                f"cannot fit a {c.area_size} m area (at most about {int(capacity)})"
            )


def _possible(c: HuntConfig) -> None:
    """Refuse combinations under which no episode can succeed, naming the fields."""
    if c.capture_count > c.n_auvs:
        raise ValueError(f"capture_count ({c.capture_count}) must be <= n_auvs ({c.n_auvs}): no target could be "
                         "caught")
    if c.capture_hold_steps > c.max_cycles:
        raise ValueError(f"capture_hold_steps ({c.capture_hold_steps}) must be <= max_cycles ({c.max_cycles}): no "
                         "capture could complete")
    # breakdowns due at t <= dt fire on the first step, before its capture check: those AUVs never hunt
    lost = sorted({int(i) for i, t in c.breakdowns if t <= c.dt + 1e-9})
    if c.capture_count > c.n_auvs - len(lost):
        raise ValueError(f"capture_count ({c.capture_count}) exceeds the AUVs that ever work: n_auvs ({c.n_auvs}) "
                         f"minus AUVs {lost} that breakdowns stops on the first step (t <= dt = {c.dt} s); no "
                         "target could be caught")


def _circle(name: str, o: Circle | MovingCircle, area: float) -> None:
    if not (_is_real(o.x) and _is_real(o.y) and _is_real(o.radius) and 0 <= o.x <= area and 0 <= o.y <= area
            and 0 < o.radius <= area / 2):
        raise ValueError(f"{name}: circle ({o.x!r}, {o.y!r}, radius {o.radius!r}) needs a centre inside "
                         f"[0, {area}]^2 and 0 < radius <= area_size/2 = {area / 2}")


def _convex_ccw(vertices: tuple[tuple[float, float], ...]) -> bool:
    n = len(vertices)
    for i in range(n):
        (x0, y0), (x1, y1), (x2, y2) = vertices[i], vertices[(i + 1) % n], vertices[(i + 2) % n]
        if (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1) <= 0:
            return False
    return True
