"""The tensors of an SB3 zip, read without running code or building anything first.

`entry(raw, zip_path, name)` is one entry's bytes of the zip (a truncated or foreign file is named as such);
`torch_load(raw, what)` is `torch.load(..., weights_only=True)`, telling a damaged archive from one that holds
objects other than tensors and plain containers; `state_dict` the same for a dict of tensors only.
`min_parameters` is the least number of parameters the network a json asks for must have, so `check_size`
refuses a network the weights cannot fill before a single tensor of it is allocated (the bound is tied to the
size of the file: 4 bytes a float32 parameter).
"""

from __future__ import annotations

import io
import math
import pickle
import zipfile
import zlib
from pathlib import Path
from typing import Any

from ..modelfile import zip_damage

__all__ = ["MAX_WEIGHTS_BYTES", "entry", "state_dict", "torch_load", "min_parameters", "check_size",
           "action_dims"]

MAX_WEIGHTS_BYTES = 1 << 30


def _bad(path: Path, why: str) -> ValueError:
    return ValueError(f"path: {path} is not a well-formed model: {why}")


def entry(raw: bytes, zip_path: Path, name: str = "policy.pth") -> bytes:
    """The bytes of entry `name` of the zip `raw` (read from `zip_path`)."""
    damage = zip_damage(raw)
    if damage:
        raise _bad(zip_path, f"not a readable zip: {damage}")
    try:
        z = zipfile.ZipFile(io.BytesIO(raw))
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as e:
        raise _bad(zip_path, f"not a readable zip ({e})") from None
    with z:
        if name not in z.namelist():
            raise _bad(zip_path, f"no {name} in the zip (not a Stable-Baselines3 model)")
        if z.getinfo(name).file_size > MAX_WEIGHTS_BYTES:
            raise _bad(zip_path, f"{name} is larger than {MAX_WEIGHTS_BYTES >> 20} MiB")
        try:
            return z.read(name)
        except (zipfile.BadZipFile, OSError, EOFError, ValueError, zlib.error) as e:
            raise _bad(zip_path, f"its entry {name} is damaged ({e})") from None


def state_dict(raw: bytes, what: str) -> dict:
    """The state dict of tensors in `raw` (a torch archive, `what` names it); nothing but tensors is unpickled."""
    import torch

    state = torch_load(raw, what)
    if not isinstance(state, dict) or not all(isinstance(k, str) and isinstance(v, torch.Tensor)
                                              for k, v in state.items()):
        raise ValueError(f"path: {what} is not a plain state dict of tensors")
    return state


def torch_load(raw: bytes, what: str) -> Any:
    """`torch.load(raw, weights_only=True)`: tensors and plain containers (an optimizer's state dict too)."""
    import torch

    damage = zip_damage(raw) if raw[:4] == b"PK\x03\x04" else None  # torch's zip format (not the legacy one)
    if damage:
        raise ValueError(f"path: {what} is damaged: {damage.replace('zip directory', 'torch archive directory')}")
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:  # the weights-only unpickler's refusal: objects other than tensors
        raise ValueError(f"path: {what} is not a plain state dict of tensors (refused to unpickle: "
                         f"{_first(e)})") from None
    except Exception as e:  # noqa: BLE001 - a damaged archive fails in many ways (RuntimeError, ValueError, ...)
        raise ValueError(f"path: {what} is damaged: not a readable torch archive ({type(e).__name__}: "
                         f"{_first(e)})") from None
    return state


def _first(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0][:200] if text else type(e).__name__


def _chain(d: int, sizes: list[int]) -> int:
    """Weights of the linear layers d -> sizes[0] -> sizes[1] ... (biases not counted)."""
    total = 0
    for h in sizes:
        total, d = total + d * h, h
    return total


def min_parameters(algo: str, net: dict, features: int, actions: int) -> int:
    """The fewest parameters the `net` block (see `safe_load`) can have for `algo` on `features` inputs and
    `actions` action dimensions: the hidden layers' weights (and the LSTMs'), without biases or heads."""
    arch = net["net_arch"]
    pi, vf, qf = (arch, arch, arch) if isinstance(arch, list) else (arch.get(k, []) for k in ("pi", "vf", "qf"))
    if algo == "sac":  # the actor and two critics (their target copies come on top)
        return _chain(features, pi) + 2 * _chain(features + actions, qf)
    total, d = 0, features
    if algo == "recurrent_ppo":
        h, n = net.get("lstm_hidden_size", 256), net.get("n_lstm_layers", 1)
        lstm = 4 * h * (d + h) + (n - 1) * 8 * h * h
        total, d = lstm * (2 if net.get("enable_critic_lstm", True) and not net.get("shared_lstm") else 1), h
    return total + _chain(d, pi) + _chain(d, vf)


def check_size(needed: int, weights_bytes: int, json_path: Path, zip_path: Path) -> None:
    """`ValueError` when `needed` float32 parameters cannot be in `weights_bytes` of policy.pth."""
    if 4 * needed > weights_bytes:
        raise _bad(json_path, f"its policy block asks for a network of at least {needed:,} parameters "
                              f"({4 * needed / 1e6:,.1f} MB of float32), but policy.pth in {zip_path.name} is "
                              f"{weights_bytes:,} bytes: the weights cannot fill it (refused before building it)")


def action_dims(space: Any) -> int:
    """The action dimensions of `space` (a Box's size, else 1)."""
    shape = getattr(space, "shape", None) or (1,)
    return math.prod(shape)
