"""The team-policy protocol, parameter validation and the decoded team view.

Every team policy (scripted, learned, random) is `reset(seed=None)` plus
`act(observations) -> actions`, both dicts keyed by agent name (`auv_i`), with
an action for exactly the agents present in `observations`. Scripted
policies act on the observations alone, decoded with
`auv_hunt_env.ObservationLayout("pursuers", config).physical`, plus the static
`HuntConfig`.

Episode loops may pass `policy.act(observations)` straight to `env.step`: the
env ignores actions for agents that are already done (an AUV that broke down
this step still has an observation, but is no longer in `env.agents`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from auv_hunt_env import HuntConfig, ObservationLayout
from auv_hunt_env.env import DISCRETE_HEADINGS

__all__ = ["TeamPolicy", "TeamView", "decode_team", "to_actions", "check_params", "validate_ranges", "run_episode",
           "DISCRETE_ACTIONS"]

DISCRETE_ACTIONS = DISCRETE_HEADINGS  # Discrete(9) of the env: 8 headings 45 deg apart CCW from +x, then stop


@runtime_checkable
class TeamPolicy(Protocol):
    """A policy for a whole team: one call per control step."""

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, Any]: ...


def check_params(cls: type, params: dict[str, Any]) -> Any:
    """`cls(**params)` for a parameter dataclass; unknown names raise `ValueError` listing the allowed ones."""
    allowed = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for {cls.__name__}; allowed: {', '.join(allowed)}")
    return cls(**params)


def validate_ranges(obj: Any, ranges: dict[str, tuple[float, float]], ints: tuple[str, ...] = ()) -> None:
    """Raise `ValueError` naming the field and its range for any value outside `ranges` (inclusive)."""
    for name, (lo, hi) in ranges.items():
        v = getattr(obj, name)
        is_num = (isinstance(v, int) and not isinstance(v, bool)) or (isinstance(v, float) and math.isfinite(v))
        if name in ints:
            is_num = is_num and isinstance(v, int)
        if not is_num or not lo <= v <= hi:
            kind = "an integer" if name in ints else "a finite number"
            raise ValueError(f"{name} must be {kind} in [{lo}, {hi}], got {v!r}")


@dataclass
class TeamView:
    """What the team knows this step, in metres / m/s / seconds (from the observations alone)."""

    present: np.ndarray  # (P,) indices of the AUVs that have an observation
    pos: np.ndarray  # (A, 2) every AUV (broken ones where they stopped)
    vel: np.ndarray  # (A, 2)
    working: np.ndarray  # (A,) bool
    sonar: np.ndarray  # (P, n_rays) metres
    time: float
    t_found: np.ndarray  # (T,) bool
    t_caught: np.ndarray  # (T,) bool
    t_pos: np.ndarray  # (T, 2) last known absolute position
    t_vel: np.ndarray  # (T, 2)
    t_age: np.ndarray  # (T,) s since last sensed
    explored: np.ndarray  # (m, m) explored fraction per coarse cell, [iy, ix]

    @property
    def acting(self) -> np.ndarray:
        """(P,) bool: the present AUVs that are working (others get a zero action)."""
        return self.working[self.present]


def decode_team(observations: dict[str, np.ndarray], layout: ObservationLayout, n_auvs: int) -> TeamView:
    """Decode a team's observations into one `TeamView`."""
    present = np.array(sorted(int(k.split("_")[1]) for k in observations), dtype=np.intp)
    if not len(present):
        raise ValueError("observations: empty dict (no AUV to act for)")
    batch = np.stack([observations[f"auv_{i}"] for i in present])
    ph = layout.physical(batch)
    pos = np.zeros((n_auvs, 2))
    vel = np.zeros((n_auvs, 2))
    working = np.zeros(n_auvs, bool)
    i0 = present[0]
    others = np.array([j for j in range(n_auvs) if j != i0], dtype=np.intp)
    mates = ph["teammates"]
    if len(others):
        pos[others, 0] = ph["position"][0, 0] + mates["dx"][0]
        pos[others, 1] = ph["position"][0, 1] + mates["dy"][0]
        vel[others, 0] = mates["vx"][0]
        vel[others, 1] = mates["vy"][0]
        working[others] = mates["working"][0] > 0.5
    pos[present] = ph["position"]
    vel[present] = ph["velocity"]
    if len(present) > 1:  # i0's own status from the second observer's column
        working[i0] = mates["working"][1][i0 if i0 < present[1] else i0 - 1] > 0.5
    else:
        working[i0] = True
    working &= np.isin(np.arange(n_auvs), present)  # a missing auv_i is broken
    tg = ph["targets"]
    found = tg["found"][0] > 0.5
    t_pos = np.stack([tg["dx"][0], tg["dy"][0]], axis=1) + ph["position"][0]
    return TeamView(
        present=present, pos=pos, vel=vel, working=working, sonar=ph["sonar"], time=float(ph["time"][0]),
        t_found=found, t_caught=(tg["caught"][0] > 0.5) & found, t_pos=np.where(found[:, None], t_pos, 0.0),
        t_vel=np.stack([tg["vx"][0], tg["vy"][0]], axis=1), t_age=tg["age"][0], explored=ph["explored"][0],
    )


def to_actions(view: TeamView, velocity: np.ndarray, config: HuntConfig) -> dict[str, Any]:
    """Actions for the present AUVs from demanded velocities (P, 2) in m/s."""
    a = np.asarray(velocity, float) / config.auv_speed
    norm = np.sqrt((a * a).sum(axis=1, keepdims=True))
    a = np.where(norm > 1.0, a / np.maximum(norm, 1e-12), a)
    a = np.where(view.acting[:, None], a, 0.0)
    names = [f"auv_{i}" for i in view.present]
    if config.action_type == "discrete":
        d = ((a[:, None, :] - DISCRETE_ACTIONS[None]) ** 2).sum(axis=2)
        return dict(zip(names, d.argmin(axis=1).tolist()))
    a = np.clip(a, -1.0, 1.0).astype(np.float32)
    return {n: a[k] for k, n in enumerate(names)}


def run_episode(env: Any, policy: TeamPolicy, seed: int | None = None, max_steps: int | None = None) -> dict:
    """One episode of `policy` on a pursuer-learner `env`; returns the episode stats."""
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    steps = 0
    while env.agents and (max_steps is None or steps < max_steps):
        acts = policy.act(obs)
        obs, _, _, _, _ = env.step({a: acts[a] for a in env.agents})
        steps += 1
    return env.episode_stats()
