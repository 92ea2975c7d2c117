"""Parallel steps per second of the default env, against its floor and MPE2.

    python scripts/bench_env.py [--steps 4000] [--runs 5] [--scenario comparison]

Prints the median over `--runs` interleaved runs of:
- env: `auv_hunt_env.parallel_env(scenario)` stepped with random actions;
- floor: the same pymunk stepping (`World.step`) and sonar sweep (`Sonar.sweep`
  for every body) on the same layout, without anything else of the env;
- mpe2: `mpe2.simple_tag_v3.parallel_env(num_adversaries=6, num_good=2,
  num_obstacles=5)` with random actions, if mpe2 is installed.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import auv_hunt_env
from auv_hunt_env.geometry import Sonar
from auv_hunt_env.sensing import ray_directions
from auv_hunt_env.world import World


def _random_actions(spaces: dict, n: int, seed: int) -> list[dict]:
    for k, space in enumerate(spaces.values()):
        space.seed(seed + k)
    return [{a: s.sample() for a, s in spaces.items()} for _ in range(n)]


def env_rate(scenario: str, steps: int, seed: int) -> float:
    env = auv_hunt_env.parallel_env(scenario, collision="penalty")
    env.reset(seed=seed)
    actions = _random_actions({a: env.action_space(a) for a in env.possible_agents}, 256, seed)
    start = time.perf_counter()
    for i in range(steps):
        if not env.agents:
            env.reset()
        env.step(actions[i % 256])
    return steps / (time.perf_counter() - start)


def floor_rate(scenario: str, steps: int, seed: int) -> float:
    env = auv_hunt_env.parallel_env(scenario, collision="penalty")
    env.reset(seed=seed)
    cfg, layout, polys = env.config, env.layout, env.polys
    world = World(cfg, layout)
    sonar = Sonar(ray_directions(cfg.n_rays), cfg.sensing_range, polys, cfg.area_size)
    rng = np.random.default_rng(seed)
    cmds = rng.uniform(-1, 1, (256, cfg.n_auvs + cfg.n_targets, 2)) * 0.7 * cfg.auv_speed
    start = time.perf_counter()
    for i in range(steps):
        c = cmds[i % 256]
        world.step(c[: cfg.n_auvs], c[cfg.n_auvs:])
        sonar.sweep(world.pos, world.obstacle_circles())
    return steps / (time.perf_counter() - start)


def mpe2_rate(steps: int, seed: int) -> float | None:
    try:
        from mpe2 import simple_tag_v3
    except ImportError:
        return None
    env = simple_tag_v3.parallel_env(num_adversaries=6, num_good=2, num_obstacles=5, max_cycles=10**9)
    env.reset(seed=seed)
    actions = _random_actions({a: env.action_space(a) for a in env.possible_agents}, 256, seed)
    start = time.perf_counter()
    for i in range(steps):
        env.step(actions[i % 256])
    return steps / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> dict[str, float | None]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=4000, help="steps per run (>= 100)")
    p.add_argument("--runs", type=int, default=5, help="interleaved runs per measurement (>= 1)")
    p.add_argument("--scenario", default="comparison", choices=sorted(auv_hunt_env.SCENARIOS))
    args = p.parse_args(argv)
    if args.steps < 100:
        p.error("--steps must be >= 100")
    if args.runs < 1:
        p.error("--runs must be >= 1")
    rates: dict[str, list[float]] = {"env": [], "floor": [], "mpe2": []}
    for run in range(args.runs):
        rates["env"].append(env_rate(args.scenario, args.steps, run))
        rates["floor"].append(floor_rate(args.scenario, args.steps, run))
        m = mpe2_rate(args.steps, run)
        if m is not None:
            rates["mpe2"].append(m)
    med = {k: (statistics.median(v) if v else None) for k, v in rates.items()}
    print(f"scenario {args.scenario}, {args.steps} steps x {args.runs} runs, median parallel steps/s:")
    print(f"  auv_hunt_env      {med['env']:9.0f}")
    print(f"  floor (pymunk+sonar only) {med['floor']:9.0f}   env/floor time ratio {med['floor'] / med['env']:.2f}"
          " (target <= 1.5)")
    if med["mpe2"] is not None:
        print(f"  mpe2 simple_tag_v3 (6 adv, 2 good, 5 obstacles) {med['mpe2']:9.0f}   "
              f"env/mpe2 {med['env'] / med['mpe2']:.1f}x (target >= 4)")
    else:
        print("  mpe2 not installed: pip install mpe2 to compare")
    return med


if __name__ == "__main__":
    main()
