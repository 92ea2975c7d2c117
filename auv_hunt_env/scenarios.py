"""The paper's scenarios (Section 3) as named config factories.

Each factory takes `HuntConfig` overrides and returns a validated config.
Fixed layouts (3.1-3.3) are our own drawings in the spirit of the paper's
figures (which give no coordinates); 3.4's scenarios draw everything per seed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .config import Circle, HuntConfig, MovingCircle, Polygon

__all__ = ["SCENARIOS", "make_scenario"]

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


def breakdown(**overrides: Any) -> HuntConfig:
    """3.3, Fig. 6: six AUVs, one target, two AUVs break down (R3 early, R6 at 40 s)."""
    base = HuntConfig(n_auvs=6, n_targets=1, obstacles=_STATIC, n_obstacles=len(_STATIC), auv_starts=_ROW6,
                      target_starts=((58.0, 34.0),), breakdowns=((2, 30.0), (5, 40.0)), scenario="breakdown")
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


def make_scenario(name: str, **overrides: Any) -> HuntConfig:
    """The config of scenario `name` with `overrides` applied."""
    if name not in SCENARIOS:
        raise ValueError(f"scenario must be one of {sorted(SCENARIOS)}, got {name!r}")
    return SCENARIOS[name](**overrides)
