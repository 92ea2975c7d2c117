"""What every adapter checks a model against: one agent's spaces for a config, without building an env."""

from __future__ import annotations

from typing import Any

from auv_hunt_env import HuntConfig, ObservationLayout
from auv_hunt_env.actions import action_space

__all__ = ["team_spaces"]


def team_spaces(cfg: HuntConfig, team: str = "pursuers") -> tuple[Any, Any]:
    """(observation space, action space) of one agent of `team` ("pursuers" or "targets") in `cfg`: what a
    policy must fit; the same spaces the env gives (`env.observation_space`, `env.action_space`)."""
    return ObservationLayout(team, cfg).space(), action_space(cfg.action_type)
