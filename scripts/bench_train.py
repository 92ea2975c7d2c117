"""PPO training throughput (agent-steps/s) on our env vs SuperSuit + MPE2 simple_tag, same PPO settings.

    .venv/bin/python scripts/bench_train.py [--timesteps 24576] [--only ours|mpe2] [--vec-cls dummy|subproc]

agent-steps/s = timesteps learned / wall time of `model.learn` (every slot step is one agent step), and the same
timesteps over the time of each part: collection (`collect_rollouts`: policy forward passes, the VecEnv's step,
of which the env step `step_wait` is printed too, and the rollout buffer) and update (`train`: the PPO epochs).
Settings for both: PPO("MlpPolicy", n_steps=256, batch_size=256), 4 env copies, torch.set_num_threads(1).
Ours: baselines.learn.sb3.make_vec_env("comparison", n_envs=4) (6 AUVs -> 24 slots).
MPE2: simple_tag_v4(num_adversaries=6, num_good=2, num_obstacles=5) (simple_tag_v3 before mpe2 1.2), padded
observations, through pettingzoo_env_to_vec_env_v1 + concat_vec_envs_v1(num_vec_envs=4,
base_class="stable_baselines3") (32 slots).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time


def _timed(spent: dict, key: str, fn):
    """`fn`, adding its wall time to spent[key]."""
    def wrapper(*a, **kw):
        t = time.perf_counter()
        try:
            return fn(*a, **kw)
        finally:
            spent[key] += time.perf_counter() - t
    return wrapper


def _ppo_rate(venv, timesteps: int, seed: int | None) -> dict:
    """PPO's rates over `model.learn(timesteps)`: overall, collection (`collect_rollouts`, of which the env's
    `step_wait`) and update (`train`), each as timesteps / its wall time."""
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, seed=seed, verbose=0, device="cpu")
    spent = {"collect": 0.0, "env": 0.0, "update": 0.0}
    model.collect_rollouts = _timed(spent, "collect", model.collect_rollouts)
    model.train = _timed(spent, "update", model.train)
    model.env.step_wait = _timed(spent, "env", model.env.step_wait)
    t = time.perf_counter()
    model.learn(timesteps)
    wall = time.perf_counter() - t
    n = model.num_timesteps
    return {"agent_steps_per_s": n / wall, "wall_s": wall, "timesteps": n,
            "collect_steps_per_s": n / spent["collect"], "collect_s": spent["collect"], "env_s": spent["env"],
            "update_steps_per_s": n / spent["update"], "update_s": spent["update"]}


def bench_ours(timesteps: int, seed: int, vec_cls: str | None) -> dict:
    from baselines.learn.sb3 import make_vec_env

    venv = make_vec_env("comparison", n_envs=4, seed=seed, vec_cls=vec_cls)
    try:
        rates = _ppo_rate(venv, timesteps, seed)
    finally:
        venv.close()
    return {"env": f"auv_hunt comparison ({venv.num_envs} slots, vec_cls={vec_cls or 'dummy'})", **rates}


def simple_tag():
    """(module, name): mpe2's `simple_tag_v4` (renamed in mpe2 1.2), else `simple_tag_v3`."""
    for name in ("simple_tag_v4", "simple_tag_v3"):
        try:
            return importlib.import_module(f"mpe2.{name}"), name
        except ImportError:
            continue
    raise ImportError("mpe2 has neither simple_tag_v4 nor simple_tag_v3: pip install mpe2")


def bench_mpe2(timesteps: int, seed: int) -> dict:
    import supersuit as ss

    simple_tag_mod, tag_name = simple_tag()
    env = simple_tag_mod.parallel_env(num_adversaries=6, num_good=2, num_obstacles=5, max_cycles=25)
    env = ss.pad_observations_v0(env)  # adversaries and good agents see differently sized vectors
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    venv = ss.concat_vec_envs_v1(venv, 4, num_cpus=0, base_class="stable_baselines3")
    try:
        rates = _ppo_rate(venv, timesteps, None)  # SuperSuit 3.11's ConcatVecEnv has no seed()
    finally:
        venv.close()
    return {"env": f"mpe2 {tag_name} 6 adv + 2 good + 5 obstacles ({venv.num_envs} slots, SuperSuit)", **rates}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timesteps", type=int, default=24_576,
                    help="timesteps per benchmark (default 24576, about 30 s for ours; more for steadier figures)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", choices=["ours", "mpe2"], default=None)
    ap.add_argument("--vec-cls", choices=["dummy", "subproc"], default="dummy")
    ap.add_argument("--json", default=None, help="also write the results to this json file")
    args = ap.parse_args(argv)
    if args.timesteps < 1:
        ap.error(f"--timesteps must be >= 1, got {args.timesteps}")
    from auv_hunt_env.extras import require

    require("stable_baselines3", "bench_train.py")  # the one-line message if the train extra is missing
    torch = require("torch", "bench_train.py")
    torch.set_num_threads(1)
    results = []
    if args.only in (None, "ours"):
        results.append(bench_ours(args.timesteps, args.seed, args.vec_cls))
    if args.only in (None, "mpe2"):
        results.append(bench_mpe2(args.timesteps, args.seed))
    for r in results:
        print(f"{r['env']}: {r['agent_steps_per_s']:,.0f} agent-steps/s ({r['timesteps']} steps in "
              f"{r['wall_s']:.1f} s); collection {r['collect_steps_per_s']:,.0f}/s ({r['collect_s']:.1f} s, of "
              f"which env step {r['env_s']:.1f} s), update {r['update_steps_per_s']:,.0f}/s ({r['update_s']:.1f} s), "
              f"other {r['wall_s'] - r['collect_s'] - r['update_s']:.1f} s (first reset, logger)")
    if len(results) == 2:
        ours, mpe = results
        print("ratio ours / mpe2: " + ", ".join(f"{k} {ours[f'{k}_steps_per_s'] / mpe[f'{k}_steps_per_s']:.2f}"
                                                for k in ("agent", "collect", "update")))
    if args.json:
        from baselines.bench.atomic import write_json

        write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
