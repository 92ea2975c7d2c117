"""Uniform random team policy (seeded)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_hunt_env import HuntConfig

from ..protocol import check_params

__all__ = ["RandomPolicy", "RandomParams"]


@dataclass(frozen=True)
class RandomParams:
    """No parameters."""


class RandomPolicy:
    """Uniform actions in Box(-1, 1, (2,)) (or uniform over Discrete(9)) for every present agent."""

    def __init__(self, config: HuntConfig | None = None, **params):
        self.config = config if config is not None else HuntConfig()
        self.params = check_params(RandomParams, params)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, observations: dict) -> dict:
        names = sorted(observations, key=lambda k: int(k.split("_")[1]))
        if self.config.action_type == "discrete":
            return dict(zip(names, self.rng.integers(0, 9, len(names)).tolist()))
        a = self.rng.uniform(-1.0, 1.0, (len(names), 2)).astype(np.float32)
        return {n: a[k] for k, n in enumerate(names)}
