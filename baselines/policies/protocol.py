"""The team-policy protocol, parameter validation and the decoded team view.

Every team policy (scripted, learned, random) is `reset(seed=None)` plus
`act(observations) -> actions`, both dicts keyed by agent name (`auv_i`), with
an action for exactly the agents present in `observations`. Scripted
policies act on the observations alone, decoded by the env's own decoder
(`auv_hunt_env.observation.decode_pursuers`, beside the encoder), plus the static
`HuntConfig`.

Episode loops may pass `policy.act(observations)` straight to `env.step`: the
env ignores actions for agents that are already done (an AUV that broke down
this step still has an observation, but is no longer in `env.agents`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from auv_hunt_env import HuntConfig, ObservationLayout
from auv_hunt_env.env import DISCRETE_HEADINGS
from auv_hunt_env.jit import entry, helper, inline, njit, zeros2
from auv_hunt_env.observation import decode_pursuers

__all__ = ["TeamPolicy", "TeamView", "decode_team", "decode_batch", "to_actions", "check_params", "validate_ranges",
           "DISCRETE_ACTIONS", "mean", "njit", "helper", "inline", "entry"]

DISCRETE_ACTIONS = DISCRETE_HEADINGS  # Discrete(9) of the env: 8 headings 45 deg apart CCW from +x, then stop


# The baselines kernels use the env's decorators (`auv_hunt_env.jit`: cached, NumPy's error model, the same
# compile flags, so the numba library functions both packages call compile once per process). See
# `baselines.policies.scripted` for the kernels' bit-for-bit contract.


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
    names: list[str]  # (P,) their agent names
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

    acting: np.ndarray  # (P,) bool: the present AUVs that are working (others get a zero action)
    present_pos: np.ndarray  # (P, 2) positions of the present AUVs
    unknown_fraction: float  # N_u / N: fraction of the targets not found yet
    unexplored_fraction: float  # A_u / A: mean unexplored fraction of the coarse map
    known: np.ndarray | None = None  # (A,) bool: status known (working or broken); None: all (global sharing)


def mean(a: np.ndarray) -> float:
    """`a.mean()` (the same pairwise sum) without its overhead."""
    return float(np.add.reduce(a, axis=None) / a.size)


@functools.lru_cache(maxsize=256)
def _present(keys: tuple[str, ...]) -> tuple[np.ndarray, list[str]]:
    """Sorted AUV indices and names of the observation dict's keys."""
    present = sorted(int(k.split("_")[1]) for k in keys)
    if not present:
        raise ValueError("observations: empty dict (no AUV to act for)")
    return np.array(present, dtype=np.intp), [f"auv_{i}" for i in present]


def decode_team(observations: dict[str, np.ndarray], layout: ObservationLayout, n_auvs: int) -> TeamView:
    """Decode a team's observations into one `TeamView`."""
    present, names = _present(tuple(observations))
    batch = np.array([observations[k] for k in names], dtype=np.float64)
    return decode_batch(batch, present, names, layout, n_auvs)


def decode_batch(batch: np.ndarray, present: np.ndarray, names: list[str], layout: ObservationLayout,
                 n_auvs: int) -> TeamView:
    """`decode_team` of the (P, size) float64 observations of the `present` AUVs (sorted) named `names`."""
    pos, vel, working, sonar, time, found, caught, t_pos, t_vel, t_age, explored = decode_pursuers(
        layout, batch, present, n_auvs)
    return TeamView(present=present, names=names, pos=pos, vel=vel, working=working, sonar=sonar, time=float(time),
                    t_found=found, t_caught=caught, t_pos=t_pos, t_vel=t_vel, t_age=t_age, explored=explored,
                    acting=working[present], present_pos=pos[present],
                    unknown_fraction=1.0 - mean(found),
                    unexplored_fraction=1.0 - mean(explored))


def to_actions(view: TeamView, velocity: np.ndarray, config: HuntConfig) -> dict[str, Any]:
    """Actions for the present AUVs from demanded velocities (P, 2) in m/s."""
    a = _to_unit_actions(np.asarray(velocity, float), view.acting, float(config.auv_speed))
    if config.action_type == "discrete":
        d = ((a[:, None, :] - DISCRETE_ACTIONS[None]) ** 2).sum(axis=2)
        return dict(zip(view.names, d.argmin(axis=1).tolist()))
    a = np.minimum(np.maximum(a, -1.0), 1.0).astype(np.float32)  # np.clip, without its overhead
    return dict(zip(view.names, a))


@njit
def _to_unit_actions(vel, acting, speed):
    """(P, 2) demanded velocities / `speed`, norm clipped to 1, zero where not `acting`."""
    out = zeros2(len(vel))
    for r in range(len(vel)):
        if not acting[r]:
            continue
        a0, a1 = vel[r, 0] / speed, vel[r, 1] / speed
        norm = math.sqrt(a0 * a0 + a1 * a1)
        if norm > 1.0:
            a0, a1 = a0 / max(norm, 1e-12), a1 / max(norm, 1e-12)
        out[r, 0], out[r, 1] = a0, a1
    return out
