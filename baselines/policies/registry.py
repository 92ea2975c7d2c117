"""The policy registry: name -> factory, as `"module:attr"` strings resolved when `make` builds one.

    import baselines
    policy = baselines.make("ipf", config=env.config)   # "ipf", "ipf_current", "pf", "pf_greedy", "pso", ...

`register(name, factory)` adds a policy; `factory(config, **params)` builds it, and may be given as the callable
or as its `"module:attr"` path (imported only when `make` first builds that policy). The entries are strings, so
importing the registry imports no controller, SB3, torch or Ray code: the scripted factories are in
`baselines.policies.scripted.factories`, the learned ones in `baselines.learn`.

A factory of model files (`path=...`) may say which two files it reads, `MODEL_FILES[name]`: a
`"module:attr"` function `path -> (model file, json file)` (`register(..., model_files=...)`). The benchmark
then hashes them once and passes `pin={"model": sha256, "json": sha256}`, which the factory must honour
(`baselines.learn.modelfile.read`), so the bytes loaded are the bytes hashed.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from auv_hunt_env import HuntConfig, make_scenario

from .protocol import TeamPolicy

__all__ = ["make", "register", "resolve", "model_files", "REGISTRY", "MODEL_FILES"]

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
MODEL_FILES: dict[str, str | Callable[..., Any]] = {  # name -> the files its factory reads (see the module doc)
    **dict.fromkeys(("sb3", "ppo", "sac", "a2c", "recurrent_ppo"), "baselines.learn.modelfile:model_paths"),
    "rllib": "baselines.learn.rllib.policy:policy_files",
}


def _check_path(name: str, path: str) -> None:
    module, sep, attr = path.partition(":")
    if not (sep and module and attr and all(p.isidentifier() for p in (*module.split("."), *attr.split(".")))):
        raise ValueError(f"factory of {name!r} must be a callable or a 'module:attr' path, got {path!r}")


def register(name: str, factory: str | Factory, model_files: str | Factory | None = None) -> None:
    """Add (or replace) policy `name`, built as `factory(config, **params)`; `factory` is the callable or its
    `"module:attr"` path (imported when `make` first builds `name`); `model_files`: which files it reads for
    `path=...` (then it takes `pin=`, see the module doc)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    for what, f in (("factory", factory), ("model_files", model_files)):
        if isinstance(f, str):
            _check_path(name, f)
        elif not callable(f) and (f is not None or what == "factory"):
            raise ValueError(f"{what} must be callable or a 'module:attr' path, got {f!r}")
    REGISTRY[name] = factory
    MODEL_FILES.pop(name, None)
    if model_files is not None:
        MODEL_FILES[name] = model_files


def resolve(name: str) -> Factory:
    """The factory of policy `name` (its module imported now if the entry is a `"module:attr"` path)."""
    if name not in REGISTRY:
        raise ValueError(f"name must be one of {sorted(REGISTRY)}, got {name!r}")
    return _load(REGISTRY[name])


def model_files(name: str) -> Factory | None:
    """`path -> (model file, json file)` of the learned policy `name`, or None (it does not say: not pinned)."""
    entry = MODEL_FILES.get(name)
    return None if entry is None else _load(entry)


def _load(entry: str | Factory) -> Factory:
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
