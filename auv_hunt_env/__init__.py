"""auv-hunt-env: multi-AUV cooperative target hunting as a PettingZoo environment.

    import auv_hunt_env
    env = auv_hunt_env.parallel_env()          # ParallelEnv, scenario "comparison"
    aec = auv_hunt_env.env(scenario="one_target")  # AEC version (native: one world step per cycle)
"""

from __future__ import annotations

from typing import Any

from . import jitcache
from .aec import AUVHuntAEC
from .config import Circle, HuntConfig, MovingCircle, Polygon
from .env import AUVHuntEnv
from .observation import ObservationLayout
from .scenarios import (
    CURRICULUM,
    REGISTRY_ID,
    REGISTRY_IDS,
    SCENARIOS,
    TRAINING_SCENARIOS,
    make_scenario,
    register_scenario,
)

jitcache.install()  # before any kernel runs: a corrupt numba cache repairs itself (see jitcache)

__all__ = [
    "parallel_env", "env", "raw_env", "AUVHuntEnv", "AUVHuntAEC", "HuntConfig", "Circle", "Polygon", "MovingCircle",
    "SCENARIOS", "TRAINING_SCENARIOS", "CURRICULUM", "make_scenario", "register_scenario", "ObservationLayout",
    "ENV_ID", "REGISTRY_ID", "REGISTRY_IDS",
]
__version__ = "0.1.0"

ENV_ID = "auv_hunt_v0"
raw_env = AUVHuntEnv


def parallel_env(scenario: str | HuntConfig = "comparison", render_mode: str | None = None,
                 **overrides: Any) -> AUVHuntEnv:
    """The parallel environment (`scenario` name or `HuntConfig`, `HuntConfig` overrides)."""
    return AUVHuntEnv(scenario, render_mode=render_mode, **overrides)


def env(scenario: str | HuntConfig = "comparison", render_mode: str | None = None, **overrides: Any) -> AUVHuntAEC:
    """The AEC version (`AUVHuntAEC`): the agents act in turn, the world steps once per cycle; the same
    episodes as PettingZoo's `parallel_to_aec(parallel_env(...))`, without its per-turn overhead."""
    return AUVHuntAEC(scenario, render_mode=render_mode, **overrides)
