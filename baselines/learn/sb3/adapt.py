"""Fitting a saved model to an env: observation padding, team and size checks, recurrent state.

A model's json (`models/NAME.json`) records the HuntConfig it was trained on. A model trained with padded
observations (`obs_max_auvs`, `obs_max_targets`, e.g. through the curriculum) runs on any scenario whose teams
fit the padding: the env's (unpadded) observations are padded to the model's layout here. Anything else that
changes the observation (team, map cells, rays, a larger team than the padding) is refused with a message
naming the model, before any episode runs.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env

__all__ = ["model_config", "observation_adapter", "RecurrentState"]


def model_config(json_path: str | Path) -> dict[str, Any] | None:
    """The HuntConfig fields a model was trained with (None when its json has none)."""
    p = Path(json_path)
    if not p.exists():
        return None
    return json.loads(p.read_text()).get("config")


def observation_adapter(name: str, model_obs: int, trained: dict[str, Any] | None, cfg: Any, team: str):
    """A function env observations (..., n) -> model observations (..., model_obs), or None (identity).

    Raises ValueError naming `name` when the model cannot run on `cfg` for `team`."""
    env_layout = auv_hunt_env.ObservationLayout(team, cfg)
    if env_layout.size == model_obs and (trained is None or _same_padding(trained, cfg)):
        return None
    if trained is None:
        raise ValueError(f"model {name}: expects {model_obs} observation floats, the {cfg.scenario} {team} give "
                         f"{env_layout.size} (and the model has no json telling how it was trained)")
    mt = trained.get("learners")
    if mt in ("pursuers", "targets") and mt != team:
        raise ValueError(f"model {name}: trained for the {mt}, not the {team}")
    for f in ("n_rays", "map_cells"):
        if trained.get(f) is not None and trained[f] != getattr(cfg, f):
            raise ValueError(f"model {name}: trained with {f}={trained[f]}, scenario {cfg.scenario} has "
                             f"{getattr(cfg, f)}")
    max_a, max_t = trained.get("obs_max_auvs"), trained.get("obs_max_targets")
    if max_a is None and max_t is None:
        raise ValueError(f"model {name}: trained on {trained.get('n_auvs')} AUVs / {trained.get('n_targets')} "
                         f"targets without padding ({model_obs} floats); scenario {cfg.scenario} gives "
                         f"{env_layout.size}")
    if (max_a is not None and cfg.n_auvs > max_a) or (max_t is not None and cfg.n_targets > max_t):
        raise ValueError(f"model {name}: padded for at most {max_a} AUVs / {max_t} targets, scenario "
                         f"{cfg.scenario} has {cfg.n_auvs} / {cfg.n_targets}")
    target = auv_hunt_env.ObservationLayout(team, cfg.replace(obs_max_auvs=max_a, obs_max_targets=max_t))
    if target.size != model_obs:
        raise ValueError(f"model {name}: expects {model_obs} observation floats, padding scenario "
                         f"{cfg.scenario} to its layout gives {target.size}")
    if env_layout.padded:
        raise ValueError(f"model {name}: the env is padded differently (obs_max_auvs={cfg.obs_max_auvs}, "
                         f"obs_max_targets={cfg.obs_max_targets}) from the model ({max_a}, {max_t})")
    return target.pad


def _same_padding(trained: dict[str, Any], cfg: Any) -> bool:
    return trained.get("obs_max_auvs") == cfg.obs_max_auvs and trained.get("obs_max_targets") == cfg.obs_max_targets


class RecurrentState:
    """LSTM states of a recurrent SB3 model kept per agent name across `act` calls."""

    def __init__(self, model: Any):
        lstm = getattr(model, "policy", model).lstm_actor  # a full RecurrentPPO or its policy module
        self.shape = (lstm.num_layers, lstm.hidden_size)
        self.states: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def reset(self) -> None:
        self.states = {}

    def gather(self, names: list[str]) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
        z = np.zeros(self.shape, np.float32)
        h = np.stack([self.states.get(n, (z, z))[0] for n in names], axis=1)
        c = np.stack([self.states.get(n, (z, z))[1] for n in names], axis=1)
        start = np.array([n not in self.states for n in names])
        return (h, c), start

    def scatter(self, names: list[str], state: tuple[np.ndarray, np.ndarray]) -> None:
        h, c = state
        for i, n in enumerate(names):
            self.states[n] = (h[:, i].copy(), c[:, i].copy())
