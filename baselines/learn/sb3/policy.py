"""Team policies around SB3 models, and episode evaluation (`ChasePolicy` is re-exported from
`baselines.policies.scripted.chase`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env

from ...policies.rollout import rollout
from ...policies.scripted.chase import ChasePolicy
from ..modelfile import model_paths

__all__ = ["LearnedPolicy", "ChasePolicy", "ALGOS", "load_model", "evaluate", "model_paths"]

ALGOS = ("ppo", "sac", "a2c", "recurrent_ppo")


def _algo_class(algo: str):
    import stable_baselines3 as sb3

    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    if algo == "recurrent_ppo":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "a2c": sb3.A2C}[algo]


def load_model(path: str | Path, algo: str | None = None, device: str = "cpu", *, trust_model_code: bool = False,
               pin: dict | None = None, env: Any = None, **kwargs: Any):
    """Load the full SB3 model object (to resume training). This unpickles the zip's `data` entry, which runs
    any code stored there: only with `trust_model_code=True`, for files you trust (`LearnedPolicy.load` is safe).
    `algo` from the argument, the config json beside it, or tried in turn; the zip is read once (checked
    against `pin`, see `modelfile`) and loaded from those bytes; `env` and `kwargs` go to SB3's `load`."""
    import io

    from ..modelfile import read

    zip_path, json_path = model_paths(path)
    if not trust_model_code:
        raise ValueError(f"path: loading {zip_path} as a full SB3 object runs code stored in the file; pass "
                         "trust_model_code=True (--trust-model-code) only if you trust it, or use "
                         "LearnedPolicy.load / baselines.make (weights only)")
    if not zip_path.exists():
        raise ValueError(f"path: no model file {zip_path}")
    raw = read(zip_path, pin, "model")
    if algo is None and json_path.exists():
        algo = _read_json(json_path).get("train", {}).get("algo")
    for name in [algo] if algo else list(ALGOS):
        try:
            return _algo_class(name).load(io.BytesIO(raw), env=env, device=device, **kwargs)
        except (ValueError, KeyError, RuntimeError, AttributeError, AssertionError, EOFError) as e:
            if algo:
                raise ValueError(f"path: {zip_path} is not a readable {name} model ({type(e).__name__}: {e})") \
                    from None
    raise ValueError(f"path: {zip_path} is not a PPO, SAC, A2C or RecurrentPPO model")


def _read_json(path: Path, pin: dict | None = None) -> dict:
    from ..modelfile import MAX_JSON_BYTES, read

    if pin is not None and pin.get("json") is None:
        return {}
    try:
        out = json.loads(read(path, pin, "json", MAX_JSON_BYTES))
    except (UnicodeDecodeError, ValueError) as e:
        if str(e).startswith("path: "):
            raise
        raise ValueError(f"{path}: not readable json ({e})") from None
    if not isinstance(out, dict):
        raise ValueError(f"{path}: not a json object")
    return out


class LearnedPolicy:
    """A trained SB3 model as a team policy: `act({name: obs}) -> {name: action}` (shared weights).

    `model` is anything with SB3's `predict` and `observation_space`: the safely rebuilt policy module
    (`LearnedPolicy.load`) or a full SB3 model. `team` is the team it was trained for (None: unknown).
    `adapter` maps the env's observations to a padded model's layout (`adapt.observation_adapter`); a
    recurrent model (sb3-contrib LSTM) keeps its state per agent name until `reset`."""

    def __init__(self, model: Any, deterministic: bool = True, team: str | None = None, adapter: Any = None):
        from .adapt import RecurrentState

        self.model = model
        self.deterministic = deterministic
        self.obs_shape = tuple(model.observation_space.shape)
        self.action_space = model.action_space
        self.team = team
        self.adapter = adapter
        self.recurrent = RecurrentState(model) if hasattr(getattr(model, "policy", model), "lstm_actor") else None

    @classmethod
    def load(cls, path: str | Path, algo: str | None = None, deterministic: bool = True,
             trust_model_code: bool = False, config: Any = None, pin: dict | None = None, **_: Any) -> LearnedPolicy:
        """Load `models/NAME(.zip)` from its weights and NAME.json, nothing unpickled (see `safe_load`);
        `trust_model_code=True` loads the full SB3 object instead (runs code from the file). With a `pin`
        ({"model": sha256, "json": sha256}), the files read must be the ones hashed (`modelfile`). With `config`,
        a model whose observation or action space does not fit that config's team raises `ValueError`; a model
        trained with padded observations (`obs_max_auvs` / `obs_max_targets` in its json) gets the env's
        observations padded to its layout when the scenario's teams fit the padding."""
        from .safe_load import load_policy

        zip_path, json_path = model_paths(path)
        if trust_model_code:
            meta = _read_json(json_path, pin) if json_path.exists() or pin else {}
            pol = cls(load_model(path, algo, trust_model_code=True, pin=pin), deterministic,
                      (meta.get("train") or {}).get("team"))
        else:
            module, meta = load_policy(zip_path, json_path, algo, pin)
            pol = cls(module, deterministic, meta["train"].get("team", "pursuers"))
        if config is not None:
            trained = meta.get("config") or {}
            if trained.get("obs_max_auvs") is not None or trained.get("obs_max_targets") is not None:
                from .adapt import observation_adapter

                pol.adapter = observation_adapter(str(zip_path), int(np.prod(pol.obs_shape)), trained, config,
                                                  pol.team or "pursuers")
            if pol.adapter is None:
                pol.check_fits(config, str(zip_path))
        return pol

    def check_fits(self, config: Any, name: str = "model") -> None:
        """`ValueError` naming `name` unless the spaces of its team in `config` are the model's."""
        from ..spaces import team_spaces

        obs_space, act_space = team_spaces(config, self.team or "pursuers")
        if tuple(obs_space.shape) != self.obs_shape or act_space != self.action_space:
            raise ValueError(f"path: {name} does not fit scenario {config.scenario!r}: it takes observations of "
                             f"shape {self.obs_shape} and acts in {self.action_space} for the {self.team or 'pursuers'}"
                             f", the scenario's {self.team or 'pursuers'} have {tuple(obs_space.shape)} and "
                             f"{act_space}")

    def reset(self, seed: int | None = None) -> None:
        """Forget the recurrent state (a feed-forward model is stateless)."""
        if self.recurrent is not None:
            self.recurrent.reset()

    def act(self, observations: dict) -> dict:
        if not observations:
            return {}
        names = list(observations)
        batch = np.stack([np.asarray(observations[n], np.float32) for n in names])
        if self.adapter is not None:
            batch = self.adapter(batch)
        if batch.shape[1:] != self.obs_shape:
            raise ValueError(f"observations: model expects shape {self.obs_shape} per agent (trained on another "
                             f"team or scenario size), got {batch.shape[1:]}")
        if self.recurrent is not None:
            state, start = self.recurrent.gather(names)
            act, state = self.model.predict(batch, state=state, episode_start=start, deterministic=self.deterministic)
            self.recurrent.scatter(names, state)
        else:
            act, _ = self.model.predict(batch, deterministic=self.deterministic)
        return {n: act[i] for i, n in enumerate(names)}


def evaluate(cfg, team: str, policy: Any, episodes: int = 20, seed: int = 1000, opponent: Any = None,
             max_cycles: int | None = None) -> dict[str, float]:
    """Run `episodes` episodes (seeds seed, seed+1, ...) with `policy` acting for `team`.

    `team="pursuers"`: `policy` drives the AUVs against the built-in targets. `team="targets"`: `policy` drives the
    targets against `opponent` pursuers. Returns the pursuers' success rate (capture rate), mean hunting time,
    mean captures and mean collisions.
    """
    import copy

    over = {"learners": team} | ({"max_cycles": max_cycles} if max_cycles else {})
    cfg = cfg.replace(**over)
    opp = copy.deepcopy(opponent) if team == "targets" else None
    env = auv_hunt_env.parallel_env(cfg, pursuer_policy=opp)
    stats = [rollout(env, policy, seed + e).stats for e in range(episodes)]
    env.close()
    return {
        "success_rate": float(np.mean([s["success"] for s in stats])),
        "hunting_time_s": float(np.mean([s["hunting_time_s"] for s in stats])),
        "captures": float(np.mean([s["captures"] for s in stats])),
        "collisions": float(np.mean([s["collisions"] for s in stats])),
        "episodes": episodes,
    }
