"""The paper's scenarios (Section 3) as named config factories, and their registry.

Each factory takes `HuntConfig` overrides and returns a validated config.
Fixed layouts (3.1-3.3) are our own drawings in the spirit of the paper's
figures (which give no coordinates); 3.4's scenarios draw everything per seed.
`register_scenario(name, factory)` adds one (also as the PettingZoo id `auv_hunt/NAME-v0`).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from .config import Circle, HuntConfig, MovingCircle, Polygon

__all__ = ["SCENARIOS", "TRAINING_SCENARIOS", "CURRICULUM", "make_scenario", "register_scenario", "REGISTRY_ID",
           "REGISTRY_IDS"]

_ROW4 = ((44.0, 12.0), (54.0, 12.0), (64.0, 12.0), (74.0, 12.0))
_ROW6 = ((34.0, 12.0), (44.0, 12.0), (54.0, 12.0), (64.0, 12.0), (74.0, 12.0), (84.0, 12.0))

_STATIC = (  # the static obstacles of Figs. 4-6
    Circle(30.0, 45.0, 5.0),
    Polygon(((70.0, 38.0), (82.0, 40.0), (78.0, 50.0), (68.0, 47.0))),
    Circle(95.0, 80.0, 4.0),
    Polygon(((40.0, 78.0), (50.0, 76.0), (47.0, 86.0))),
    Circle(20.0, 95.0, 3.5),
)


def one_target(**overrides: Any) -> HuntConfig:
    """3.1, Fig. 3: four AUVs, one target, no obstacles."""
    base = HuntConfig(n_auvs=4, n_targets=1, obstacles=(), n_obstacles=0, auv_starts=_ROW4,
                      target_starts=((80.0, 92.0),), scenario="one_target")
    return base.replace(**overrides)


def dynamic_obstacle(**overrides: Any) -> HuntConfig:
    """3.1, Fig. 4: four AUVs, one target, static obstacles and two moving ones."""
    base = HuntConfig(
        n_auvs=4, n_targets=1, obstacles=_STATIC[:3], n_obstacles=3, auv_starts=_ROW4,
        target_starts=((80.0, 92.0),),
        dynamic_obstacles=(MovingCircle(15.0, 65.0, 3.0, 0.12, 0.0), MovingCircle(100.0, 25.0, 3.0, 0.0, 0.1)),
        scenario="dynamic_obstacle",
    )
    return base.replace(**overrides)


def two_targets(**overrides: Any) -> HuntConfig:
    """3.2, Fig. 5: six AUVs, two targets, static obstacles."""
    base = HuntConfig(n_auvs=6, n_targets=2, obstacles=_STATIC, n_obstacles=len(_STATIC), auv_starts=_ROW6,
                      target_starts=((35.0, 62.0), (92.0, 100.0)), scenario="two_targets")
    return base.replace(**overrides)


# Fig. 6's story: R3 finds T1 (20.5 m above it), R1, R2, R3, R6 are the nearest four; R4 and R5 search on. R3
# breaks down at 30 s and R4 (nearer than R5) replaces it; R6 breaks down at 40 s and R5 replaces it; R1, R2,
# R4, R5 make the capture. R1-R5 start near the bottom wall (so they search upward at once), R6 up right.
_FIG6 = ((40.0, 10.0), (76.0, 10.0), (58.0, 10.0), (14.0, 12.0), (104.0, 12.0), (84.0, 60.0))


def breakdown(**overrides: Any) -> HuntConfig:
    """3.3, Fig. 6: six AUVs, one target, two hunters break down (R3 at 30 s, R6 at 40 s); R4 replaces R3, R5 R6."""
    base = HuntConfig(n_auvs=6, n_targets=1, obstacles=_STATIC, n_obstacles=len(_STATIC), auv_starts=_FIG6,
                      target_starts=((58.0, 30.5),), breakdowns=((2, 30.0), (5, 40.0)), scenario="breakdown")
    return base.replace(**overrides)


def comparison(**overrides: Any) -> HuntConfig:
    """3.4, Table 1: six AUVs, two targets, 4-6 random obstacles, random deployment per seed."""
    return HuntConfig(scenario="comparison").replace(**overrides)


def pso_comparison(**overrides: Any) -> HuntConfig:
    """3.4, Figs. 7-8: four AUVs, one target, random obstacles and deployment per seed."""
    return HuntConfig(n_auvs=4, n_targets=1, scenario="pso_comparison").replace(**overrides)


SCENARIOS: dict[str, Callable[..., HuntConfig]] = {
    "one_target": one_target,
    "dynamic_obstacle": dynamic_obstacle,
    "two_targets": two_targets,
    "breakdown": breakdown,
    "comparison": comparison,
    "pso_comparison": pso_comparison,
}


_SMALL = dict(area_size=50.0, n_obstacles=0, max_cycles=400, map_cells=5, sensing_range=12.0, start_clearance=0.0,
              target_speed=0.08, target_wander_speed=0.05, target_sensing_range=6.0, collision="penalty",
              reward_approach=1.0, reward_collision=-0.5)


def _training(name: str, **fields: Any) -> Callable[..., HuntConfig]:
    def factory(**overrides: Any) -> HuntConfig:
        return pso_comparison(**fields, scenario=name).replace(**overrides)

    return factory


# Smaller tasks for learning from scratch (not in the paper): a 50 m empty area, 4 AUVs, 1 target, 200 s
# episodes, contacts penalised instead of ending the episode. Documented in models/README.md.
TRAINING_SCENARIOS: dict[str, Callable[..., HuntConfig]] = {
    # random starts; a slow target (flees at 0.08 m/s within 6 m); capture: 3 AUVs within 8 m, held 2 steps
    "hunt_small": _training("hunt_small", **_SMALL, capture_count=3, capture_radius=8.0, capture_hold_steps=2),
    # hunt_small with the AUVs starting in the four corners and sensing 20 m: the team closes in from all sides
    "hunt_corners": _training("hunt_corners", **{**_SMALL, "sensing_range": 20.0}, capture_count=3,
                              capture_radius=8.0, capture_hold_steps=2,
                              auv_starts=((6.0, 6.0), (44.0, 6.0), (44.0, 44.0), (6.0, 44.0))),
    # hunt_small with the paper's capture rule (4 AUVs within 5 m, held 3 steps)
    "hunt_small4": _training("hunt_small4", **_SMALL),
    # the targets' ground: AUVs sense 10 m, targets flee at 0.10 m/s within 8 m; capture: 3 within 6 m, 3 steps
    "evade_small": _training("evade_small", area_size=50.0, n_obstacles=0, max_cycles=400, map_cells=5,
                             sensing_range=10.0, start_clearance=0.0, target_speed=0.10, target_wander_speed=0.05,
                             target_sensing_range=8.0, collision="penalty", capture_count=3, capture_radius=6.0),
}


# The curriculum up to `comparison` (one observation size throughout: 6 AUVs, 2 targets padded, 12 x 12 map,
# 16 rays, 15 m sensing; the paper's capture rule). Shaping: encirclement potential; the last stage ends
# on contact like the benchmark and charges a crash the time it skips. Documented in models/README.md.
_CURRICULUM_COMMON = dict(obs_max_auvs=6, obs_max_targets=2, map_cells=12, reward_encircle=5.0, shaping_gamma=0.99)
_CURRICULUM_STAGES = {
    # 50 m, empty, 4 AUVs, 1 target, 300 s, contacts penalised
    "cur1_open50": dict(n_auvs=4, n_targets=1, area_size=50.0, n_obstacles=0, max_cycles=600, start_clearance=0.0,
                        collision="penalty", reward_collision=-1.0),
    # 70 m, 1-2 obstacles, 4 AUVs, 1 target, 500 s
    "cur2_obst70": dict(n_auvs=4, n_targets=1, area_size=70.0, n_obstacles=(1, 2), max_cycles=1000,
                        start_clearance=0.0, collision="penalty", reward_collision=-1.0),
    # 90 m, 2-4 obstacles, 6 AUVs, 2 targets, 1000 s
    "cur3_two90": dict(n_auvs=6, n_targets=2, area_size=90.0, n_obstacles=(2, 4), max_cycles=2000,
                       start_clearance=2.0, collision="penalty", reward_collision=-1.0),
    # comparison with contacts penalised
    "cur4_comparison_penalty": dict(collision="penalty", reward_collision=-1.0),
    # comparison as benchmarked (a contact ends the episode), crash charged the remaining time cost
    "cur5_comparison": dict(reward_crash_remaining=1.0),
}


def _curriculum(name: str, **fields: Any) -> Callable[..., HuntConfig]:
    def factory(**overrides: Any) -> HuntConfig:
        return comparison(**_CURRICULUM_COMMON, **fields, scenario=name).replace(**overrides)

    return factory


CURRICULUM: tuple[str, ...] = tuple(_CURRICULUM_STAGES)
TRAINING_SCENARIOS.update({name: _curriculum(name, **f) for name, f in _CURRICULUM_STAGES.items()})


def make_scenario(name: str, **overrides: Any) -> HuntConfig:
    """The config of scenario `name` (paper or training scenario) with `overrides` applied."""
    factory = SCENARIOS.get(name) or TRAINING_SCENARIOS.get(name)
    if factory is None:
        raise ValueError(f"scenario must be one of {sorted(SCENARIOS) + sorted(TRAINING_SCENARIOS)}, got {name!r}")
    return factory(**overrides)


# --- the registry: names, PettingZoo ids ------------------------------------------------------------

REGISTRY_ID = "auv_hunt/AUVHunt-v0"  # the default scenario ("comparison")
# One id per scenario, e.g. "auv_hunt/comparison-v0", "auv_hunt/hunt_corners-v0" (README, "Version history").
REGISTRY_IDS: dict[str, str] = {}
_NAME = re.compile(r"[a-z][a-z0-9_]*")  # an id's name part: lowercase, digits, underscores


def register_scenario(name: str, factory: Callable[..., HuntConfig] | HuntConfig, *, training: bool = False) -> None:
    """Add scenario `name`: `make_scenario(name, **overrides)`, `parallel_env(name)` and the PettingZoo ids
    `auv_hunt/NAME-v0` (parallel and AEC) then build it. `factory(**overrides) -> HuntConfig`, or a
    `HuntConfig` (its `replace(**overrides)`); the configs it makes carry `scenario=name`. `training`: list it
    in `TRAINING_SCENARIOS` (tasks for learning) instead of `SCENARIOS`. `ValueError` for a name that is not
    lowercase letters, digits and underscores (starting with a letter), one already registered, or a factory
    that does not make a valid `HuntConfig`. Register in a module the worker processes import too (the
    benchmark's process pool may start fresh interpreters)."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"scenario name must be lowercase letters, digits and underscores, starting with a letter "
                         f"(it becomes the id auv_hunt/NAME-v0), got {name!r}")
    if name in SCENARIOS or name in TRAINING_SCENARIOS:
        raise ValueError(f"scenario {name!r} is already registered")
    if isinstance(factory, HuntConfig):
        base = factory

        def factory(**overrides: Any) -> HuntConfig:
            return base.replace(**overrides)
    elif not callable(factory):
        raise ValueError(f"scenario {name!r}: factory must be a callable returning a HuntConfig, or a HuntConfig; "
                         f"got {factory!r}")
    make = _named(name, factory)
    try:
        make()  # a factory that fails, or makes no HuntConfig, is refused now, not at its first use
    except ValueError as e:
        msg = str(e) if str(e).startswith(f"scenario {name!r}") else f"scenario {name!r}: {e}"
        raise ValueError(msg) from None
    (TRAINING_SCENARIOS if training else SCENARIOS)[name] = make
    _register_ids(name)


def _named(name: str, factory: Callable[..., HuntConfig]) -> Callable[..., HuntConfig]:
    def make(**overrides: Any) -> HuntConfig:
        try:
            cfg = factory(**overrides)
        except TypeError as e:
            raise ValueError(f"scenario {name!r}: {e}") from None
        if not isinstance(cfg, HuntConfig):
            raise ValueError(f"scenario {name!r}: its factory must return a HuntConfig, got {type(cfg).__name__}")
        return cfg if cfg.scenario == name else cfg.replace(scenario=name)

    make.__doc__ = factory.__doc__
    return make


def _register_id(env_id: str, kwargs: dict) -> None:
    """`env_id` (parallel and AEC) with PettingZoo's registry where the installed version has one, through this
    package's own entry points (`auv_hunt_env:parallel_env`, `auv_hunt_env:env`):
    `pettingzoo.env_registry.make("parallel", "auv_hunt/one_target-v0", max_cycles=400)`. Neither PettingZoo 1.28
    nor Gymnasium 1.x discovers packages through entry-point groups, so the ids exist once `auv_hunt_env` is
    imported (a registered scenario's once it is registered)."""
    try:
        from pettingzoo.env_registry.registration import aec_registry, parallel_registry, register
    except ImportError:  # PettingZoo without a registry
        return
    if env_id not in parallel_registry:
        register("parallel", env_id, entry_point="auv_hunt_env:parallel_env", kwargs=kwargs)
    if env_id not in aec_registry:
        register("aec", env_id, entry_point="auv_hunt_env:env", kwargs=kwargs)


def _register_ids(name: str) -> None:
    REGISTRY_IDS[name] = f"auv_hunt/{name}-v0"
    _register_id(REGISTRY_IDS[name], {"scenario": name})


_register_id(REGISTRY_ID, {})
for _name in (*SCENARIOS, *TRAINING_SCENARIOS):
    _register_ids(_name)
