"""Parallel steps per second of the default env, against its floor and MPE2.

    python scripts/bench_env.py [--steps 4000] [--runs 5] [--scenario comparison]

Prints the median over `--runs` interleaved runs of:
- env: `auv_hunt_env.parallel_env(scenario)` stepped with random actions;
- floor: the same pymunk stepping (`World.step`, replaying the velocity
  commands the env gave its world in that run) and sonar sweep (`Sonar.sweep`
  for every body) on the same layout, without anything else of the env;
- mpe2: `mpe2.simple_tag_v3.parallel_env(num_adversaries=6, num_good=2,
  num_obstacles=5)` with random actions, if mpe2 is installed.
"""

from __future__ import annotations

import argparse
import statistics
import time

import auv_hunt_env
from auv_hunt_env.geometry import Sonar
from auv_hunt_env.sensing import ray_directions
from auv_hunt_env.world import World


def _random_actions(spaces: dict, n: int, seed: int) -> list[dict]:
    for k, space in enumerate(spaces.values()):
        space.seed(seed + k)
    return [{a: s.sample() for a, s in spaces.items()} for _ in range(n)]


def env_rate(scenario: str, steps: int, seed: int) -> tuple[float, list]:
    """Steps/s of the env with random actions, and the (layout, commands) of each
    episode its world ran, for the floor to replay."""
    env = auv_hunt_env.parallel_env(scenario, collision="penalty")
    env.reset(seed=seed)
    actions = _random_actions({a: env.action_space(a) for a in env.possible_agents}, 256, seed)
    episodes = [(env.layout, [])]
    real_step = World.step

    def recording_step(world, auv_cmd, target_cmd):
        episodes[-1][1].append((auv_cmd, target_cmd))
        return real_step(world, auv_cmd, target_cmd)

    start = time.perf_counter()
    for i in range(steps):
        if not env.agents:
            env.reset()
        env.step(actions[i % 256])
    rate = steps / (time.perf_counter() - start)
    env.reset(seed=seed)  # the same run again, recording what the world was asked to do (untimed)
    World.step = recording_step
    try:
        for i in range(steps):
            if not env.agents:
                env.reset()
                episodes.append((env.layout, []))
            env.step(actions[i % 256])
    finally:
        World.step = real_step
    return rate, episodes


def floor_rate(config, episodes: list) -> float:
    """Steps/s of `World.step` replaying the recorded commands plus one sonar sweep per step."""
    elapsed, steps = 0.0, 0
    for layout, commands in episodes:
        world = World(config, layout)
        sonar = Sonar(ray_directions(config.n_rays), config.sensing_range, layout.polys, config.area_size)
        start = time.perf_counter()
        for auv_cmd, target_cmd in commands:
            world.step(auv_cmd, target_cmd)
            sonar.sweep(world.pos, world.obstacle_circles())
        elapsed += time.perf_counter() - start
        steps += len(commands)
    return steps / elapsed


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
        rate, episodes = env_rate(args.scenario, args.steps, run)
        rates["env"].append(rate)
        rates["floor"].append(floor_rate(auv_hunt_env.parallel_env(args.scenario, collision="penalty").config,
                                         episodes))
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
