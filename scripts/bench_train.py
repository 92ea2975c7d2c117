"""PPO training throughput (agent-steps/s) on our env vs SuperSuit + MPE2 simple_tag, same PPO settings.

    .venv/bin/python scripts/bench_train.py [--timesteps 49152] [--only ours|mpe2] [--vec-cls dummy|subproc]

agent-steps/s = timesteps learned / wall time of `model.learn` (every slot step is one agent step).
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


def _ppo_rate(venv, timesteps: int, seed: int | None) -> tuple[float, float, int]:
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, seed=seed, verbose=0, device="cpu")
    t = time.perf_counter()
    model.learn(timesteps)
    wall = time.perf_counter() - t
    return model.num_timesteps / wall, wall, model.num_timesteps


def bench_ours(timesteps: int, seed: int, vec_cls: str | None) -> dict:
    from baselines.learn.sb3 import make_vec_env

    venv = make_vec_env("comparison", n_envs=4, seed=seed, vec_cls=vec_cls)
    try:
        rate, wall, n = _ppo_rate(venv, timesteps, seed)
    finally:
        venv.close()
    return {"env": f"auv_hunt comparison ({venv.num_envs} slots, vec_cls={vec_cls or 'dummy'})",
            "agent_steps_per_s": rate, "wall_s": wall, "timesteps": n}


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
        rate, wall, n = _ppo_rate(venv, timesteps, None)  # SuperSuit 3.11's ConcatVecEnv has no seed()
    finally:
        venv.close()
    return {"env": f"mpe2 {tag_name} 6 adv + 2 good + 5 obstacles ({venv.num_envs} slots, SuperSuit)",
            "agent_steps_per_s": rate, "wall_s": wall, "timesteps": n}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timesteps", type=int, default=49_152, help="timesteps per benchmark (default 49152)")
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
        print(f"{r['env']}: {r['agent_steps_per_s']:,.0f} agent-steps/s "
              f"({r['timesteps']} steps in {r['wall_s']:.1f} s)")
    if len(results) == 2:
        print(f"ratio ours / mpe2: {results[0]['agent_steps_per_s'] / results[1]['agent_steps_per_s']:.2f}")
    if args.json:
        from baselines.bench.atomic import write_json

        write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
