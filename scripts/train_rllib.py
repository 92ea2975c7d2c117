"""Multi-agent PPO for the pursuers with Ray RLlib (new API stack): one policy shared by every AUV.

    pip install -e ".[rllib]"          # in its own venv: ray[rllib] 2.60 pins gymnasium 1.2.2
    python scripts/train_rllib.py --scenario hunt_corners --iterations 50 --out runs/rllib_hunt_corners
    python scripts/train_rllib.py ... --resume --trust-model-code   continue OUT/checkpoint up to --iterations
    python scripts/train_rllib.py ... --address auto --env-runners 8   on a running Ray cluster (`ray start --head`)
    python scripts/benchmark.py --scenario hunt_corners --policies ipf,rllib:runs/rllib_hunt_corners

Each iteration samples --batch-size env steps (x the number of AUVs agent steps), runs --epochs PPO epochs and
then writes, atomically:
  OUT/checkpoint/      Algorithm.save_to_path (written to a temp dir, then renamed), with history.json
  OUT/policy.pt/.json  the shared module's actor as a torch state_dict + json (no pickle; loads without Ray:
                       baselines.learn.rllib.policy.RLlibPolicy, `rllib:OUT` in scripts/benchmark.py)
  OUT/progress.json    per iteration: success rate, episodes, return, env/agent steps, agent-steps/s
  OUT/curve.png        success rate per iteration
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from baselines.bench.atomic import current_umask, fsync_dir, write_json
from baselines.bench.spec import parse_overrides

RUN_KEYS = ("scenario", "overrides", "seed", "batch_size", "minibatch_size", "epochs", "lr", "hiddens")


def save_checkpoint(algo, out: Path, history: list[dict]) -> Path:
    """`algo.save_to_path` into a temp dir beside OUT/checkpoint, then swap it in by renames: a kill at any
    point leaves either the previous or the new checkpoint whole (`recover_checkpoint` picks it up)."""
    tmp = Path(tempfile.mkdtemp(prefix=".checkpoint.tmp.", dir=out))
    try:
        os.chmod(tmp, 0o777 & ~current_umask())  # mkdtemp makes it 0700
        algo.save_to_path(str(tmp))
        write_json(tmp / "history.json", history)
        final, old = out / "checkpoint", out / ".checkpoint.old"
        if old.exists():
            shutil.rmtree(old)
        if final.exists():
            os.rename(final, old)
        os.rename(tmp, final)
        fsync_dir(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)
    return final


def recover_checkpoint(out: Path) -> Path | None:
    """OUT/checkpoint after an interrupted swap (restores .checkpoint.old; drops temp dirs), or None."""
    final, old = out / "checkpoint", out / ".checkpoint.old"
    for tmp in out.glob(".checkpoint.tmp.*"):
        shutil.rmtree(tmp, ignore_errors=True)
    if not final.exists() and old.exists():
        os.rename(old, final)
    elif old.exists():
        shutil.rmtree(old, ignore_errors=True)
    return final if (final / "history.json").exists() else None


def summarize(result: dict, iteration: int, agents: int) -> dict[str, Any]:
    """One progress row from an RLlib result dict."""
    er = result.get("env_runners", {}) or {}
    hunt = er.get("hunt", {}) or {}
    episodes = int(hunt.get("episodes", 0) or 0)
    successes = int(hunt.get("successes", 0) or 0)
    env_steps = int(er.get("num_env_steps_sampled", 0) or 0)
    per_agent = er.get("num_agent_steps_sampled")
    agent_steps = int(sum(per_agent.values())) if isinstance(per_agent, dict) else env_steps * agents
    wall = float(result.get("time_this_iter_s", 0.0) or 0.0)

    def f(x):
        return None if x is None or (isinstance(x, float) and x != x) else float(x)

    return {
        "iteration": iteration, "episodes": episodes, "successes": successes,
        "success_rate": successes / episodes if episodes else None,
        "captures_mean": f(hunt.get("captures")), "hunting_time_s_mean": f(hunt.get("hunting_time_s")),
        "collisions_mean": f(hunt.get("collisions")), "breakdowns_mean": f(hunt.get("breakdowns")),
        "episode_return_mean": f(er.get("episode_return_mean")),
        "env_steps": env_steps, "agent_steps": agent_steps,
        "env_steps_lifetime": int(er.get("num_env_steps_sampled_lifetime", 0) or 0),
        "time_s": wall, "agent_steps_per_s": agent_steps / wall if wall > 0 else None,
    }


def plot_curve(history: list[dict], path: Path, title: str) -> None:
    from baselines.bench.figures import success_curve_figure

    lines = []
    pts = [(h["iteration"], h["success_rate"]) for h in history if h["success_rate"] is not None]
    if pts:
        lines.append((*zip(*pts), "o-", {"ms": 3, "alpha": 0.6, "label": "the iteration's episodes"}))
    if len(history) >= 5:  # pooled over a sliding window of 5 iterations
        xs, ys = [], []
        for i in range(4, len(history)):
            win = history[i - 4:i + 1]
            n = sum(h["episodes"] for h in win)
            if n:
                xs.append(history[i]["iteration"])
                ys.append(sum(h["successes"] for h in win) / n)
        lines.append((xs, ys, "-", {"lw": 2, "label": "pooled over 5 iterations"}))
    success_curve_figure(lines, path, title, "iteration", "success rate (training episodes)", legend_fontsize=8)


def main(argv: list[str] | None = None) -> int:
    import auv_hunt_env

    scenarios = sorted(auv_hunt_env.SCENARIOS) + sorted(auv_hunt_env.TRAINING_SCENARIOS)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="hunt_corners", choices=scenarios)
    ap.add_argument("--iterations", type=int, default=50, help="total training iterations (>= 1)")
    ap.add_argument("--out", default=None, type=os.path.expanduser, help="run directory (default runs/rllib_SCENARIO)")
    ap.add_argument("--resume", action="store_true",
                    help="continue from OUT/checkpoint (the run of OUT/run.json; needs --trust-model-code)")
    ap.add_argument("--trust-model-code", action="store_true",
                    help="--resume restores OUT/checkpoint, whose pickled state runs code stored in it (only for "
                         "your own runs)")
    ap.add_argument("--address", default=None, help="Ray cluster address (e.g. auto, or HOST:6379); default: local")
    ap.add_argument("--env-runners", type=int, default=0,
                    help="remote env runners (0: sample in the driver process, best on 2 cores)")
    ap.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray instance (no --address)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--batch-size", type=int, default=1024, help="env steps per iteration (>= 16)")
    ap.add_argument("--minibatch-size", type=int, default=256)
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--hiddens", default="64,64", help="MLP hidden sizes, comma-separated")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE", help="HuntConfig override (repeatable)")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)

    try:
        if not isinstance(a.iterations, int) or a.iterations < 1:
            raise ValueError(f"--iterations must be >= 1, got {a.iterations}")
        if a.num_cpus is not None and a.num_cpus < 1:
            raise ValueError(f"--num-cpus must be >= 1, got {a.num_cpus}")
        try:
            hiddens = tuple(int(h) for h in a.hiddens.split(",") if h.strip())
        except ValueError:
            raise ValueError(f"--hiddens must be comma-separated integers, got {a.hiddens!r}") from None
        run = {"scenario": a.scenario, "overrides": parse_overrides(a.set), "seed": a.seed,
               "batch_size": a.batch_size, "minibatch_size": a.minibatch_size, "epochs": a.epochs, "lr": a.lr,
               "hiddens": list(hiddens)}
        # absolute from here on: Ray's save_to_path takes a relative path for a URI without a scheme
        out = Path(a.out or f"runs/rllib_{a.scenario}").expanduser().resolve()
        if a.resume and (out / "checkpoint").exists() and not a.trust_model_code:
            raise ValueError(f"--resume restores {out / 'checkpoint'}, an RLlib checkpoint whose state files are "
                             "pickles: restoring it runs code stored there; pass --trust-model-code if it is your "
                             "own run (or train afresh into another --out)")
        if a.resume and (out / "checkpoint").exists() and not (out / "run.json").exists():
            raise ValueError(f"--resume: {out} has a checkpoint but no run.json naming the run it belongs to")
        if a.resume and (out / "run.json").exists():
            saved = json.loads((out / "run.json").read_text())
            as_saved = json.loads(json.dumps(run, default=str))  # tuples as the lists run.json holds
            for key in RUN_KEYS:  # an explicit flag that differs from the run being resumed is an error
                if saved.get(key) != as_saved[key] and _given(argv, key):
                    raise ValueError(f"--resume: {out} was trained with {key}={saved.get(key)!r}, got {run[key]!r}")
            run = {k: saved.get(k, run[k]) for k in RUN_KEYS}
        from baselines.learn.rllib import training as rllib

        cfg = rllib.hunt_config({"scenario": run["scenario"], "overrides": run["overrides"]})
        config = rllib.ppo_config(run["scenario"], run["overrides"], seed=run["seed"], env_runners=a.env_runners,
                                  train_batch_size=run["batch_size"], minibatch_size=run["minibatch_size"],
                                  num_epochs=run["epochs"], lr=run["lr"], hiddens=tuple(run["hiddens"]))
    except ValueError as e:
        ap.error(str(e))

    import ray
    import torch
    from tqdm import tqdm

    torch.set_num_threads(1)
    out.mkdir(parents=True, exist_ok=True)
    if a.address:
        ray.init(address=a.address, logging_level="ERROR", log_to_driver=False)
    else:
        # address="local": always a new local instance, even where `ray start` left a cluster behind
        ray.init(address="local", num_cpus=a.num_cpus, include_dashboard=False, logging_level="ERROR",
                 log_to_driver=False, object_store_memory=256 * 1024**2)
    try:
        rllib.register()
        t_build = time.perf_counter()
        algo = config.build_algo()
        history: list[dict] = []
        ckpt = recover_checkpoint(out) if a.resume else None
        if ckpt is not None:
            algo.restore_from_path(str(ckpt))
            history = json.loads((ckpt / "history.json").read_text())
            print(f"[train_rllib] resuming {ckpt} at iteration {len(history)}")
        elif a.resume:
            print(f"[train_rllib] --resume: no checkpoint in {out}; starting fresh")
        write_json(out / "run.json", run)
        build_s = time.perf_counter() - t_build
        meta = {"train": {**run, "algo": "PPO", "library": f"ray[rllib]=={ray.__version__}",
                          "torch": torch.__version__, "env_runners": a.env_runners}}
        bar = tqdm(total=a.iterations, initial=len(history), unit="it", disable=a.no_progress,
                   desc=f"PPO {run['scenario']}")
        t0 = time.perf_counter()
        while len(history) < a.iterations:
            result = algo.train()
            row = summarize(result, len(history) + 1, cfg.n_auvs)
            history.append(row)
            save_checkpoint(algo, out, history)
            rllib.export_policy(algo, out, config=cfg, meta={**meta, "iterations": len(history),
                                                            "env_steps": row["env_steps_lifetime"]})
            write_json(out / "progress.json", {"run": run, "history": history})
            plot_curve(history, out / "curve.png", f"RLlib PPO pursuers on {run['scenario']}")
            sr = "-" if row["success_rate"] is None else f"{row['success_rate']:.2f}"
            bar.set_postfix_str(f"success {sr} ({row['episodes']} ep), "
                                f"{row['agent_steps_per_s'] or 0:,.0f} agent-steps/s")
            bar.update(1)
        bar.close()
        wall = time.perf_counter() - t0
    finally:
        ray.shutdown()
    last = history[-1]
    steps = sum(h["agent_steps"] for h in history)
    print(f"[train_rllib] {len(history)} iterations ({build_s:.1f} s to build); this run {wall:.0f} s; "
          f"last iteration success {last['success_rate']} over {last['episodes']} episodes, "
          f"{last['agent_steps_per_s'] or 0:,.0f} agent-steps/s; {steps} agent steps in all -> {out}/policy.pt")
    return 0


def _given(argv: list[str] | None, key: str) -> bool:
    """Whether the flag for run key `key` was passed explicitly."""
    flags = {"scenario": "--scenario", "overrides": "--set", "seed": "--seed", "batch_size": "--batch-size",
             "minibatch_size": "--minibatch-size", "epochs": "--epochs", "lr": "--lr", "hiddens": "--hiddens"}
    args = sys.argv[1:] if argv is None else argv
    return any(x == flags[key] or x.startswith(flags[key] + "=") for x in args)


if __name__ == "__main__":
    sys.exit(main())
