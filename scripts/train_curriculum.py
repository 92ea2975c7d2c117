"""Learned pursuers for the paper's scenarios: IPF demonstrations -> behaviour cloning -> DAgger -> PPO through
the curriculum `auv_hunt_env.CURRICULUM` (cur1_open50 ... cur5_comparison), one observation size throughout.

    python scripts/train_curriculum.py --out models/ppo_pursuers_comparison --recurrent \\
        --demo-episodes 30 --dagger-rounds 2 --timesteps 3000000
    ... same command again (or with --resume): continues where it stopped (every phase is checkpointed)
    python scripts/train_curriculum.py --out models/NAME --no-imitation ...   PPO from scratch through the curriculum
    models/ppo_pursuers_comparison.zip: --features (baselines.learn.sb3.features) --teacher MARKOV_IPF ..., the exact
    command in models/README.md

Phases (each skipped when its output exists, so rerunning the command resumes):
  1. demos    NAME_demos/STAGE.npz: IPF episodes of each stage, seeds 100000 + 1000 k + e, in --workers processes
  2. bc       NAME_bc.pth (+ NAME_bc.json: arch, losses): cloned policy (SB3 MlpPolicy or sb3-contrib LSTM);
              evaluated on the last stage after BC and after each DAgger round (NAME_imitation.png)
  3. dagger   NAME_demos/dagger_R.npz, NAME_bc.pth retrained: the learner drives (collision="penalty"), IPF in
              shadow mode labels every step (fed the learner's trajectory)
  4. ppo      NAME.zip / NAME.json / NAME_curve.png: PPO (RecurrentPPO with --recurrent) from the cloned
              weights through the curriculum, advanced on eval success (baselines.learn.sb3.curriculum)
Weights are saved as torch state dicts and loaded with torch.load(weights_only=True); OUT.zip is resumed from its
weights only, after OUT.json is checked to be this run's (--trust-model-code: the full SB3 object, running code
stored in the file).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path


def _save_npz(path: Path, demos: dict) -> None:
    import numpy as np

    tmp = path.with_name(path.name + ".tmp.npz")
    from baselines.learn.sb3.imitation import ARRAYS

    arrays = {k: demos[k] for k in ARRAYS}
    np.savez(tmp, **arrays, seeds=np.asarray(demos["seeds"]),
             stats=np.asarray(json.dumps(demos["stats"])))
    os.replace(tmp, path)


def _load_npz(path: Path) -> dict:
    import numpy as np

    z = np.load(path, allow_pickle=False)
    from baselines.learn.sb3.imitation import ARRAYS

    d = {k: z[k] for k in ARRAYS}
    d["seeds"] = z["seeds"].tolist()
    d["stats"] = json.loads(str(z["stats"]))
    return d


def _save_policy(policy, path: Path, meta: dict) -> None:
    import torch

    from baselines.bench.atomic import write_json

    tmp = path.with_name(path.name + ".tmp")
    torch.save(policy.state_dict(), tmp)
    os.replace(tmp, path)
    write_json(path.with_suffix(".json"), meta)


def _load_policy(policy, path: Path) -> None:
    """The cloned weights NAME_bc.pth into `policy` (read once, capped, tensors only; a mismatch names the file)."""
    from baselines.learn.modelfile import read
    from baselines.learn.sb3.weights import state_dict

    try:
        policy.load_state_dict(state_dict(read(path), str(path)))
    except RuntimeError as e:
        raise ValueError(f"{path}: its weights do not fit this run's network ({str(e).splitlines()[0]}); remove it "
                         "to clone again") from None


def plot_imitation(phases: dict, path: Path, stage: str) -> None:
    """Eval success of the clone after BC and after each DAgger round, against its training samples."""
    from baselines.bench.figures import success_curve_figure

    done = [(p["samples"], p["eval"]["success_rate"]) for p in phases.values() if "eval" in p]  # bc, daggerR
    xs, ys = zip(*done) if done else ((), ())
    success_curve_figure([(xs, ys, "o-", {"label": "BC, then one point per DAgger round"})], path,
                         f"{path.stem}: the clone on {stage}", "training samples (teacher labels)",
                         "eval success rate", legend_fontsize=7)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, type=os.path.expanduser, help="models/NAME")
    ap.add_argument("--recurrent", action="store_true", help="LSTM policy (sb3-contrib RecurrentPPO)")
    ap.add_argument("--no-imitation", action="store_true", help="skip demos/BC/DAgger: PPO from scratch")
    ap.add_argument("--teacher", default="ipf", help="NAME[key=value;...]; NAME_markov resets its state every step "
                    "(baselines.learn.sb3.imitation.MARKOV_IPF)")
    ap.add_argument("--shuffle-velocity", action="store_true",
                    help="permute the own-velocity inputs across each BC batch (against the copycat shortcut)")
    ap.add_argument("--augment-symmetry", action="store_true",
                    help="BC sees each sample through one of the square's 8 symmetries (baselines.learn.sb3.symmetry)")
    ap.add_argument("--features", action="store_true",
                    help="egocentric feature extractor in front of the MLP (baselines.learn.sb3.features; one area "
                         "size)")
    ap.add_argument("--demo-stages", default="cur1_open50,cur2_obst70,cur3_two90,cur5_comparison")
    ap.add_argument("--demo-episodes", type=int, default=30, help="IPF episodes per demo stage")
    ap.add_argument("--demo-stride", type=int, default=1, help="BC keeps every N-th teacher step (and every step "
                    "within 3 m of an obstacle); DAgger's steps are all kept")
    ap.add_argument("--bc-epochs", type=int, default=4)
    ap.add_argument("--seq-len", type=int, default=64, help="BC window of the LSTM (steps)")
    ap.add_argument("--dagger-rounds", type=int, default=2)
    ap.add_argument("--dagger-episodes", type=int, default=12, help="learner-driven episodes per stage and round")
    ap.add_argument("--dagger-stages", default="cur3_two90,cur5_comparison")
    ap.add_argument("--stages", default=None, help="curriculum stages for PPO (default auv_hunt_env.CURRICULUM)")
    ap.add_argument("--timesteps", type=int, default=3_000_000, help="PPO agent-steps in total")
    ap.add_argument("--stage-timesteps", type=int, default=400_000)
    ap.add_argument("--advance-at", type=float, default=0.7)
    ap.add_argument("--eval-every", type=int, default=50_000)
    ap.add_argument("--eval-episodes", type=int, default=10)
    ap.add_argument("--gamma", type=float, default=None, help="PPO's discount (default from the longest stage: "
                    "1 - 4 / max_cycles, 0.999 for cur5_comparison's 4000 steps; also the stages' shaping_gamma)")
    ap.add_argument("--gae-lambda", type=float, default=None,
                    help="default 1 - 20 / max_cycles of the longest stage within [0.95, 0.98]")
    ap.add_argument("--n-steps", type=int, default=None,
                    help="PPO rollout steps per slot (default: about 4096 samples, a multiple of --batch-size)")
    ap.add_argument("--batch-size", type=int, default=None, help="PPO minibatch size (default 512)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resume", action="store_true", help="(the default behaviour: finished phases are skipped; "
                    "OUT.zip continues from its weights after its json is checked to be this run's)")
    ap.add_argument("--trust-model-code", action="store_true",
                    help="resume OUT.zip as the full SB3 object, which runs code stored in the file (only for your "
                         "own files; default: weights, optimizer state and counters only)")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if a.demo_stride < 1:
        ap.error(f"--demo-stride must be an integer >= 1, got {a.demo_stride}")
    from baselines.learn.defaults import validate_hyper

    try:
        hyper = validate_hyper(dict(gamma=a.gamma, gae_lambda=a.gae_lambda, n_steps=a.n_steps,
                                    batch_size=a.batch_size), "ppo")
    except ValueError as e:
        ap.error(str(e))

    import numpy as np
    import torch

    import auv_hunt_env
    from baselines.bench.atomic import write_json
    from baselines.learn.sb3 import imitation as I
    from baselines.learn.sb3.curriculum import EVAL_SEED, extractor_kwargs, train_curriculum
    from baselines.learn.sb3.policy import evaluate, model_paths

    torch.set_num_threads(1)
    zip_path, _ = model_paths(a.out)
    zip_path.parent.mkdir(parents=True, exist_ok=True)
    stem = zip_path.with_suffix("")
    log_path = stem.with_name(stem.name + "_pipeline.json")
    log = json.loads(log_path.read_text()) if log_path.exists() else {"phases": {}, "command": sys.argv}
    t_start = time.perf_counter()
    wall0 = log.get("wall_time_s", 0.0)

    def save_log() -> None:
        log["wall_time_s"] = wall0 + time.perf_counter() - t_start
        write_json(log_path, log)

    stages = tuple(a.stages.split(",")) if a.stages else auv_hunt_env.CURRICULUM
    final_cfg = auv_hunt_env.make_scenario(stages[-1])

    def phase_eval(phase: str) -> None:
        """The clone's team on the last stage right after `phase`; redraws NAME_imitation.png."""
        from baselines.learn.sb3.policy import LearnedPolicy

        torch.set_num_threads(1)
        log["phases"][phase]["eval"] = evaluate(final_cfg, "pursuers", LearnedPolicy(policy),
                                                episodes=a.eval_episodes, seed=EVAL_SEED)
        torch.set_num_threads(max(1, a.workers))
        save_log()
        plot_imitation(log["phases"], stem.with_name(stem.name + "_imitation.png"), stages[-1])
        print(f"[{phase} eval] {log['phases'][phase]['eval']}", flush=True)

    if a.features:
        try:
            extractor_kwargs(stages)
        except ValueError as e:
            ap.error(f"--features: {e}")
    policy = None
    if not a.no_imitation:
        demo_dir = stem.with_name(stem.name + "_demos")
        demo_dir.mkdir(exist_ok=True)
        sets = []
        for k, st in enumerate(a.demo_stages.split(",")):
            p = demo_dir / f"{st}.npz"
            if not p.exists():
                t = time.perf_counter()
                d = I.collect(st, a.demo_episodes, seed=I.DEMO_SEED + 1000 * k, workers=a.workers,
                              teacher=a.teacher, progress=not a.no_progress)
                _save_npz(p, d)
                log["phases"][f"demos/{st}"] = {"episodes": a.demo_episodes, "samples": len(d["obs"]),
                                                "teacher_success": float(np.mean([s["success"] for s in d["stats"]])),
                                                "seconds": time.perf_counter() - t}
                save_log()
                print(f"[demos] {st}: {len(d['obs'])} samples in {time.perf_counter() - t:.0f} s", flush=True)
            sets.append(p)
        policy = I.new_policy(final_cfg, recurrent=a.recurrent, seed=a.seed, features=a.features)
        layout = auv_hunt_env.ObservationLayout("pursuers", final_cfg)
        shuffle = layout.parts["velocity"][0] if a.shuffle_velocity else None
        augment = None
        if a.augment_symmetry:
            from baselines.learn.sb3.symmetry import Symmetries

            augment = Symmetries(layout)
        bc_path = stem.with_name(stem.name + "_bc.pth")
        meta = {"recurrent": a.recurrent, "net_arch": [256, 256], "lstm": 64 if a.recurrent else None,
                "features": a.features}
        done_rounds = log.get("dagger_done", -1)
        if not bc_path.exists() or done_rounds + 1 < a.dagger_rounds:  # the demonstrations are needed
            sets = [I.thin(_load_npz(p), a.demo_stride, layout.parts["sonar"][0], final_cfg.sensing_range)
                    for p in sets]
        torch.set_num_threads(max(1, a.workers))  # BC; PPO and the demo workers use one thread each
        if bc_path.exists():
            _load_policy(policy, bc_path)
        else:
            demos = I.merge(*sets)
            t = time.perf_counter()
            h = I.bc_train(policy, demos, epochs=a.bc_epochs, seq_len=a.seq_len, shuffle_columns=shuffle,
                           augment=augment,
                           value_targets=I.discounted_returns(demos), seed=a.seed, progress=not a.no_progress)
            _save_policy(policy, bc_path, meta | {"history": h})
            log["phases"]["bc"] = {"samples": len(demos["obs"]), "seconds": time.perf_counter() - t, **h}
            log["dagger_done"] = done_rounds = -1
            save_log()
            print(f"[bc] {len(demos['obs'])} samples, val mse {h['val_mse']} in {time.perf_counter() - t:.0f} s",
                  flush=True)
            phase_eval("bc")
        for r in range(done_rounds + 1, a.dagger_rounds):
            t = time.perf_counter()
            new = []
            for k, st in enumerate(a.dagger_stages.split(",")):
                p = demo_dir / f"dagger{r}_{st}.npz"
                if not p.exists():
                    d = I.collect(st, a.dagger_episodes, seed=I.DEMO_SEED + 50_000 + 1000 * (10 * r + k),
                                  workers=a.workers, teacher=a.teacher, learner=I.policy_state(policy),
                                  progress=not a.no_progress)
                    _save_npz(p, d)
                    log["phases"][f"dagger{r}/{st}"] = {
                        "samples": len(d["obs"]), "learner_success_penalty": float(np.mean(
                            [s["success"] for s in d["stats"]])),
                        "learner_collisions": float(np.mean([s["collisions"] for s in d["stats"]]))}
                    save_log()
                new.append(_load_npz(p))
            sets += new
            demos = I.merge(*sets)
            h = I.bc_train(policy, demos, epochs=max(1, a.bc_epochs // 2), seq_len=a.seq_len, lr=5e-4,
                           shuffle_columns=shuffle, augment=augment,
                           value_targets=I.discounted_returns(demos), seed=a.seed + r + 1,
                           progress=not a.no_progress)
            _save_policy(policy, bc_path, meta | {"history": h, "dagger_rounds": r + 1})
            log["phases"][f"dagger{r}"] = {"samples": len(demos["obs"]), "seconds": time.perf_counter() - t, **h}
            log["dagger_done"] = r
            save_log()
            print(f"[dagger {r}] {len(demos['obs'])} samples, val mse {h['val_mse']}", flush=True)
            phase_eval(f"dagger{r}")
        torch.set_num_threads(1)
        if "bc_eval" not in log:
            from baselines.learn.sb3.policy import LearnedPolicy

            # on the last stage, the clone's last phase (the weights in NAME_bc.pth) was evaluated already
            rounds = log.get("dagger_done", -1)
            last = log["phases"].get(f"dagger{rounds}" if rounds >= 0 else "bc", {})
            res = {}
            for st in dict.fromkeys((stages[0], stages[-1])):
                same = st == stages[-1] and last.get("eval", {}).get("episodes") == a.eval_episodes
                res[st] = last["eval"] if same else evaluate(
                    auv_hunt_env.make_scenario(st), "pursuers", LearnedPolicy(policy), episodes=a.eval_episodes,
                    seed=EVAL_SEED)
            log["bc_eval"] = res
            save_log()
            print(f"[bc eval] {res}", flush=True)
    try:
        rec = train_curriculum(str(zip_path), stages=stages, timesteps=a.timesteps, stage_timesteps=a.stage_timesteps,
                               advance_at=a.advance_at, eval_every=a.eval_every, eval_episodes=a.eval_episodes,
                               seed=a.seed, recurrent=a.recurrent, init_policy=policy, features=a.features,
                               resume=zip_path.exists(), progress=not a.no_progress,
                               trust_model_code=a.trust_model_code,
                               hyper=hyper,
                               extra={"command": "python scripts/train_curriculum.py " + " ".join(sys.argv[1:]),
                                      "imitation": not a.no_imitation})
    except ValueError as e:  # e.g. --resume of another run's checkpoint: one line, nothing written
        ap.error(str(e))
    log["phases"]["ppo"] = {"timesteps": rec["timesteps_done"], "wall_time_s": rec["wall_time_s"]}
    save_log()
    last = rec["history"][-1]
    print(f"[train_curriculum] done: {rec['timesteps_done']} timesteps; last eval ({last['stage']}) "
          f"success_rate={last['success_rate']:.3f} -> {zip_path}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
