"""The policy registry: name -> factory, as `"module:attr"` strings resolved when `make` builds one.

    import baselines
    policy = baselines.make("ipf", config=env.config)   # "ipf", "ipf_current", "pf", "pf_greedy", "pso", ...

`register(name, factory)` adds a policy; `factory(config, **params)` builds it, and may be given as the callable
or as its `"module:attr"` path (imported only when `make` first builds that policy). The entries are strings, so
importing the registry imports no controller, SB3, torch or Ray code: the scripted factories are in
`baselines.policies.scripted.factories`, the learned ones in `baselines.learn`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from auv_hunt_env import HuntConfig, make_scenario

from .protocol import TeamPolicy

__all__ = ["make", "register", "resolve", "REGISTRY"]

_SCRIPTED = "baselines.policies.scripted.factories"
_SB3 = "baselines.learn.sb3"

Factory = Callable[..., Any]

REGISTRY: dict[str, str | Factory] = {
    "ipf": f"{_SCRIPTED}:ipf", "ipf_current": f"{_SCRIPTED}:ipf_current", "pf": f"{_SCRIPTED}:pf",
    "pf_greedy": f"{_SCRIPTED}:pf_greedy", "pso": f"{_SCRIPTED}:pso", "random": f"{_SCRIPTED}:random",
    "chase": f"{_SCRIPTED}:chase",
    "sb3": f"{_SB3}:sb3", "ppo": f"{_SB3}:ppo", "sac": f"{_SB3}:sac", "a2c": f"{_SB3}:a2c",
    "rllib": "baselines.learn.rllib.policy:RLlibPolicy",
    "recurrent_ppo": f"{_SB3}:recurrent_ppo",
}


def _check_path(name: str, path: str) -> None:
    module, sep, attr = path.partition(":")
    if not (sep and module and attr and all(p.isidentifier() for p in (*module.split("."), *attr.split(".")))):
        raise ValueError(f"factory of {name!r} must be a callable or a 'module:attr' path, got {path!r}")


def register(name: str, factory: str | Factory) -> None:
    """Add (or replace) policy `name`, built as `factory(config, **params)`; `factory` is the callable or its
    `"module:attr"` path (imported when `make` first builds `name`)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    if isinstance(factory, str):
        _check_path(name, factory)
    elif not callable(factory):
        raise ValueError(f"factory must be callable or a 'module:attr' path, got {factory!r}")
    REGISTRY[name] = factory


def resolve(name: str) -> Factory:
    """The factory of policy `name` (its module imported now if the entry is a `"module:attr"` path)."""
    if name not in REGISTRY:
        raise ValueError(f"name must be one of {sorted(REGISTRY)}, got {name!r}")
    entry = REGISTRY[name]
    if not isinstance(entry, str):
        return entry
    module, _, attr = entry.partition(":")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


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
    return resolve(name)(config, **params)
