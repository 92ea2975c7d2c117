"""Loading a learned team policy without running code from the file (the default).

An SB3 `.zip` keeps cloudpickled objects (policy class, schedules, spaces) in its `data` entry: unpickling
them runs whatever they say. This loader never opens `data`. It rebuilds the network from data that cannot
execute:
  - NAME.json beside the model (written by `train`): the algorithm and team (`train.algo`, `train.team`),
    the config it was trained on (`config`, validated by HuntConfig; it gives the observation and action
    spaces) and the network (`policy`: net_arch, activation_fn; the algorithm's SB3 defaults when absent);
  - the weights: the zip's `policy.pth`, a state dict read with `torch.load(..., weights_only=True)`
    (the same rule as the RLlib loader), loaded into the SB3 policy class with `strict=True`.
The result is the SB3 policy module itself, so `predict` gives the same actions as the full model.
Loading the full SB3 object (`trust_model_code=True`) runs code from the file and is opt-in.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path
from typing import Any, NoReturn

from auv_hunt_env import Circle, HuntConfig, MovingCircle, Polygon

from ..spaces import team_spaces

__all__ = ["ALGO_DEFAULTS", "ACTIVATIONS", "read_meta", "config_from_json", "network_json",
           "load_policy", "MAX_WEIGHTS_BYTES"]

MAX_WEIGHTS_BYTES = 1 << 30
ALGO_DEFAULTS = {  # SB3's MlpPolicy defaults
    "ppo": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": "Tanh"},
    "a2c": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": "Tanh"},
    "sac": {"net_arch": [256, 256], "activation_fn": "ReLU"},
    "recurrent_ppo": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": "Tanh"},  # sb3-contrib
}
LSTM_KEYS = {"lstm_hidden_size": int, "n_lstm_layers": int, "enable_critic_lstm": bool, "shared_lstm": bool}
ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid")
TRUST_HINT = "trust_model_code=True (--trust-model-code) loads the full SB3 object, running code from the file"


def _bad(path: Path, why: str) -> ValueError:
    return ValueError(f"path: {path} is not a well-formed model: {why}")


def read_meta(zip_path: Path, json_path: Path) -> dict:
    """The model's json, checked for the fields the loader needs."""
    if not json_path.is_file():
        return _missing(zip_path, json_path)
    try:
        meta = json.loads(json_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise _bad(json_path, f"not readable json ({e})") from None
    train = meta.get("train") if isinstance(meta, dict) else None
    if not isinstance(train, dict) or not isinstance(meta.get("config"), dict):
        raise _bad(json_path, "needs 'config' and 'train' objects (as written by scripts/train.py)")
    if train.get("algo") not in ALGO_DEFAULTS:
        raise _bad(json_path, f"train.algo must be one of {sorted(ALGO_DEFAULTS)}, got {train.get('algo')!r}")
    if train.get("team", "pursuers") not in ("pursuers", "targets"):
        raise _bad(json_path, f"train.team must be 'pursuers' or 'targets', got {train.get('team')!r}")
    return meta


def _missing(zip_path: Path, json_path: Path) -> NoReturn:
    raise ValueError(f"path: {zip_path} has no {json_path.name} beside it; safe loading rebuilds the network from "
                     f"that json and reads only the weights from the zip ({TRUST_HINT}: only for files you trust)")


def _tuples(v: Any) -> Any:
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def config_from_json(d: dict) -> HuntConfig:
    """A HuntConfig from `identity.config_json` output (validated like any HuntConfig)."""
    fields = dict(d)
    try:
        if fields.get("obstacles") is not None:
            fields["obstacles"] = tuple(Polygon(_tuples(o["vertices"])) if "vertices" in o else Circle(**o)
                                        for o in fields["obstacles"])
        fields["dynamic_obstacles"] = tuple(MovingCircle(**o) for o in fields.get("dynamic_obstacles") or ())
        fields = {k: v if k in ("obstacles", "dynamic_obstacles") else _tuples(v) for k, v in fields.items()}
        return HuntConfig(**fields)
    except (TypeError, KeyError) as e:
        raise ValueError(f"config: {e}") from None


def network_json(policy: Any) -> dict:
    """The `policy` block of a model json for an SB3 policy module (what `load_policy` rebuilds)."""
    arch = getattr(policy, "net_arch", None)
    out = {"net_arch": json.loads(json.dumps(arch)), "activation_fn": policy.activation_fn.__name__}
    extractor = getattr(policy, "features_extractor", None)
    if hasattr(extractor, "json_kwargs"):  # one of features.FEATURE_EXTRACTORS
        out["features_extractor"] = {"name": extractor.json_name, "kwargs": extractor.json_kwargs()}
    if hasattr(policy, "lstm_actor"):  # sb3-contrib RecurrentActorCriticPolicy
        out |= {"lstm_hidden_size": policy.lstm_actor.hidden_size, "n_lstm_layers": policy.lstm_actor.num_layers,
                "enable_critic_lstm": policy.lstm_critic is not None, "shared_lstm": bool(policy.shared_lstm)}
    return out


def _net(meta: dict, algo: str, path: Path) -> dict:
    net = dict(ALGO_DEFAULTS[algo]) | dict(meta.get("policy") or {})
    arch, act = net.get("net_arch"), net.get("activation_fn")

    def layers(x):
        return isinstance(x, list) and all(isinstance(n, int) and not isinstance(n, bool) and 0 < n <= 65536
                                           for n in x)

    if not (layers(arch) or (isinstance(arch, dict) and set(arch) <= {"pi", "vf", "qf"}
                             and all(layers(v) for v in arch.values()))):
        raise _bad(path, f"policy.net_arch must be a list of layer sizes or {{pi, vf}} lists, got {arch!r}")
    if act not in ACTIVATIONS:
        raise _bad(path, f"policy.activation_fn must be one of {list(ACTIVATIONS)}, got {act!r}")
    out = {"net_arch": arch, "activation_fn": act}
    if net.get("features_extractor") is not None:
        out["features_extractor"] = _extractor(net["features_extractor"], path)
    if algo == "recurrent_ppo":  # sb3-contrib's LSTM options: plain ints / bools, checked
        for k, typ in LSTM_KEYS.items():
            if k in net:
                if not _plain(net[k], typ):
                    raise _bad(path, f"policy.{k} must be a {typ.__name__}, got {net[k]!r}")
                out[k] = net[k]
    return out


def _extractor(block: Any, path: Path) -> tuple[type, dict]:
    """(class, kwargs) of a `policy.features_extractor` block: a registered name and plain-number kwargs."""
    from .features import FEATURE_EXTRACTORS

    if not isinstance(block, dict) or set(block) != {"name", "kwargs"} or block["name"] not in FEATURE_EXTRACTORS:
        raise _bad(path, f"policy.features_extractor must be {{name, kwargs}} with name one of "
                         f"{sorted(FEATURE_EXTRACTORS)}, got {block!r}")
    cls, kwargs = FEATURE_EXTRACTORS[block["name"]], block["kwargs"]
    expected = cls.JSON_TYPES
    if not isinstance(kwargs, dict) or set(kwargs) != set(expected):
        raise _bad(path, f"policy.features_extractor.kwargs must have exactly the keys {sorted(expected)}, got "
                         f"{kwargs!r}")
    for k, typ in expected.items():
        if not _plain(kwargs[k], typ):
            raise _bad(path, f"policy.features_extractor.kwargs.{k} must be a {typ.__name__}, got {kwargs[k]!r}")
    return cls, {k: typ(kwargs[k]) for k, typ in expected.items()}


def _plain(v: Any, typ: type) -> bool:
    """`v` is a json value of type `typ`: a bool, a finite number, or an int in [1, 65536] (a size)."""
    if typ is bool:
        return isinstance(v, bool)
    if typ is float:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    return type(v) is int and 0 < v <= 65536


def _weights(zip_path: Path) -> dict:
    import torch

    try:
        with zipfile.ZipFile(zip_path) as z:
            if "policy.pth" not in z.namelist():
                raise _bad(zip_path, "no policy.pth in the zip (not a Stable-Baselines3 model)")
            if z.getinfo("policy.pth").file_size > MAX_WEIGHTS_BYTES:
                raise _bad(zip_path, "policy.pth is larger than 1 GiB")
            raw = z.read("policy.pth")
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise _bad(zip_path, f"not a readable zip ({e})") from None
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - the unpickler's refusals come in several types
        raise _bad(zip_path, f"policy.pth is not a plain state dict of tensors ({type(e).__name__}: "
                             f"{str(e).splitlines()[0] if str(e) else ''})") from None
    if not isinstance(state, dict) or not all(isinstance(k, str) and isinstance(v, torch.Tensor)
                                              for k, v in state.items()):
        raise _bad(zip_path, "policy.pth is not a state dict of tensors")
    return state


def load_policy(zip_path: Path, json_path: Path, algo: str | None = None) -> tuple[Any, dict]:
    """(SB3 policy module in eval mode with the zip's weights, the model's json); nothing is unpickled."""
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    zip_path, json_path = Path(zip_path), Path(json_path)
    if not zip_path.is_file():
        raise ValueError(f"path: no model file {zip_path}")
    meta = read_meta(zip_path, json_path)
    trained = meta["train"]["algo"]
    if algo is not None and algo != trained:
        raise ValueError(f"path: {zip_path} is an {trained} model (train.algo in {json_path.name}), not {algo}")
    try:
        cfg = config_from_json(meta["config"])
    except ValueError as e:
        raise _bad(json_path, str(e)) from None
    net = _net(meta, trained, json_path)
    obs_space, act_space = team_spaces(cfg, meta["train"].get("team", "pursuers"))
    cls = SACPolicy if trained == "sac" else ActorCriticPolicy
    extra = {k: net[k] for k in LSTM_KEYS if k in net}
    if "features_extractor" in net:
        extra["features_extractor_class"], extra["features_extractor_kwargs"] = net["features_extractor"]
    if trained == "recurrent_ppo":
        from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy as cls
    policy = cls(obs_space, act_space, lambda _: 0.0, net_arch=net["net_arch"],
                 activation_fn=getattr(torch.nn, net["activation_fn"]), **extra)
    state = _weights(zip_path)
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as e:
        raise _bad(zip_path, f"its weights do not fit the {trained} network of {json_path.name} "
                             f"({str(e).splitlines()[0]})") from None
    policy.set_training_mode(False)
    return policy, meta
