"""Training runs: named training scenarios, `--set key=value` overrides, and `train()` (checkpoints, curve).

Files of a run `out=models/NAME`:
  models/NAME.zip        the latest checkpoint (`--resume` continues from it), written atomically every
                         `save_every` timesteps and at every evaluation
  models/NAME.json       HuntConfig fields, the scenario + overrides, training arguments, eval history, the
                         network, the zip's sha256, version and code hash (see `checkpoint`)
  models/NAME_curve.png  eval success rate vs timesteps
  models/tb/NAME_*       TensorBoard logs (when tensorboard is installed)
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env
import baselines
from baselines import identity
from baselines.bench.atomic import remedy
from baselines.bench.spec import parse_overrides

from .. import defaults
from . import checkpoint
from .callbacks import EvalCheckpointCallback, HuntStatsCallback, SaveCallback, TqdmCallback
from .policy import ALGOS, LearnedPolicy, _algo_class, evaluate, model_paths
from .pool import OpponentPool, opponent_pool
from .resume import load as resume_model
from .vec_env import TEAMS, make_vec_env

__all__ = ["TRAIN_SCENARIOS", "build_config", "parse_overrides", "pursuer_policy", "make_opponent", "evaluate_pool",
           "train", "plot_curve"]

TRAIN_SCENARIOS = auv_hunt_env.TRAINING_SCENARIOS  # the env's scenarios for learning from scratch


def build_config(scenario: str, team: str, overrides: dict[str, Any] | None = None) -> auv_hunt_env.HuntConfig:
    """The HuntConfig of an env scenario or a training scenario, plus validated overrides (`learners` is `team`)."""
    if "learners" in (overrides or {}):
        raise ValueError("--set: learners is fixed by --team")
    cfg = auv_hunt_env.make_scenario(scenario)
    cfg = cfg.replace(**(overrides or {}), learners=team)
    return dataclasses.replace(cfg, scenario=scenario)


def pursuer_policy(name: str, cfg) -> Any:
    """The scripted pursuer team `name` for `cfg` ("chase", "ipf", ...): `baselines.make(name, config=cfg)`."""
    return baselines.make(name, config=cfg)


def make_opponent(name: str, cfg) -> tuple[Any, str]:
    """The opponent pursuers `name` of a targets run (see `pursuer_policy`) and its name."""
    try:
        return pursuer_policy(name, cfg), name
    except ValueError as e:
        raise ValueError(f"opponent: cannot make {name!r}: {e}") from None


def evaluate_pool(cfg, policy: Any, pool: OpponentPool, episodes: int, seed: int) -> dict[str, Any]:
    """`evaluate` of the targets `policy` against each pool entry (same seeds): the mean over the entries, and
    `by_opponent` {label: that entry's evaluation} when the pool has more than one."""
    res = {lab: evaluate(cfg, "targets", policy, episodes=episodes, seed=seed, opponent=opp)
           for lab, opp in zip(pool.labels, pool.policies, strict=True)}
    if len(res) == 1:
        return next(iter(res.values()))
    out: dict[str, Any] = {k: float(np.mean([r[k] for r in res.values()])) for k in next(iter(res.values()))}
    out["episodes"] = episodes * len(res)
    return out | {"by_opponent": res}


def plot_curve(history: list[dict], path: Path, title: str) -> None:
    from baselines.bench.figures import success_curve_figure

    success_curve_figure([([h["timesteps"] for h in history], [h["success_rate"] for h in history], "o-", {})],
                         path, title, "timesteps (agent steps)", "eval success rate (pursuers)")


def _algo_kwargs(algo: str, n_slots: int, max_cycles: int, hyper: dict[str, Any] | None = None) -> dict[str, Any]:
    """The algorithm's settings for `n_slots` slots and `max_cycles`-step episodes (`learn.defaults`: gamma and
    gae_lambda from the horizon, whole PPO minibatches), the user's `hyper` (validated) over them."""
    hyper = dict(hyper or {})
    gamma, lam = defaults.discount(max_cycles)
    if algo == "ppo":
        batch = hyper.get("batch_size", 512)
        kw = dict(n_steps=defaults.ppo_n_steps(n_slots, batch), batch_size=batch, n_epochs=10, gamma=gamma,
                  gae_lambda=lam, ent_coef=0.0)
    elif algo == "a2c":
        kw = dict(n_steps=16, gamma=gamma)  # gae_lambda: SB3's 1.0 for A2C unless --gae-lambda
    else:
        kw = dict(buffer_size=200_000, learning_starts=2000, batch_size=256, train_freq=4, gradient_steps=1,
                  gamma=gamma)
    return kw | hyper


def train(team: str, scenario: str, algo: str, timesteps: int, seed: int, out: str, opponent: str | None = None,
          n_envs: int = 4, eval_every: int = 50_000, eval_episodes: int = 20, resume: bool = False,
          overrides: dict[str, Any] | None = None, vec_cls: str | None = None, progress: bool = True,
          verbose: int = 0, save_every: int = 10_000, trust_model_code: bool = False,
          hyper: dict[str, Any] | None = None) -> dict[str, Any]:
    """Train `algo` for `team` until `timesteps` total; returns the final json record (see module docstring).

    A checkpoint (zip + json, atomic) is written every `save_every` timesteps and at every evaluation.
    `resume` continues models/NAME.zip after `checkpoint.check_resume` (same team, scenario, config, algo,
    seed, opponent; intact files), from its weights, optimizer state and counters only (`resume.load`);
    `trust_model_code=True` loads the full SB3 object instead, which runs code stored in the file.
    Defaults (`learn.defaults`, recorded in the json's `train.defaults`): pursuers on a paper scenario ending
    episodes on contact get `reward_crash_remaining=1` (added to `overrides`); gamma, gae_lambda and n_steps fit
    the episode and the slots. `overrides` and `hyper` (gamma, gae_lambda, n_steps, batch_size) win; keeping the
    crash-early trap on a paper scenario warns."""
    import torch

    torch.set_num_threads(1)
    if team not in TEAMS:
        raise ValueError(f"team must be one of {list(TEAMS)}, got {team!r}")
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    for name, v, lo in (("timesteps", timesteps, 1), ("n_envs", n_envs, 1), ("eval_every", eval_every, 0),
                        ("eval_episodes", eval_episodes, 1), ("save_every", save_every, 0)):
        if not isinstance(v, int) or v < lo:
            raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    if team == "targets" and opponent is None:
        opponent = "ipf"
    if team == "pursuers" and opponent is not None:
        raise ValueError("opponent: only for --team targets")
    zip_path, json_path = model_paths(out)
    curve_path = zip_path.with_name(zip_path.stem + "_curve.png")
    hyper = defaults.validate_hyper(hyper, algo)
    cfg = build_config(scenario, team, overrides)
    chosen = defaults.crash_overrides(scenario, team, cfg, overrides)
    if chosen:
        overrides = (overrides or {}) | chosen
        cfg = build_config(scenario, team, overrides)
    defaults.warn_crash_trap(cfg, team, scenario)
    args = dict(team=team, scenario=scenario, algo=algo, timesteps=timesteps, seed=seed, opponent=opponent,
                n_envs=n_envs, eval_every=eval_every, eval_episodes=eval_episodes, overrides=overrides or {},
                vec_cls=vec_cls, save_every=save_every)
    checkpoint.check_writable(zip_path.parent, out)
    prior = raw = None
    if resume and zip_path.exists():  # checked before anything is built or written
        prior, raw = checkpoint.check_resume(zip_path, json_path, args, identity.config_json(cfg))
    pool = opponent_pool(opponent, cfg) if team == "targets" else None  # every entry checked before any env
    venv = make_vec_env(cfg, team=team, n_envs=n_envs, seed=seed, opponent=pool, vec_cls=vec_cls)
    algo_kw = _algo_kwargs(algo, venv.num_envs, cfg.max_cycles, hyper)
    chosen |= {k: v for k, v in algo_kw.items() if k in defaults.HYPER_FLAGS and k not in hyper}
    args |= dict(hyperparameters=algo_kw, defaults=chosen)
    history: list[dict] = []
    wall_before = 0.0
    cls = _algo_class(algo)
    tb = None
    try:
        import tensorboard  # noqa: F401

        tb = str(zip_path.parent / "tb")
    except ImportError:
        pass

    def fresh():
        return cls("MlpPolicy", venv, seed=seed, device="cpu", verbose=verbose, tensorboard_log=tb,
                   **algo_kw)

    if prior is not None:
        history = prior.get("history", [])
        wall_before = prior.get("wall_time_s", 0.0)
        try:
            model = resume_model(raw, zip_path, fresh, trust_model_code, cls, venv, tensorboard_log=tb)
        except ValueError:
            venv.close()
            raise
        print(f"[train] resuming {zip_path} at {model.num_timesteps} timesteps"
              + (" (the full SB3 object: --trust-model-code)" if trust_model_code else " (weights only)"))
    else:
        if resume:
            print(f"[train] --resume: no checkpoint at {zip_path}; starting fresh")
        model = fresh()
    done0 = model.num_timesteps
    t0 = time.perf_counter()

    def record(model_now) -> dict[str, Any]:
        return {"config": identity.config_json(cfg), "train": args, "timesteps_done": int(model_now.num_timesteps),
                "wall_time_s": wall_before + time.perf_counter() - t0, "history": history,
                **({"opponent_pool": pool.describe()} if pool is not None else {})}

    def save(m) -> None:
        try:
            checkpoint.save_checkpoint(m, zip_path, json_path, record(m))
        except OSError as e:
            raise ValueError(f"cannot write the checkpoint {e.filename or zip_path}: {e.strerror or e}; the last "
                             f"checkpoint written is intact: {remedy(e, 'train again with --resume')}") from None

    def eval_fn(m) -> dict:
        pol = LearnedPolicy(m)
        if pool is not None:
            return evaluate_pool(cfg, pol, pool, eval_episodes, 10_000)
        return evaluate(cfg, team, pol, episodes=eval_episodes, seed=10_000)

    def on_eval(m, rec) -> None:
        history.append(rec)
        save(m)
        plot_curve(history, curve_path, f"{zip_path.stem}: {algo} {team} on {scenario}")

    evalcb = EvalCheckpointCallback(eval_every, eval_fn, on_eval, last_eval=history[-1]["timesteps"] if history
                                    else done0)
    cbs = [HuntStatsCallback(), evalcb, SaveCallback(save_every, save, done0)]
    remaining = timesteps - done0
    if progress:
        cbs.append(TqdmCallback(total=timesteps, initial=done0))
    try:
        if remaining > 0:
            # a fresh run logs to a new models/tb/NAME_<k>; a resumed one continues the latest
            model.learn(remaining, callback=cbs, reset_num_timesteps=done0 == 0, tb_log_name=zip_path.stem,
                        progress_bar=False)
        if not history or history[-1]["timesteps"] != model.num_timesteps:
            evalcb.init_callback(model)
            evalcb.run()
    finally:
        venv.close()
    return record(model)


def compare(model_path: str, others: list[str], episodes: int = 50, seed: int = 20_000,
            deterministic: bool = True, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Evaluate a trained model and scripted policies on the model's own scenario, same seeds; `overrides`
    (e.g. `capture_rule="hull"`) go on top of the config the model was trained with.

    Pursuer model: success rate of the model and of each of `others` (e.g. random, ipf, pf) as the pursuers.
    Target model: for each pursuer policy in `others`, its capture rate against the learned targets and against
    the built-in targets. Returns {name: evaluate() dict}.
    """
    zip_path, json_path = model_paths(model_path)
    meta = checkpoint.read_json(json_path, "the model's record")
    tr = meta["train"]
    cfg = build_config(tr["scenario"], tr["team"], {**(tr.get("overrides") or {}), **(overrides or {})})
    learned = LearnedPolicy.load(zip_path, algo=tr["algo"], deterministic=deterministic)
    out: dict[str, Any] = {}
    if tr["team"] == "pursuers":
        out[f"{tr['algo']} (learned)"] = evaluate(cfg, "pursuers", learned, episodes, seed)
        for name in others:
            pol = pursuer_policy(name, cfg)
            out[name] = evaluate(cfg, "pursuers", pol, episodes, seed)
    else:
        for name in others:
            opp = pursuer_policy(name, cfg)
            out[f"{name} vs learned targets"] = evaluate(cfg, "targets", learned, episodes, seed, opponent=opp)
            out[f"{name} vs built-in targets"] = evaluate(cfg, "pursuers", opp, episodes, seed)
    return out
