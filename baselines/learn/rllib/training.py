"""Ray RLlib (new API stack) for the pursuers: the env for RLlib, the hunt metrics, PPO's config, the export.

Needs `pip install -e ".[rllib]"`; see `scripts/train_rllib.py`:

    from baselines.learn.rllib import training as rllib
    rllib.register()                                    # ray.tune.registry.register_env("auv_hunt", ...)
    config = rllib.ppo_config("hunt_corners")           # multi-agent PPO, one shared module "pursuer"
    algo = config.build_algo()
    result = algo.train()                               # result["env_runners"]["hunt"]["success"], ...
    rllib.export_policy(algo, "runs/x", config=..., ...)  # runs/x/policy.pt + runs/x/policy.json

The use side (torch only, no Ray) is `baselines.learn.rllib.policy`: the exported format (`FORMAT`) and
`RLlibPolicy(config, path="runs/x")`, also `baselines.make("rllib", config, path="runs/x")` and
`scripts/benchmark.py --policies ipf,rllib:runs/x`; its names are importable from here too.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env
from auv_hunt_env import HuntConfig

from ...identity import config_json
from ..spaces import team_spaces
from .policy import (
    ACTIVATIONS,
    FORMAT,
    RLlibPolicy,
    build_mlp,
    policy_files,
    space_to_json,
)

__all__ = ["ENV_NAME", "MODULE_ID", "FORMAT", "HUNT_METRICS", "env_creator", "register", "policy_mapping_fn",
           "ppo_config", "export_policy", "policy_files", "RLlibPolicy", "space_to_json", "build_mlp"]
# also `HuntMetricsCallback` (module attribute, built on first access: it subclasses Ray's RLlibCallback)

ENV_NAME = "auv_hunt"  # the name registered with ray.tune.registry.register_env
MODULE_ID = "pursuer"  # the one RLModule every AUV shares
HUNT_METRICS = ("success", "captures", "collisions", "breakdowns", "hunting_time_s", "total_path_length_m",
                "coverage", "steps")


# --- env ------------------------------------------------------------------------------------------


def hunt_config(env_config: dict | None) -> HuntConfig:
    """The validated HuntConfig of an RLlib `env_config` {"scenario": name, "overrides": {...}}."""
    env_config = dict(env_config or {})
    unknown = sorted(set(env_config) - {"scenario", "overrides"})
    if unknown:
        raise ValueError(f"env_config: unknown key(s) {unknown}; allowed: scenario, overrides")
    scenario = env_config.get("scenario", "hunt_corners")
    overrides = dict(env_config.get("overrides") or {})
    if "learners" in overrides and overrides["learners"] != "pursuers":
        raise ValueError(f"overrides: learners must be 'pursuers' for RLlib training here, got "
                         f"{overrides['learners']!r}")
    return auv_hunt_env.make_scenario(scenario, **overrides)


def env_creator(env_config: dict | None = None):
    """`ParallelPettingZooEnv` around `auv_hunt_env.parallel_env` for RLlib's env runners."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    return ParallelPettingZooEnv(auv_hunt_env.parallel_env(hunt_config(env_config)))


def register(name: str = ENV_NAME) -> str:
    """Register the env creator with Ray Tune's registry under `name`; returns `name`."""
    from ray.tune.registry import register_env

    register_env(name, env_creator)
    return name


def policy_mapping_fn(agent_id: str, episode: Any = None, **kwargs: Any) -> str:
    """Every AUV maps to the one shared module."""
    if not str(agent_id).startswith("auv_"):
        raise ValueError(f"agent_id: only the pursuers (auv_*) learn here, got {agent_id!r}")
    return MODULE_ID


# --- metrics ----------------------------------------------------------------------------------------


def _episode_stats(episode: Any) -> dict | None:
    """The env's `episode` metrics from the last step's infos (any agent that was still there)."""
    try:
        last = episode.get_infos(-1)
    except (IndexError, KeyError, ValueError):
        return None
    for info in (last or {}).values():
        if isinstance(info, dict) and "episode" in info:
            return info["episode"]
    return None


def _callback_class() -> type:
    """`HuntMetricsCallback`, built on first use so that importing this module does not import Ray."""
    cls = globals().get("_HUNT_CALLBACK")
    if cls is not None:
        return cls
    from ray.rllib.callbacks.callbacks import RLlibCallback

    class HuntMetricsCallback(RLlibCallback):
        """Puts the env's episode metrics into RLlib's results: `result["env_runners"]["hunt"][name]` for
        `HUNT_METRICS` (RLlib 2.60 reduces them once per iteration: the mean over the episodes that ended in
        the iteration; with several env runners the mean of their means), plus `episodes` and `successes`
        (sums over the iteration's episodes: their ratio is the iteration's exact success rate)."""

        def on_episode_end(self, *, episode, metrics_logger=None, **kwargs) -> None:
            stats = _episode_stats(episode)
            if stats is None or metrics_logger is None:
                return
            for key in HUNT_METRICS:
                metrics_logger.log_value(("hunt", key), float(stats[key]), reduce="mean", window=100)
            metrics_logger.log_value(("hunt", "episodes"), 1, reduce="sum")
            metrics_logger.log_value(("hunt", "successes"), int(bool(stats["success"])), reduce="sum")

    HuntMetricsCallback.__module__, HuntMetricsCallback.__qualname__ = __name__, "HuntMetricsCallback"
    globals()["_HUNT_CALLBACK"] = globals()["HuntMetricsCallback"] = HuntMetricsCallback
    return HuntMetricsCallback


def __getattr__(name: str) -> Any:
    """`baselines.learn.rllib.training.HuntMetricsCallback` (an `RLlibCallback`; imports Ray when first accessed)."""
    if name == "HuntMetricsCallback":
        return _callback_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --- algorithm config -------------------------------------------------------------------------------


def _check_int(name: str, v: Any, lo: int, hi: int | None = None) -> None:
    if not isinstance(v, int) or isinstance(v, bool) or v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be an integer {rng}, got {v!r}")


def ppo_config(scenario: str = "hunt_corners", overrides: dict | None = None, *, seed: int = 0,
               env_runners: int = 0, train_batch_size: int = 1024, minibatch_size: int = 256, num_epochs: int = 10,
               lr: float = 3e-4, gamma: float = 0.99, hiddens: tuple[int, ...] = (64, 64),
               rollout_fragment_length: int | str = "auto", env_name: str = ENV_NAME):
    """Multi-agent PPO (new API stack) with one shared pursuer module, the hunt metrics callback and
    SB3-like settings (MLP 64-64 tanh, 10 epochs, gamma 0.99). `train_batch_size` counts env steps."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    env_config = {"scenario": scenario, "overrides": dict(overrides or {})}
    hunt_config(env_config)  # validate before anything is built
    _check_int("seed", seed, 0)
    _check_int("env_runners", env_runners, 0, 64)
    _check_int("train_batch_size", train_batch_size, 16)
    _check_int("minibatch_size", minibatch_size, 1, train_batch_size)
    _check_int("num_epochs", num_epochs, 1, 100)
    if not (isinstance(lr, (int, float)) and math.isfinite(lr) and 0 < lr <= 1):
        raise ValueError(f"lr must be a number in (0, 1], got {lr!r}")
    if not (isinstance(gamma, (int, float)) and 0 <= gamma <= 1):
        raise ValueError(f"gamma must be a number in [0, 1], got {gamma!r}")
    if not hiddens or not all(isinstance(h, int) and h > 0 for h in hiddens):
        raise ValueError(f"hiddens must be positive integers, got {hiddens!r}")
    return (
        PPOConfig()
        .environment(env_name, env_config=env_config)
        .framework("torch")
        .multi_agent(policies={MODULE_ID}, policy_mapping_fn=policy_mapping_fn, policies_to_train=[MODULE_ID])
        .rl_module(
            rl_module_spec=MultiRLModuleSpec(rl_module_specs={MODULE_ID: RLModuleSpec()}),
            model_config=DefaultModelConfig(fcnet_hiddens=list(hiddens), fcnet_activation="tanh",
                                            vf_share_layers=False),
        )
        .env_runners(num_env_runners=env_runners, num_envs_per_env_runner=1,
                     rollout_fragment_length=rollout_fragment_length)
        .learners(num_learners=0)
        .training(train_batch_size_per_learner=train_batch_size, minibatch_size=minibatch_size,
                  num_epochs=num_epochs, lr=lr, gamma=gamma, lambda_=0.95)
        .callbacks(_callback_class())
        .debugging(seed=seed, log_level="ERROR")
        .reporting(metrics_num_episodes_for_smoothing=100)
    )


# --- export -----------------------------------------------------------------------------------------


def _sequential_spec(mlp) -> list[dict[str, Any]]:
    """Layer list of an RLlib TorchMLP's `nn.Sequential`."""
    import torch.nn as nn

    out = []
    for layer in mlp:
        if isinstance(layer, nn.Linear):
            out.append({"type": "linear", "in": layer.in_features, "out": layer.out_features})
        elif isinstance(layer, nn.LayerNorm):
            out.append({"type": "layer_norm", "dim": int(layer.normalized_shape[0]), "eps": float(layer.eps)})
        elif type(layer).__name__ in ACTIVATIONS:
            out.append({"type": ACTIVATIONS[type(layer).__name__]})
        else:
            raise ValueError(f"module: cannot export layer {layer!r} (supported: Linear, LayerNorm, "
                             f"{', '.join(ACTIVATIONS)})")
    return out


def export_policy(algo_or_module: Any, out: str | Path, *, config: HuntConfig, meta: dict[str, Any] | None = None,
                  module_id: str = MODULE_ID, check: bool = True) -> tuple[Path, Path]:
    """Write the shared module's actor (encoder + pi head) as `OUT/policy.pt` + `OUT/policy.json` (atomically).

    `algo_or_module`: an RLlib Algorithm (its module `module_id`) or a torch RLModule. With `check`, the
    rebuilt plain-torch network must reproduce the module's action-distribution inputs on random observations.
    """
    import torch

    from baselines.bench.atomic import write_bytes, write_json

    module = algo_or_module.get_module(module_id) if hasattr(algo_or_module, "get_module") else algo_or_module
    encoder = module.encoder
    actor = encoder.actor_encoder if hasattr(encoder, "actor_encoder") else encoder.encoder
    seqs = [actor.net.mlp, module.pi.net.mlp]
    layers = _sequential_spec(seqs[0]) + _sequential_spec(seqs[1])
    net = build_mlp(layers)
    src = [m for s in seqs for m in s]
    for mine, theirs in zip(net, src):
        mine.load_state_dict(theirs.state_dict())
    obs_space, act_space = module.observation_space, module.action_space
    obs_json, act_json = space_to_json(obs_space), space_to_json(act_space)
    want_obs, want_act = team_spaces(config)
    if obs_json != space_to_json(want_obs) or act_json != space_to_json(want_act):
        raise ValueError("config: the module's spaces do not match the config's pursuer spaces")
    out_dim = layers[-1]["out"] if layers[-1]["type"] == "linear" else None
    if act_json["type"] == "Box":
        adim = int(np.prod(act_json["shape"]))
        if out_dim not in (adim, 2 * adim):
            raise ValueError(f"module: pi head has {out_dim} outputs, expected {adim} or {2 * adim}")
        output = {"distribution": "diag_gaussian", "action_dim": adim, "log_std": out_dim == 2 * adim}
    else:
        if out_dim != act_json["n"]:
            raise ValueError(f"module: pi head has {out_dim} outputs, expected {act_json['n']}")
        output = {"distribution": "categorical", "n": act_json["n"]}
    if check:
        x = torch.as_tensor(np.stack([obs_space.sample() for _ in range(8)]), dtype=torch.float32)
        with torch.no_grad():
            ref = module.forward_inference({"obs": x})["action_dist_inputs"]
            got = net(x)
        if not torch.allclose(ref, got, atol=1e-5, rtol=1e-5):
            raise RuntimeError("export: the rebuilt network does not reproduce the RLModule's outputs")
    pt_path, json_path = policy_files(Path(out) / "policy")
    buf = io.BytesIO()
    torch.save({k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}, buf)
    write_bytes(pt_path, buf.getvalue())
    write_json(json_path, {
        "format": FORMAT, "module_id": module_id, "framework": "torch", "weights": pt_path.name,
        "layers": layers, "output": output, "observation_space": obs_json, "action_space": act_json,
        "config": config_json(config), **(meta or {}),
    })
    return pt_path, json_path
