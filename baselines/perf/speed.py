"""Speed of the default env: parallel steps/s against its floor and MPE2, AEC cycles/s, the first run's
compile time and the env-only install size.

    python scripts/bench_env.py [--steps 4000] [--runs 5] [--scenario comparison] [--cold env|ipf|both|none]
                                [--cold-kernels] [--aec-seconds 2] [--install-size]

Prints the median over `--runs` interleaved runs of:
- env: `auv_hunt_env.parallel_env(scenario)` stepped with random actions;
- floor: the same pymunk stepping (`World.step`, replaying the velocity
  commands the env gave its world in that run) and sonar sweep (`Sonar.sweep`
  for every body) on the same layout, without anything else of the env,
  timed in blocks alternating with the env's so both see the same load;
- mpe2: `mpe2.simple_tag_v4.parallel_env(num_adversaries=6, num_good=2,
  num_obstacles=5)` (`simple_tag_v3` before mpe2 1.2) with random actions, if mpe2 is installed;
- AEC cycles/s of `auv_hunt_env.env(scenario)` and of MPE2's `simple_tag.env(...)`, with the loop of
  PettingZoo's `performance_benchmark` (random actions, `agent_iter(num_agents)` per cycle, reset when all
  are done) for `--aec-seconds` each.
Then, once:
- cold start (`--cold`): a new process with an empty numba cache (`NUMBA_CACHE_DIR` in a temporary
  folder, as on the first run after installing) that imports auv_hunt_env, makes the default env, resets
  it and takes 100 random steps ("env"), and/or plays a first IPF episode of 400 steps on `one_target`
  ("ipf"); wall and CPU seconds, beside it the same process again with the cache it filled (later runs);
  with `--cold-kernels`, where that compile goes per kernel (`baselines.perf.compile_profile`);
- the env-only install size (`pip install auv-hunt-env`, no extras): measured with `--install-size` in a
  throwaway venv (written to docs/results/install_size.json), else the figure last written there.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import auv_hunt_env
from auv_hunt_env.geometry import Sonar
from auv_hunt_env.sensing import ray_directions
from auv_hunt_env.world import World

from .cold import COLD, COLD_TEXT


def _random_actions(spaces: dict, n: int, seed: int) -> list[dict]:
    for k, space in enumerate(spaces.values()):
        space.seed(seed + k)
    return [{a: s.sample() for a, s in spaces.items()} for _ in range(n)]


def record(scenario: str, steps: int, seed: int) -> tuple[list, list]:
    """Run the env once (untimed) with random actions; return the actions and, per
    episode, (layout, the velocity commands its world was given)."""
    env = auv_hunt_env.parallel_env(scenario, collision="penalty")
    env.reset(seed=seed)
    actions = _random_actions({a: env.action_space(a) for a in env.possible_agents}, 256, seed)
    episodes = [(env.layout, [])]
    real_step = World.step

    def recording_step(world, auv_cmd, target_cmd):
        episodes[-1][1].append((auv_cmd, target_cmd))
        return real_step(world, auv_cmd, target_cmd)

    World.step = recording_step
    try:
        for i in range(steps):
            if not env.agents:
                env.reset()
                episodes.append((env.layout, []))
            env.step(actions[i % 256])
    finally:
        World.step = real_step
    return actions, episodes


def paired_rates(scenario: str, steps: int, seed: int, block: int = 200) -> tuple[float, float]:
    """Steps/s of the env and of its floor, timed in alternating blocks of `block`
    steps so both see the same machine load. The floor replays, on a fresh
    `World` of the same layout, the commands the env gave its world (the same
    run: same seed, same actions), plus one `Sonar.sweep` of every body per step."""
    actions, episodes = record(scenario, steps, seed)
    env = auv_hunt_env.parallel_env(scenario, collision="penalty")
    env.reset(seed=seed)
    cfg = env.config
    replay = [(layout, cmd) for layout, cmds in episodes for cmd in [None, *cmds]]  # None: a new episode starts
    world = sonar = None
    t_env = t_floor = 0.0
    k = 0  # position in `replay`
    for start in range(0, steps, block):
        n = min(block, steps - start)
        t0 = time.perf_counter()
        for i in range(start, start + n):
            if not env.agents:
                env.reset()
            env.step(actions[i % 256])
        t_env += time.perf_counter() - t0
        done = 0
        while done < n:
            layout, cmd = replay[k]
            k += 1
            if cmd is None:
                world = World(cfg, layout)
                sonar = Sonar(ray_directions(cfg.n_rays), cfg.sensing_range, layout.polys, cfg.area_size)
                continue
            t0 = time.perf_counter()
            world.step(*cmd)
            sonar.sweep(world.pos, world.obstacle_circles())
            t_floor += time.perf_counter() - t0
            done += 1
    return steps / t_env, steps / t_floor


def simple_tag() -> tuple[object | None, str | None]:
    """mpe2's simple_tag module and its name: `simple_tag_v4` (mpe2 >= 1.2 renamed it), else `simple_tag_v3`;
    (None, None) without mpe2."""
    for name in ("simple_tag_v4", "simple_tag_v3"):
        try:
            return importlib.import_module(f"mpe2.{name}"), name
        except ImportError:
            continue
    return None, None


MPE2_KW = dict(num_adversaries=6, num_good=2, num_obstacles=5)


def mpe2_rate(steps: int, seed: int) -> float | None:
    module, _ = simple_tag()
    if module is None:
        return None
    env = module.parallel_env(**MPE2_KW, max_cycles=10**9)
    env.reset(seed=seed)
    actions = _random_actions({a: env.action_space(a) for a in env.possible_agents}, 256, seed)
    start = time.perf_counter()
    for i in range(steps):
        env.step(actions[i % 256])
    return steps / (time.perf_counter() - start)


def aec_rate(env, seconds: float, seed: int) -> float:
    """AEC cycles per second of `env` with the loop of PettingZoo's `performance_benchmark` (random actions
    from the action spaces, `agent_iter(num_agents)` per cycle, a reset when every agent is done), for
    `seconds` of wall time."""
    env.reset(seed=seed)
    for k, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(seed + k)
    cycles = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        cycles += 1
        for agent in env.agent_iter(env.num_agents):
            obs, reward, termination, truncation, info = env.last()
            env.step(None if termination or truncation else env.action_space(agent).sample())
            if all(env.terminations.values()) or all(env.truncations.values()):
                env.reset()
    return cycles / (time.perf_counter() - start)


ROOT = Path(__file__).resolve().parents[2]  # the checkout (docs/results/, the cold-start PYTHONPATH)
INSTALL_SIZE = ROOT / "docs" / "results" / "install_size.json"


def cold_start(workload: str) -> tuple[float, float, float, float]:
    """Wall and CPU seconds of `COLD[workload]` in a new process with an empty numba cache, then again
    with the cache that run filled: (cold wall, warm wall, cold CPU, warm CPU)."""
    with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache,
               "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
        wall, cpu = [], []
        for _ in range(2):
            r0, t = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
            subprocess.run([sys.executable, "-c", COLD[workload]], env=env, check=True, cwd=ROOT)
            wall.append(time.perf_counter() - t)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return wall[0], wall[1], cpu[0], cpu[1]


def _tree_mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file() and not f.is_symlink()) / 2**20


def measure_install_size() -> dict:
    """`pip install <this checkout>` (no extras) into a throwaway venv: MB of site-packages, and the
    same for an empty venv (pip itself) to subtract; written to docs/results/install_size.json."""
    with tempfile.TemporaryDirectory(prefix="venv-size-") as tmp:
        venv = Path(tmp) / "venv"
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        py = venv / "bin" / "python"
        site = Path(subprocess.run([str(py), "-c", "import site; print(site.getsitepackages()[0])"],
                                   check=True, capture_output=True, text=True).stdout.strip())
        empty = _tree_mb(site)
        src = Path(tmp) / "src"  # a copy, so the checkout gets no build/ or egg-info
        _copy_tree(ROOT, src)
        t = time.perf_counter()
        pip = subprocess.run([str(py), "-m", "pip", "install", "-q", str(src)], capture_output=True, text=True)
        if pip.returncode:
            sys.exit(f"bench_env.py: pip install failed:\n{pip.stderr[-3000:]}")
        wall = time.perf_counter() - t
        total = _tree_mb(site)
        dists = subprocess.run([str(py), "-m", "pip", "list", "--format=freeze"], check=True, capture_output=True,
                               text=True).stdout.split()
    out = {"core_mb": round(total - empty, 1), "site_packages_mb": round(total, 1), "empty_venv_mb": round(empty, 1),
           "install_s": round(wall, 1), "python": sys.version.split()[0], "date": time.strftime("%Y-%m-%d"),
           "packages": dists}
    INSTALL_SIZE.parent.mkdir(parents=True, exist_ok=True)
    INSTALL_SIZE.write_text(json.dumps(out, indent=1) + "\n")
    return out


def _copy_tree(src: Path, dst: Path) -> None:
    """The package sources of the checkout (what `pip install .` builds from), without caches."""
    import shutil

    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".git", "build", "*.egg-info", "results", "models",
                                    "docs", "tests")
    shutil.copytree(src, dst, ignore=ignore)


def main(argv: list[str] | None = None, prog: str | None = None) -> dict[str, float | None]:
    """Print the figures; return the medians (env, floor, mpe2 steps/s; ratio; aec and mpe2_aec cycles/s)
    and the cold-start and install figures."""
    p = argparse.ArgumentParser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=4000, help="steps per run (>= 100)")
    p.add_argument("--runs", type=int, default=5, help="interleaved runs per measurement (>= 1)")
    p.add_argument("--scenario", default="comparison", choices=sorted(auv_hunt_env.SCENARIOS))
    p.add_argument("--aec-seconds", type=float, default=2.0, help="seconds per AEC measurement (0: none)")
    p.add_argument("--cold", choices=["env", "ipf", "both", "none"], default="env",
                   help="cold start to time in a fresh process with an empty numba cache (default env)")
    p.add_argument("--cold-kernels", action="store_true",
                   help="then where each cold start's compile goes, per kernel (baselines.perf.compile_profile)")
    p.add_argument("--install-size", action="store_true",
                   help="measure the env-only install in a throwaway venv (pip install of this checkout)")
    args = p.parse_args(argv)
    if args.steps < 100:
        p.error("--steps must be >= 100")
    if args.runs < 1:
        p.error("--runs must be >= 1")
    if args.aec_seconds < 0:
        p.error("--aec-seconds must be >= 0")
    module, tag = simple_tag()
    rates: dict[str, list[float]] = {"env": [], "floor": [], "mpe2": [], "aec": [], "mpe2_aec": []}
    ratios = []
    for run in range(args.runs):
        env, floor = paired_rates(args.scenario, args.steps, run)
        rates["env"].append(env)
        rates["floor"].append(floor)
        ratios.append(floor / env)
        m = mpe2_rate(args.steps, run)
        if m is not None:
            rates["mpe2"].append(m)
        if args.aec_seconds:
            rates["aec"].append(aec_rate(auv_hunt_env.env(args.scenario), args.aec_seconds, run))
            if module is not None:
                rates["mpe2_aec"].append(aec_rate(module.env(**MPE2_KW), args.aec_seconds, run))
    med: dict = {k: (statistics.median(v) if v else None) for k, v in rates.items()}
    med["ratio"] = statistics.median(ratios)
    print(f"scenario {args.scenario}, {args.steps} steps x {args.runs} runs, median parallel steps/s:")
    print(f"  auv_hunt_env      {med['env']:9.0f}")
    print(f"  floor (pymunk+sonar only) {med['floor']:9.0f}   env/floor time ratio {med['ratio']:.2f} "
          f"(median of the runs' paired ratios, {min(ratios):.2f}-{max(ratios):.2f}; target <= 1.5)")
    if med["mpe2"] is not None:
        print(f"  mpe2 {tag} (6 adv, 2 good, 5 obstacles) {med['mpe2']:9.0f}   "
              f"env/mpe2 {med['env'] / med['mpe2']:.1f}x (target >= 4)")
    else:
        print("  mpe2 not installed: pip install mpe2 to compare")
    if med["aec"] is not None:
        line = (f"AEC cycles/s (performance_benchmark loop, {args.aec_seconds:g} s x {args.runs}): auv_hunt_env.env() "
                f"{med['aec']:.0f} (parallel steps/s above: {med['env']:.0f})")
        if med["mpe2_aec"] is not None:
            line += f"; mpe2 {tag}.env() {med['mpe2_aec']:.0f}: {med['aec'] / med['mpe2_aec']:.1f}x (target >= 10)"
        print(line)
    for w in (["env", "ipf"] if args.cold == "both" else [] if args.cold == "none" else [args.cold]):
        cold, warm, cold_cpu, warm_cpu = cold_start(w)
        med[f"cold_{w}_s"], med[f"warm_{w}_s"], med[f"cold_{w}_cpu_s"] = cold, warm, cold_cpu
        print(f"cold start ({COLD_TEXT[w]}; new process, empty numba cache): {cold:.1f} s ({cold_cpu:.1f} s of "
              f"CPU; load average {os.getloadavg()[0]:.1f}); with the cache it filled: {warm:.1f} s "
              f"({warm_cpu:.1f} s of CPU)")
        if args.cold_kernels:
            from .compile_profile import format_profile, run_profile

            print(f"where the cold start's compile goes ({COLD_TEXT[w]}, CPU seconds):")
            print(format_profile(run_profile(COLD[w]), top=25))
    if args.install_size:
        size = measure_install_size()
        print(f"env-only install (pip install ., no extras): {size['core_mb']:.0f} MB (site-packages "
              f"{size['site_packages_mb']:.0f} MB less the empty venv's {size['empty_venv_mb']:.0f} MB); "
              f"written to {INSTALL_SIZE.relative_to(ROOT)}")
        med["install_mb"] = size["core_mb"]
    elif INSTALL_SIZE.exists():
        size = json.loads(INSTALL_SIZE.read_text())
        print(f"env-only install (pip install ., no extras): {size['core_mb']:.0f} MB, measured {size['date']} "
              f"(--install-size measures it again)")
        med["install_mb"] = size["core_mb"]
    else:
        print("env-only install size: not measured yet (--install-size builds a throwaway venv to measure it)")
    return med

