"""Team policies for auv-hunt-env: the paper's scripted controllers and a registry.

    import baselines
    policy = baselines.make("ipf", config=env.config)   # "ipf", "ipf_current", "pf", "pf_greedy", "pso", ...
    obs, _ = env.reset(seed=0); policy.reset(seed=0)
    while env.agents:
        acts = policy.act(obs)
        obs, *_ = env.step({a: acts[a] for a in env.agents})

`baselines.register(name, factory)` adds a policy; `factory(config, **params)`.
The scripted policies live in `baselines.scripted`, the SB3 ones in `baselines.sb3`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from auv_hunt_env import HuntConfig, make_scenario

from .protocol import TeamPolicy
from .rollout import Rollout, rollout, run_episode

__all__ = ["make", "register", "REGISTRY", "TeamPolicy", "Rollout", "rollout", "run_episode"]


def _ipf(config, **params):
    from .scripted.distributed import Decentralised
    from .scripted.ipf import IPF

    return Decentralised(IPF, config, **params)


def _ipf_current(config, **params):
    return _ipf(config, **{"current_compensation": True, "current_search": True, **params})


def _pf(config, **params):
    from .scripted.distributed import Decentralised
    from .scripted.pf import PF

    return Decentralised(PF, config, **params)


def _pf_greedy(config, **params):
    from .scripted.distributed import Decentralised
    from .scripted.pf_greedy import PFGreedy

    return Decentralised(PFGreedy, config, **params)


def _pso(config, **params):
    from .scripted.distributed import Decentralised
    from .scripted.pso import PSO

    return Decentralised(PSO, config, **params)


def _random(config, **params):
    from .scripted.random_policy import RandomPolicy

    return RandomPolicy(config, **params)


def _chase(config, **params):
    from .scripted.chase import ChasePolicy

    return ChasePolicy(config, **params)


def _learned(algo: str | None) -> Callable[..., Any]:
    """A Stable-Baselines3 model as a team policy: `make("ppo", config, path="models/X.zip")`
    (imports SB3 and torch only when used)."""

    def factory(config, **params):
        from .sb3 import _factory

        return _factory(algo)(config, **params)

    return factory


REGISTRY: dict[str, Callable[..., Any]] = {
    "ipf": _ipf, "ipf_current": _ipf_current, "pf": _pf, "pf_greedy": _pf_greedy, "pso": _pso,
    "random": _random, "chase": _chase,
    "sb3": _learned(None), "ppo": _learned("ppo"), "sac": _learned("sac"), "a2c": _learned("a2c"),
    "rllib": lambda config, **params: importlib.import_module("baselines.rllib_policy").RLlibPolicy(config, **params),
    "recurrent_ppo": _learned("recurrent_ppo"),
}


def register(name: str, factory: Callable[..., Any]) -> None:
    """Add (or replace) policy `name`, built as `factory(config, **params)`."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    if not callable(factory):
        raise ValueError(f"factory must be callable, got {factory!r}")
    REGISTRY[name] = factory


def make(name: str, config: HuntConfig | str | None = None, **params: Any) -> TeamPolicy:
    """Team policy `name` for `config` (a `HuntConfig`, a scenario name, or None for the defaults);
    `params` are the policy's parameters (unknown or out-of-range ones raise `ValueError`)."""
    if name not in REGISTRY:
        raise ValueError(f"name must be one of {sorted(REGISTRY)}, got {name!r}")
    if config is None:
        config = HuntConfig()
    elif isinstance(config, str):
        config = make_scenario(config)
    elif not isinstance(config, HuntConfig):
        raise ValueError(f"config must be a HuntConfig, a scenario name or None, got {type(config).__name__}")
    return REGISTRY[name](config, **params)
