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
import pickle
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env
from auv_hunt_env import HuntConfig

from ..spaces import team_spaces

__all__ = ["FORMAT", "ACTIVATIONS", "space_to_json", "build_mlp", "policy_files",
           "RLlibPolicy"]

FORMAT = "auv-hunt-env/rllib-policy-v1"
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
    """(policy.pt, policy.json) for a run directory, `DIR/policy`, `DIR/policy.pt` or `DIR/policy.json`."""
    p = Path(path)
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
                 deterministic: bool = True):
        import torch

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
        try:
            meta = json.loads(json_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"path: {json_path} is not valid json ({e})") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
            raise ValueError(f"path: {json_path} has format {got!r}, expected {FORMAT!r}")
        obs_space, act_space = team_spaces(config)
        for key, want in (("observation_space", space_to_json(obs_space)), ("action_space", space_to_json(act_space))):
            if meta.get(key) != want:
                raise ValueError(f"path: {json_path} does not fit config {config.scenario!r}: its {key} is "
                                 f"{_describe(meta.get(key))}, the config's is {_describe(want)} (trained on "
                                 f"{meta.get('config', {}).get('scenario')!r})")
        try:
            net = build_mlp(meta["layers"])
            state = torch.load(pt_path, map_location="cpu", weights_only=True)
            net.load_state_dict(state)
        except (KeyError, TypeError, RuntimeError, ValueError, OSError, EOFError, pickle.UnpicklingError) as e:
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise ValueError(f"path: {pt_path} does not hold the weights {json_path} describes ({first})") from None
        net.eval()
        for p in net.parameters():
            p.requires_grad_(False)
        self.config, self.meta, self.net, self.deterministic = config, meta, net, deterministic
        self.path = json_path.parent
        self.obs_shape = tuple(obs_space.shape)
        self.output = meta["output"]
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
