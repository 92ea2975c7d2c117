"""The one episode loop: the benchmark, SB3 evaluation, the soak test, figures and the README use it.

    import auv_hunt_env, baselines
    env = auv_hunt_env.parallel_env("one_target")
    stats = baselines.run_episode(env, baselines.make("ipf", config=env.config), seed=0)

After every step the observations are trimmed to `env.agents`: an AUV that broke down this step (or a
target just caught) still has an observation in `env.step`'s output but has left the episode, so the
policies never see it again. This matters for decisions, not only for the env: a policy may act on every
observation it gets (PSO and `random` draw random numbers per AUV, so an extra AUV shifts their streams).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["Rollout", "rollout", "run_episode"]

StepHook = Callable[[Any, list, tuple], None]  # (env, agents before the step, env.step's 5-tuple)
ResetHook = Callable[[Any], None]  # (env) right after the reset, before the first step


@dataclass
class Rollout:
    """One finished (or cut) episode: the env's stats and where the time went."""

    stats: dict  # env.episode_stats()
    steps: int  # control steps taken here
    act_s: float  # wall time inside the policies' act()
    env_s: float  # wall time inside env.step()


def rollout(env: Any, policy: Any, seed: int | None = None, *, targets: Any = None, max_steps: int | None = None,
            on_step: StepHook | None = None, on_reset: ResetHook | None = None) -> Rollout:
    """Play one episode of `policy` on `env` from `env.reset(seed=seed)`; `policy.reset(seed)` first.

    With `targets` (a team policy for the targets, when `learners="all"`), `policy` sees the AUVs'
    observations and `targets` (reset with `seed + 1`) the targets'. `max_steps` cuts the episode;
    `on_step(env, agents_before, step_output)` runs after every step, `on_reset(env)` once before the first.
    """
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    if targets is not None:
        targets.reset(seed=None if seed is None else seed + 1)
    if on_reset is not None:
        on_reset(env)
    clock = time.perf_counter
    t_act = t_env = 0.0
    steps = 0
    while env.agents and (max_steps is None or steps < max_steps):
        t0 = clock()
        if targets is None:
            actions = policy.act(obs)
        else:
            actions = policy.act({a: o for a, o in obs.items() if a.startswith("auv_")})
            actions.update(targets.act({a: o for a, o in obs.items() if a.startswith("target_")}))
        t1 = clock()
        before = env.agents
        out = env.step(actions)
        t2 = clock()
        t_act += t1 - t0
        t_env += t2 - t1
        steps += 1
        obs = out[0]
        if len(obs) != len(env.agents):  # drop agents that are done (see the module docstring)
            obs = {a: obs[a] for a in env.agents}
        if on_step is not None:
            on_step(env, before, out)
    return Rollout(stats=env.episode_stats(), steps=steps, act_s=t_act, env_s=t_env)


def run_episode(env: Any, policy: Any, seed: int | None = None, max_steps: int | None = None) -> dict:
    """One episode of `policy` on `env`; returns `env.episode_stats()`."""
    return rollout(env, policy, seed, max_steps=max_steps).stats
