"""Continuing an SB3 checkpoint: weights only by default, the full SB3 object only when trusted.

`load(raw, zip_path, fresh, trust_model_code, ...)` turns the checkpoint's bytes (read once and checked by
`checkpoint.check_resume`) into a model to train on: by default `fresh()` (a new model with this run's
settings) gets the zip's tensors, `policy.pth`, the optimizers' `*.pth` and `pytorch_variables.pth`, read with
`torch.load(..., weights_only=True)`, and its plain counters (timesteps, updates) from the json of `data`,
whose pickled (`:serialized:`) entries are never decoded; with `trust_model_code` SB3's own `load` unpickles
them (runs code from the file). `transfer(old, new)` moves one model's state into another in memory (a new
stage's env) without writing or reading any file.
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import weights

__all__ = ["COUNTERS", "load", "load_weights", "transfer"]

COUNTERS = ("num_timesteps", "_n_updates", "_episode_num")  # plain ints of `data` a resumed run continues


def load(raw: bytes, zip_path: Path, fresh: Callable[[], Any], trust_model_code: bool = False, cls: type = None,
         env: Any = None, **kwargs: Any) -> Any:
    """The model to continue training (see the module doc); `cls`, `env`, `kwargs` are for SB3's full `load`."""
    if trust_model_code:
        try:
            return cls.load(io.BytesIO(raw), env=env, device="cpu", **kwargs)
        except Exception as e:  # noqa: BLE001 - SB3 fails on damaged files in many ways
            raise ValueError(f"--resume: {zip_path} is not a loadable {cls.__name__} checkpoint "
                             f"({type(e).__name__}: {e})") from None
    model = fresh()
    load_weights(model, raw, zip_path)
    return model


def load_weights(model: Any, raw: bytes, zip_path: Path) -> None:
    """Put the tensors and counters of the checkpoint `raw` into `model` (same algorithm and network)."""
    from stable_baselines3.common.save_util import recursive_setattr

    names, variables = model._get_torch_save_params()
    params = {n: weights.torch_load(weights.entry(raw, zip_path, f"{n}.pth"), f"{zip_path}: {n}.pth") for n in names}
    try:
        model.set_parameters(params, exact_match=True, device=model.device)
    except (ValueError, RuntimeError, KeyError, TypeError) as e:
        raise ValueError(f"--resume: {zip_path}: its weights do not fit this run's {type(model).__name__} network "
                         f"({str(e).strip().splitlines()[0][:200] if str(e).strip() else type(e).__name__})") from None
    if variables:
        tensors = weights.state_dict(weights.entry(raw, zip_path, "pytorch_variables.pth"),
                                     f"{zip_path}: pytorch_variables.pth")
        for n in variables:
            if n in tensors:
                recursive_setattr(model, f"{n}.data", tensors[n].data)
    try:
        data = json.loads(weights.entry(raw, zip_path, "data"))
    except (UnicodeDecodeError, ValueError) as e:
        if str(e).startswith("path: "):
            raise
        raise ValueError(f"--resume: {zip_path}: its data entry is not json ({e})") from None
    for k in COUNTERS:
        v = data.get(k) if isinstance(data, dict) else None
        if type(v) is int and v >= 0:
            setattr(model, k, v)


def transfer(old: Any, new: Any) -> Any:
    """`new` (a fresh model of the same kind) with the weights, optimizer state and counters of `old`."""
    from stable_baselines3.common.save_util import recursive_getattr

    new.set_parameters(old.get_parameters(), exact_match=True, device=new.device)
    for n in new._get_torch_save_params()[1]:
        recursive_getattr(new, n).data.copy_(recursive_getattr(old, n).data)
    for k in COUNTERS:
        setattr(new, k, getattr(old, k))
    return new
