"""Training defaults that fit the task (issue 25): a reward without the crash-early trap, a discount whose horizon
fits the episode, and PPO rollouts that split into whole minibatches. Pure arithmetic (no SB3, no torch).

The crash-early trap. With `collision="fail"` a contact ends the episode, and every pursuer pays
`reward_time` (-0.01) each step it lives. Without a capture, surviving to `max_cycles` = T returns T x rt (-40 on
the paper's scenarios) plus the positive `explore`/`detection` terms, while a crash at step k returns
k x rt + `reward_collision` (-5 for the AUV that touched) plus those terms up to k: about -6 at k = 100, so a
team that cannot capture yet learns to crash. `reward_crash_remaining` = c charges the crash step
c x rt x (T - k) more. Return of a crash at step k minus that of the same trajectory surviving to T without
further reward (the survivor's worst case: `explore` and `detection` are >= 0):

    k rt + c rt (T - k) + rc - T rt  =  (c - 1) rt (T - k) + rc

With rt < 0 and rc <= 0 this is <= 0 for every k in 1..T exactly when c >= 1 (a teammate that did not touch
gets no rc: it needs c >= 1 itself). c = 1 is the smallest such value, so `CRASH_REMAINING = 1.0`: a crash costs
the time it skips plus `reward_collision`, and a larger c would overcharge it. The charge falls at step k,
undiscounted, while the survivor's time costs are discounted (sum over t >= k of gamma^(t-k) rt), so the
discounted comparison is at least as strict for any gamma <= 1.

The horizon. gamma = 0.99 sees about 1 / (1 - gamma) = 100 steps, 1/40 of a 4000-step episode, so a capture
a few hundred steps away is discounted to nothing. `discount(T)`: gamma = 1 - 4 / T (horizon T / 4: 1000 steps,
gamma 0.999, for T = 4000), never below 0.99 (T <= 400: the training scenarios keep their tuned values), and
gae_lambda = 1 - 20 / T within [0.95, 0.98] (0.95 at T = 400, 0.98 from T = 1000).

Rollouts. SB3's PPO warns (and trains on a truncated last minibatch) unless n_steps x n_slots is a multiple of
batch_size: `ppo_n_steps` rounds the steps per slot up to the next such multiple.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

__all__ = ["CRASH_REMAINING", "discount", "ppo_n_steps", "crash_overrides", "warn_crash_trap", "crash_margin",
           "validate_hyper", "HYPER_FLAGS"]

CRASH_REMAINING = 1.0  # the smallest c with (c - 1) rt (T - k) + rc <= 0 for every k (module docstring)
HYPER_FLAGS = {"gamma": "--gamma", "gae_lambda": "--gae-lambda", "n_steps": "--n-steps", "batch_size": "--batch-size"}


def discount(max_cycles: int) -> tuple[float, float]:
    """(gamma, gae_lambda) for episodes of `max_cycles` steps: 1 - 4 / T (at least 0.99) and 1 - 20 / T in
    [0.95, 0.98]."""
    if not isinstance(max_cycles, int) or max_cycles < 1:
        raise ValueError(f"max_cycles must be an integer >= 1, got {max_cycles!r}")
    gamma = max(0.99, 1.0 - 4.0 / max_cycles)
    lam = min(0.98, max(0.95, 1.0 - 20.0 / max_cycles))
    return gamma, lam


def ppo_n_steps(n_slots: int, batch_size: int = 512, samples: int = 4096) -> int:
    """Steps per slot: at least max(64, samples // n_slots), rounded up so n_steps x n_slots is a multiple of
    `batch_size` (no truncated minibatch)."""
    step = batch_size // math.gcd(batch_size, n_slots)
    want = max(64, samples // n_slots)
    return -(-want // step) * step


def crash_margin(cfg: Any, k: int) -> float:
    """Return of a crash at step k (by the AUV that touched) minus that of surviving to max_cycles without
    further reward: (c - 1) rt (T - k) + rc, from `cfg`'s reward fields (<= 0: the crash never pays)."""
    c = cfg.reward_crash_remaining
    return (c - 1.0) * cfg.reward_time * (cfg.max_cycles - k) + cfg.reward_collision


def _trap_possible(cfg: Any) -> bool:
    return cfg.collision == "fail" and cfg.reward_time < 0


def crash_overrides(scenario: str, team: str, cfg: Any, overrides: dict[str, Any] | None) -> dict[str, Any]:
    """The defaults to add to a run's `--set` overrides: `reward_crash_remaining=CRASH_REMAINING` for pursuers on
    a paper scenario (`auv_hunt_env.SCENARIOS`) where a contact ends the episode, unless the user set it."""
    import auv_hunt_env

    if (team != "pursuers" or scenario not in auv_hunt_env.SCENARIOS or "reward_crash_remaining" in (overrides or {})
            or not _trap_possible(cfg)):
        return {}
    return {"reward_crash_remaining": CRASH_REMAINING}


def warn_crash_trap(cfg: Any, team: str, scenario: str) -> bool:
    """`warnings.warn` (and True) when a pursuer run on a paper scenario keeps the crash-early trap:
    collision="fail", reward_time < 0 and reward_crash_remaining < 1."""
    import auv_hunt_env

    if team != "pursuers" or scenario not in auv_hunt_env.SCENARIOS or not _trap_possible(cfg) \
            or cfg.reward_crash_remaining >= CRASH_REMAINING:
        return False
    warnings.warn(
        f"reward_crash_remaining={cfg.reward_crash_remaining} with collision='fail' on {scenario!r} keeps the "
        f"crash-early trap: a collision ending the episode at step k is charged only {cfg.reward_crash_remaining} x "
        f"the time cost of the {cfg.max_cycles} - k steps it skips, so crashing early scores better than surviving "
        f"without a capture (docs/learned_agents.md); the default is reward_crash_remaining={CRASH_REMAINING}",
        UserWarning, stacklevel=3)
    return True


def validate_hyper(hyper: dict[str, Any] | None, algo: str) -> dict[str, Any]:
    """The user's hyperparameters (None values dropped), checked: ValueError naming the flag."""
    out = {k: v for k, v in (hyper or {}).items() if v is not None}
    for k, v in out.items():
        flag = HYPER_FLAGS.get(k, k)
        if k not in HYPER_FLAGS:
            raise ValueError(f"unknown hyperparameter {k!r}; known: {sorted(HYPER_FLAGS)}")
        if k in ("n_steps", "batch_size"):
            if algo == "sac" and k == "n_steps":
                raise ValueError(f"{flag}: not a setting of sac (an off-policy algorithm)")
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{flag} must be an integer >= 1, got {v!r}")
            if algo == "a2c" and k == "batch_size":
                raise ValueError(f"{flag}: not a setting of a2c (it updates on the whole rollout)")
        else:
            if algo == "sac" and k == "gae_lambda":
                raise ValueError(f"{flag}: not a setting of sac (an off-policy algorithm)")
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v <= 1.0:
                raise ValueError(f"{flag} must be a number in (0, 1], got {v!r}")
            out[k] = float(v)
    return out
