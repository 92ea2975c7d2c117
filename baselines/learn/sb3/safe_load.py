"""Loading a learned team policy without running code from the file (the default).

An SB3 `.zip` keeps cloudpickled objects (policy class, schedules, spaces) in its `data` entry: unpickling
them runs whatever they say. This loader never opens `data`. It rebuilds the network from data that cannot
execute:
  - NAME.json beside the model (written by `train`): the algorithm and team (`train.algo`, `train.team`),
    the config it was trained on (`config`, validated by HuntConfig; it gives the observation and action
    spaces) and the network (`policy`: net_arch, activation_fn; the algorithm's SB3 defaults when absent);
  - the weights: the zip's `policy.pth`, a state dict read with `torch.load(..., weights_only=True)`
    (the same rule as the RLlib loader), loaded into the SB3 policy class with `strict=True`.
Both files are read once (`modelfile.read`: capped, and checked against a `pin` of their sha256 when one is
given); the network the json asks for is checked against the size of the weights before it is built
(`weights.check_size`), so a json cannot make the loader allocate what the file does not hold.
The result is the SB3 policy module itself, so `predict` gives the same actions as the full model.
Loading the full SB3 object (`trust_model_code=True`) runs code from the file and is opt-in.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, NoReturn

from auv_hunt_env import Circle, HuntConfig, MovingCircle, Polygon

from .. import modelfile
from ..spaces import team_spaces
from . import weights
from .weights import MAX_WEIGHTS_BYTES

__all__ = ["ALGO_DEFAULTS", "ACTIVATIONS", "read_meta", "config_from_json", "network_json", "load_policy",
           "MAX_WEIGHTS_BYTES", "MAX_LAYERS"]

MAX_LAYERS = 64  # hidden layers of one net_arch list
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


def read_meta(zip_path: Path, json_path: Path, raw: bytes | None = None) -> dict:
    """The model's json (its bytes `raw`, else read from `json_path`), checked for the fields the loader needs."""
    if raw is None and not json_path.is_file():
        return _missing(zip_path, json_path)
    try:
        meta = json.loads(modelfile.read(json_path, limit=modelfile.MAX_JSON_BYTES) if raw is None else raw)
    except (UnicodeDecodeError, ValueError) as e:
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
        return isinstance(x, list) and len(x) <= MAX_LAYERS and all(
            isinstance(n, int) and not isinstance(n, bool) and 0 < n <= 65536 for n in x)

    if not (layers(arch) or (isinstance(arch, dict) and set(arch) <= {"pi", "vf", "qf"}
                             and all(layers(v) for v in arch.values()))):
        raise _bad(path, f"policy.net_arch must be a list of at most {MAX_LAYERS} layer sizes in [1, 65536] or "
                         f"{{pi, vf}} such lists, got {_short(arch)}")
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


def _short(v: Any, n: int = 120) -> str:
    text = repr(v)
    return text if len(text) <= n else text[:n] + "..."


def _features(net: dict, obs_space: Any, json_path: Path) -> int:
    """The number of features the MLP gets: the observation's size, or what the json's extractor makes of it."""
    if "features_extractor" not in net:
        return math.prod(obs_space.shape)
    cls, kwargs = net["features_extractor"]
    try:
        return int(cls(obs_space, **kwargs).features_dim)
    except (ValueError, TypeError, RuntimeError) as e:
        raise _bad(json_path, f"policy.features_extractor does not fit the model's observations ({e})") from None


def _build(cls: type, obs_space: Any, act_space: Any, net: dict, json_path: Path) -> Any:
    import torch

    extra = {k: net[k] for k in LSTM_KEYS if k in net}
    if "features_extractor" in net:
        extra["features_extractor_class"], extra["features_extractor_kwargs"] = net["features_extractor"]
    try:
        return cls(obs_space, act_space, lambda _: 0.0, net_arch=net["net_arch"],
                   activation_fn=getattr(torch.nn, net["activation_fn"]), **extra)
    except (ValueError, TypeError, RuntimeError, AssertionError) as e:
        raise _bad(json_path, f"cannot build the network of its policy block ({type(e).__name__}: "
                              f"{str(e).splitlines()[0][:200] if str(e) else ''})") from None


def load_policy(zip_path: Path, json_path: Path, algo: str | None = None,
                pin: dict | None = None) -> tuple[Any, dict]:
    """(SB3 policy module in eval mode with the zip's weights, the model's json); nothing is unpickled. With a
    `pin` ({"model": sha256, "json": sha256}), the bytes read must be the ones hashed (see `modelfile`)."""
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    zip_path, json_path = Path(zip_path), Path(json_path)
    if not zip_path.is_file():
        raise ValueError(f"path: no model file {zip_path}")
    if not json_path.is_file() and (pin is None or pin.get("json") is None):
        _missing(zip_path, json_path)
    raw_zip = modelfile.read(zip_path, pin, "model")
    meta = read_meta(zip_path, json_path, modelfile.read(json_path, pin, "json", modelfile.MAX_JSON_BYTES))
    trained = meta["train"]["algo"]
    if algo is not None and algo != trained:
        raise ValueError(f"path: {zip_path} is an {trained} model (train.algo in {json_path.name}), not {algo}")
    try:
        cfg = config_from_json(meta["config"])
    except ValueError as e:
        raise _bad(json_path, str(e)) from None
    net = _net(meta, trained, json_path)
    obs_space, act_space = team_spaces(cfg, meta["train"].get("team", "pursuers"))
    pth = weights.entry(raw_zip, zip_path)
    state = weights.state_dict(pth, f"{zip_path}: policy.pth")  # read, not trusted: at most the file's size
    needed = weights.min_parameters(trained, net, _features(net, obs_space, json_path), weights.action_dims(act_space))
    weights.check_size(needed, len(pth), json_path, zip_path)
    cls = SACPolicy if trained == "sac" else ActorCriticPolicy
    if trained == "recurrent_ppo":
        from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy as cls
    policy = _build(cls, obs_space, act_space, net, json_path)
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as e:
        raise _bad(zip_path, f"its weights do not fit the {trained} network of {json_path.name} "
                             f"({str(e).splitlines()[0]})") from None
    policy.set_training_mode(False)
    return policy, meta
