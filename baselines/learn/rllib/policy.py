"""The exported RLlib policy format and `RLlibPolicy`, the team policy that acts with it (torch only, no Ray).

`RLlibPolicy(config, path="runs/x")`, also `baselines.make("rllib", config, path="runs/x")` and
`scripts/benchmark.py --policies ipf,rllib:runs/x`; `baselines.learn.rllib.training.export_policy` writes the files.

Exported format (`FORMAT`): `policy.pt` is a plain torch state_dict (tensors only, loaded with
`torch.load(..., weights_only=True)`, nothing is unpickled) of the actor path (encoder + pi head) as one
`torch.nn.Sequential`; `policy.json` holds that Sequential's layers, how to read its output (diagonal Gaussian:
the first `action_dim` outputs are the mean; categorical: logits), the observation and action spaces, the
HuntConfig and the training arguments.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env
from auv_hunt_env import HuntConfig

from ..modelfile import MAX_JSON_BYTES, read
from ..spaces import team_spaces

__all__ = ["FORMAT", "ACTIVATIONS", "space_to_json", "build_mlp", "policy_files",
           "RLlibPolicy"]

FORMAT = "auv-hunt-env/rllib-policy-v1"
MAX_LAYERS = 256  # modules of the exported Sequential (linear, layer norm, activation)
ACTIVATIONS = {  # torch.nn class -> layer type
    "Tanh": "tanh", "ReLU": "relu", "SiLU": "silu", "ELU": "elu", "Sigmoid": "sigmoid",
    "Identity": "identity"}


# --- the format -------------------------------------------------------------------------------------


def space_to_json(space) -> dict[str, Any]:
    """A gymnasium Box or Discrete as plain json (shape, dtype, bounds / n)."""
    from gymnasium import spaces

    if isinstance(space, spaces.Box):
        return {"type": "Box", "shape": list(space.shape), "dtype": str(space.dtype),
                "low": np.asarray(space.low, float).ravel().tolist(),
                "high": np.asarray(space.high, float).ravel().tolist()}
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    raise ValueError(f"space: only Box and Discrete spaces are exported, got {space!r}")


def build_mlp(layers: list[dict[str, Any]]):
    """The plain-torch `nn.Sequential` of an exported layer list."""
    import torch.nn as nn

    mods = []
    for i, spec in enumerate(layers):
        kind = spec.get("type")
        if kind == "linear":
            mods.append(nn.Linear(int(spec["in"]), int(spec["out"])))
        elif kind == "layer_norm":
            mods.append(nn.LayerNorm(int(spec["dim"]), eps=float(spec["eps"])))
        elif kind in ACTIVATIONS.values():
            inv = {v: k for k, v in ACTIVATIONS.items()}
            mods.append(getattr(nn, inv[kind])())
        else:
            raise ValueError(f"layers[{i}]: unknown layer type {kind!r}")
    return nn.Sequential(*mods)


def policy_files(path: str | Path) -> tuple[Path, Path]:
    """(policy.pt, policy.json) for a run directory, `DIR/policy`, `DIR/policy.pt` or `DIR/policy.json` (`~`
    expanded)."""
    p = Path(path).expanduser()
    if p.is_dir():
        p = p / "policy"
    elif p.suffix in (".pt", ".json"):
        p = p.with_suffix("")
    return p.with_name(p.name + ".pt"), p.with_name(p.name + ".json")


# --- the team policy ------------------------------------------------------------------------------------


class RLlibPolicy:
    """An exported RLlib policy as a team policy (torch only): `act({name: obs}) -> {name: action}`.

    `RLlibPolicy(config, path="runs/x")`: `config` (HuntConfig or scenario name) is the env it will drive;
    its pursuer observation and action spaces must equal the ones the policy was trained with, or
    `ValueError` names the file and the difference. `deterministic=True` (default) acts with the mean
    (Gaussian, clipped to [-1, 1]) or the most likely action (categorical); `False` samples, seeded by
    `reset(seed)`.
    """

    def __init__(self, config: HuntConfig | str | None = None, path: str | Path | None = None,
                 deterministic: bool = True, pin: dict | None = None):
        if path is None:
            raise ValueError("path: rllib policy needs path='DIR' (a scripts/train_rllib.py --out directory)")
        if not isinstance(deterministic, bool):
            raise ValueError(f"deterministic must be True or False, got {deterministic!r}")
        if config is None:
            config = HuntConfig()
        elif isinstance(config, str):
            config = auv_hunt_env.make_scenario(config)
        elif not isinstance(config, HuntConfig):
            raise ValueError(f"config must be a HuntConfig, a scenario name or None, got {type(config).__name__}")
        pt_path, json_path = policy_files(path)
        for p in (json_path, pt_path):
            if not p.is_file():
                raise ValueError(f"path: {str(path)!r} is no exported RLlib policy: {p} is missing "
                                 f"(scripts/train_rllib.py --out DIR writes DIR/policy.json and DIR/policy.pt)")
        meta = _read_meta(json_path, read(json_path, pin, "json", MAX_JSON_BYTES))
        obs_space, act_space = team_spaces(config)
        for key, want in (("observation_space", space_to_json(obs_space)), ("action_space", space_to_json(act_space))):
            if meta.get(key) != want:
                raise ValueError(f"path: {json_path} does not fit config {config.scenario!r}: its {key} is "
                                 f"{_describe(meta.get(key))}, the config's is {_describe(want)} (trained on "
                                 f"{(meta.get('config') or {}).get('scenario')!r})")
        self.output = _output(meta, json_path, act_space)
        net = _load_net(meta["layers"], read(pt_path, pin, "model"), pt_path, json_path)
        self.config, self.meta, self.net, self.deterministic = config, meta, net, deterministic
        self.path = json_path.parent
        self.obs_shape = tuple(obs_space.shape)
        self.rng = np.random.default_rng()

    def reset(self, seed: int | None = None) -> None:
        """Stateless network; seeds the sampling when `deterministic=False`."""
        self.rng = np.random.default_rng(seed)

    def act(self, observations: dict) -> dict:
        import torch

        if not observations:
            return {}
        names = list(observations)
        batch = np.stack([np.asarray(observations[n], np.float32) for n in names])
        if batch.shape[1:] != self.obs_shape:
            raise ValueError(f"observations: policy expects shape {self.obs_shape} per agent, got {batch.shape[1:]}")
        with torch.no_grad():
            out = self.net(torch.from_numpy(batch)).numpy().astype(np.float64)
        if self.output["distribution"] == "categorical":
            if self.deterministic:
                acts = out.argmax(axis=1)
            else:
                p = np.exp(out - out.max(axis=1, keepdims=True))
                p /= p.sum(axis=1, keepdims=True)
                acts = np.array([self.rng.choice(len(row), p=row) for row in p])
            return {n: int(acts[i]) for i, n in enumerate(names)}
        k = self.output["action_dim"]
        mean = out[:, :k]
        if not self.deterministic:
            std = np.exp(out[:, k:2 * k]) if self.output.get("log_std") else np.ones_like(mean)
            mean = mean + std * self.rng.standard_normal(mean.shape)
        acts = np.clip(mean, -1.0, 1.0).astype(np.float32)
        return {n: acts[i] for i, n in enumerate(names)}


def _describe(space: Any) -> str:
    if not isinstance(space, dict):
        return repr(space)
    if space.get("type") == "Box":
        low, high = space.get("low") or [0.0], space.get("high") or [0.0]
        return (f"Box(shape={tuple(space.get('shape', ()))}, dtype={space.get('dtype')}, "
                f"bounds {min(low)}..{max(high)}, {len(low)} lows sum {sum(low):g}, highs sum {sum(high):g})")
    if space.get("type") == "Discrete":
        return f"Discrete({space.get('n')})"
    return repr(space)


def _read_meta(json_path: Path, raw: bytes) -> dict:
    """policy.json, checked for the format and a list of layers."""
    try:
        meta = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"path: {json_path} is not valid json ({e})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise ValueError(f"path: {json_path} has format {got!r}, expected {FORMAT!r}")
    layers = meta.get("layers")
    if not isinstance(layers, list) or not all(isinstance(x, dict) for x in layers) or len(layers) > MAX_LAYERS:
        raise ValueError(f"path: {json_path} has no list of at most {MAX_LAYERS} layers ('layers': [{{type, ...}}, "
                         "...])")
    return meta


def _output(meta: dict, json_path: Path, act_space: Any) -> dict:
    """The json's `output` block, checked against the action space (how `act` reads the network's output)."""
    out = meta.get("output")
    n = getattr(act_space, "n", None)
    want = ({"distribution": "categorical", "n": int(n)} if n is not None else
            {"distribution": "diag_gaussian", "action_dim": int(np.prod(act_space.shape))})
    if not isinstance(out, dict) or {k: out.get(k) for k in want} != want or \
            (n is None and not isinstance(out.get("log_std"), bool)):
        raise ValueError(f"path: {json_path} has no valid 'output' block for its action space: expected "
                         f"{want | ({'log_std': 'true/false'} if n is None else {})}, got {out!r}")
    return out


def _shapes(layers: list[dict], json_path: Path) -> dict[str, tuple[int, ...]]:
    """The state dict's keys and shapes the layer list asks for (nothing built)."""
    out: dict[str, tuple[int, ...]] = {}

    def size(spec: dict, key: str, i: int) -> int:
        v = spec.get(key)
        if type(v) is not int or not 0 < v <= 65536:
            raise ValueError(f"path: {json_path} layers[{i}].{key} must be an integer in [1, 65536], got {v!r}")
        return v

    for i, spec in enumerate(layers):
        if spec.get("type") == "linear":
            out[f"{i}.weight"], out[f"{i}.bias"] = (size(spec, "out", i), size(spec, "in", i)), (size(spec, "out", i),)
        elif spec.get("type") == "layer_norm":
            out[f"{i}.weight"] = out[f"{i}.bias"] = (size(spec, "dim", i),)
    return out


def _load_net(layers: list[dict], raw: bytes, pt_path: Path, json_path: Path):
    """The network of `layers` with the weights `raw` (policy.pt's bytes), after its shapes were checked."""
    import io

    import torch

    want = _shapes(layers, json_path)
    n = sum(int(np.prod(s)) for s in want.values())
    if 4 * n > len(raw):  # before reading or building anything
        raise ValueError(f"path: {json_path} asks for a network of {n:,} parameters ({4 * n / 1e6:,.1f} MB of "
                         f"float32), but {pt_path.name} is {len(raw):,} bytes: the weights cannot fill it (refused "
                         "before building it)")
    try:
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - a damaged archive or a refused object fails in many ways
        first = str(e).strip().splitlines()[0][:200] if str(e).strip() else type(e).__name__
        raise ValueError(f"path: {pt_path} is not a readable state dict of tensors ({first})") from None
    got = {k: tuple(v.shape) for k, v in state.items()} if isinstance(state, dict) and all(
        isinstance(v, torch.Tensor) for v in state.values()) else None
    if got != want:
        diff = "not a state dict of tensors" if got is None else "; ".join(
            f"{k}: {want.get(k, 'absent')} in the json, {got.get(k, 'absent')} in the file"
            for k in sorted(set(want) | set(got), key=str) if want.get(k) != got.get(k))[:400]
        raise ValueError(f"path: {pt_path} does not hold the weights {json_path} describes ({diff})")
    try:
        net = build_mlp(layers)
        net.load_state_dict(state)
    except (KeyError, TypeError, RuntimeError, ValueError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"path: {pt_path} does not hold the weights {json_path} describes ({first})") from None
    net.eval()
    for p in net.parameters():
        p.requires_grad_(False)
    return net
