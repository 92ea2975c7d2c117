"""A curriculum of training scenarios with one observation size (`auv_hunt_env.CURRICULUM`), PPO or RecurrentPPO,
advanced on the evaluation success rate; resumable; atomic checkpoints.

Files of a run `out=models/NAME`:
  NAME.zip          the latest model (SB3 zip), written atomically at every evaluation and stage change
  NAME.json         training arguments, the current stage, per-stage timesteps, eval history, wall time,
                    the HuntConfig of the last stage (what the model is for)
  NAME_curve.png    eval success rate vs timesteps, stage changes marked

Every stage keeps the same number of slots (`slots` agent slots: `slots // n_auvs` env copies), so the model's
rollout buffer is unchanged when the stage changes (the model moves to the new stage's env in memory).
`resume` continues NAME.zip after `checkpoint.check_resume` (`CURRICULUM_FIELDS` must match, the zip must be
the one NAME.json describes) from its weights only (`resume.load`); `trust_model_code` loads the full SB3 object
(runs code from the file). A stage ends when its evaluation success rate reaches
`advance_at` (or after `stage_timesteps`); the last stage runs until `timesteps`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import auv_hunt_env

from ... import identity
from .. import defaults
from . import resume as resuming
from .callbacks import EvalCheckpointCallback, HuntStatsCallback, TqdmCallback
from .checkpoint import check_resume, save_checkpoint
from .imitation import recurrent_kwargs
from .policy import LearnedPolicy, evaluate, model_paths
from .vec_env import make_vec_env

__all__ = ["train_curriculum", "extractor_kwargs", "curriculum_algo", "plot_curriculum", "stage_success", "EVAL_SEED",
           "CURRICULUM_FIELDS"]

EVAL_SEED = 10_000  # evaluation seeds during training (disjoint from the benchmark's and the demos')
# what a checkpoint must share with the run resuming it (the budgets and eval settings may change)
CURRICULUM_FIELDS = ("team", "stages", "algo", "seed", "slots", "recurrent", "net_arch", "features", "init")


def curriculum_algo(recurrent: bool):
    if recurrent:
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    from stable_baselines3 import PPO

    return PPO


def plot_curriculum(history: list[dict], path: Path, title: str) -> None:
    from baselines.bench.figures import success_curve_figure

    lines = []
    for s in dict.fromkeys(h["stage"] for h in history):
        hs = [h for h in history if h["stage"] == s]
        lines.append(([h["timesteps"] for h in hs], [h["success_rate"] for h in hs], "o-", {"label": s, "ms": 3}))
    success_curve_figure(lines, path, title, "timesteps (agent steps)", "eval success rate", figsize=(7, 3.8),
                         legend_fontsize=7)


def _ppo_kwargs(n_slots: int, fine_tune: bool, max_cycles: int, hyper: dict[str, Any] | None = None
                ) -> dict[str, Any]:
    """PPO's settings: gamma and gae_lambda from the longest stage's `max_cycles`, whole minibatches
    (`learn.defaults`), the fine-tuning ones for cloned weights; the user's `hyper` over them."""
    hyper = dict(hyper or {})
    gamma, lam = defaults.discount(max_cycles)
    batch = hyper.get("batch_size", 512)
    kw = dict(n_steps=defaults.ppo_n_steps(n_slots, batch), batch_size=batch, n_epochs=5 if fine_tune else 10,
              gamma=gamma, gae_lambda=lam, ent_coef=0.0, learning_rate=1e-4 if fine_tune else 3e-4,
              clip_range=0.1 if fine_tune else 0.2)
    if fine_tune:
        kw["target_kl"] = 0.03
    return kw | hyper


def extractor_kwargs(stages: tuple[str, ...]) -> dict[str, Any]:
    """The policy kwargs of the `features.HuntFeatures` extractor for `stages`; its features are in metres, so
    the stages must share one area size (ValueError otherwise)."""
    from .features import policy_kwargs

    sizes = sorted({auv_hunt_env.make_scenario(name).area_size for name in stages})
    if len(sizes) > 1:
        raise ValueError(f"stages: the feature extractor needs one area size, got {sizes} m")
    return policy_kwargs(auv_hunt_env.make_scenario(stages[0]))


def train_curriculum(out: str, stages: tuple[str, ...] = auv_hunt_env.CURRICULUM, timesteps: int = 2_000_000,
                     stage_timesteps: int = 500_000, advance_at: float = 0.7, eval_every: int = 50_000,
                     eval_episodes: int = 10, seed: int = 0, slots: int = 24, recurrent: bool = False,
                     init_policy: Any = None, resume: bool = False, progress: bool = True,
                     net_arch: tuple[int, ...] = (256, 256), lstm: int = 64, features: bool = False,
                     extra: dict | None = None, trust_model_code: bool = False,
                     hyper: dict[str, Any] | None = None) -> dict[str, Any]:
    """Train one model through `stages` (see the module docstring); `init_policy`: an SB3 policy (e.g. cloned
    from IPF by `imitation.bc_train`) whose weights start a fresh run; `features`: the `features.HuntFeatures`
    extractor (the stages must share the area, which its metric features assume). Returns the json record.
    One gamma for all stages, from the longest episode (`learn.defaults.discount`; the json's `train.hyperparameters`),
    also the `shaping_gamma` of stages with `reward_encircle`; a paper scenario among `stages` gets
    `reward_crash_remaining=1` as in `training.train`. `hyper` (gamma, gae_lambda, n_steps, batch_size) wins."""
    import torch

    torch.set_num_threads(1)
    zip_path, json_path = model_paths(out)
    curve_path = zip_path.with_name(zip_path.stem + "_curve.png")
    cls = curriculum_algo(recurrent)
    args = dict(stages=list(stages), timesteps=timesteps, stage_timesteps=stage_timesteps, advance_at=advance_at,
                eval_every=eval_every, eval_episodes=eval_episodes, seed=seed, slots=slots, recurrent=recurrent,
                algo="recurrent_ppo" if recurrent else "ppo", net_arch=list(net_arch), init=init_policy is not None,
                features=features)
    extractor = extractor_kwargs(stages) if features else {}
    hyper = defaults.validate_hyper(hyper, "ppo")
    longest = max(auv_hunt_env.make_scenario(n).max_cycles for n in stages)

    def algo_kw(n_slots: int) -> dict[str, Any]:
        return _ppo_kwargs(n_slots, init_policy is not None, longest, hyper)

    n_auvs0 = auv_hunt_env.make_scenario(stages[0]).n_auvs
    args["hyperparameters"] = algo_kw(max(1, slots // n_auvs0) * n_auvs0)
    gamma = args["hyperparameters"]["gamma"]
    state: dict[str, Any] = {"stage": 0, "stage_start": 0, "history": [], "wall_time_s": 0.0}
    model = raw = None
    if resume and zip_path.exists():  # another run's checkpoint, or a zip its json does not describe: refused
        rec, raw = check_resume(zip_path, json_path, args | {"team": "pursuers"}, None, CURRICULUM_FIELDS)
        state.update(_state(rec, len(stages), json_path))
    t0 = time.perf_counter()
    wall_before = state["wall_time_s"]

    def cfg_of(k: int):
        name = stages[k]
        cfg = auv_hunt_env.make_scenario(name, learners="pursuers")
        over = defaults.crash_overrides(name, "pursuers", cfg, None)
        if cfg.reward_encircle != 0:  # potential-based shaping with the learner's discount
            over["shaping_gamma"] = gamma
        return cfg.replace(**over)

    def venv_of(k: int):
        cfg = cfg_of(k)
        return make_vec_env(cfg, team="pursuers", n_envs=max(1, slots // cfg.n_auvs), seed=seed + 1000 * k)

    def record(m) -> dict[str, Any]:
        state["wall_time_s"] = wall_before + time.perf_counter() - t0
        return {"config": identity.config_json(cfg_of(state["stage"])),
                "train": args | {"team": "pursuers"} | (extra or {}),
                "timesteps_done": int(m.num_timesteps), "wall_time_s": state["wall_time_s"],
                "history": state["history"], "curriculum": state}

    def fresh(venv):
        return cls("MlpLstmPolicy" if recurrent else "MlpPolicy", venv, seed=seed, device="cpu", verbose=0,
                   policy_kwargs=dict(net_arch=dict(pi=list(net_arch), vf=list(net_arch)),
                                      **(recurrent_kwargs(lstm) if recurrent else {}), **extractor),
                   **algo_kw(venv.num_envs))

    while True:
        k = state["stage"]
        venv = venv_of(k)
        if model is None and raw is not None:
            model = resuming.load(raw, zip_path, lambda v=venv: fresh(v), trust_model_code, cls, venv)
            print(f"[curriculum] resuming {zip_path} at {model.num_timesteps} timesteps, stage {stages[k]}"
                  + (" (the full SB3 object: trusted)" if trust_model_code else " (weights only)"))
        elif model is None:
            model = fresh(venv)
            if init_policy is not None:
                model.policy.load_state_dict(init_policy.state_dict())
        else:
            save_checkpoint(model, zip_path, json_path, record(model))  # same slots: the new stage's env
            model = resuming.transfer(model, fresh(venv))
        last_stage = k == len(stages) - 1
        cfg = cfg_of(k)
        eval_cfg = cfg

        def eval_fn(m, cfg=eval_cfg) -> dict:
            return evaluate(cfg, "pursuers", LearnedPolicy(m), episodes=eval_episodes, seed=EVAL_SEED)

        def on_eval(m, rec, name=stages[k]) -> None:
            state["history"].append(rec | {"stage": name})
            save_checkpoint(m, zip_path, json_path, record(m))
            plot_curriculum(state["history"], curve_path, f"{zip_path.stem}: curriculum")

        class Advance(EvalCheckpointCallback):
            stage_name, is_last = stages[k], last_stage

            def _on_step(inner) -> bool:  # noqa: N805
                super()._on_step()
                h = state["history"]
                if not inner.is_last and h and h[-1]["stage"] == inner.stage_name \
                        and h[-1]["timesteps"] == inner.last_eval \
                        and (h[-1]["success_rate"] >= advance_at
                             or inner.model.num_timesteps - state["stage_start"] >= stage_timesteps):
                    return False
                return inner.model.num_timesteps < timesteps

        hist = [h for h in state["history"] if h["stage"] == stages[k]]
        cb = Advance(eval_every, eval_fn, on_eval, last_eval=hist[-1]["timesteps"] if hist else model.num_timesteps)
        cbs = [HuntStatsCallback(), cb]
        if progress:
            cbs.append(TqdmCallback(total=timesteps, initial=model.num_timesteps))
        budget = timesteps - model.num_timesteps
        if not last_stage:
            budget = min(budget, state["stage_start"] + stage_timesteps - model.num_timesteps + eval_every)
        if budget > 0:
            model.learn(budget, callback=cbs, reset_num_timesteps=False, progress_bar=False)
        venv.close()
        h = state["history"]
        if not h or h[-1]["timesteps"] != model.num_timesteps or h[-1]["stage"] != stages[k]:
            if budget <= 0 and not hasattr(model, "_logger"):  # never learned (timesteps=0: the cloned weights)
                from stable_baselines3.common.logger import Logger

                model.set_logger(Logger(folder=None, output_formats=[]))
            cb.init_callback(model)
            cb.run()
        if last_stage or model.num_timesteps >= timesteps:
            break
        state["stage"] = k + 1
        state["stage_start"] = int(model.num_timesteps)
        print(f"[curriculum] stage {stages[k]} -> {stages[k + 1]} at {model.num_timesteps} timesteps "
              f"(success {state['history'][-1]['success_rate']:.2f})")
        save_checkpoint(model, zip_path, json_path, record(model))
    return save_checkpoint(model, zip_path, json_path, record(model))


def _state(rec: dict, n_stages: int, json_path: Path) -> dict[str, Any]:
    """The `curriculum` block of a checkpoint's json, checked (a stage of this curriculum, plain numbers)."""
    st = rec.get("curriculum")
    ok = isinstance(st, dict) and type(st.get("stage")) is int and 0 <= st["stage"] < n_stages \
        and type(st.get("stage_start", 0)) is int and isinstance(st.get("history", []), list) \
        and all(isinstance(h, dict) for h in st.get("history", [])) \
        and isinstance(st.get("wall_time_s", 0.0), (int, float))
    if not ok:
        raise ValueError(f"--resume: {json_path}: its curriculum block is not a state of this curriculum "
                         f"({n_stages} stages), got {json.dumps(st)[:120]}")
    return {k: st[k] for k in ("stage", "stage_start", "history", "wall_time_s") if k in st}


def stage_success(history: list[dict]) -> dict[str, float]:
    """The last eval success rate of every stage in `history`."""
    out: dict[str, float] = {}
    for h in history:
        out[h["stage"]] = h["success_rate"]
    return out

