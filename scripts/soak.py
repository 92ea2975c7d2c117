"""Long-run invariant check (not a test): >= 10^6 env steps over every scenario with random, heuristic and
(when `baselines.make` has them) the paper's scripted team policies, checking every step that

  - every body's centre is inside the area and outside every static/moving obstacle, and its overlap with
    walls/obstacles stays within the physics slop (`--slop`, metres);
  - speeds stay within the config's `max_body_speed` (times 1 + `--speed-tol`);
  - rewards are finite floats (summing their named terms), flags bools, observations finite and inside their
    spaces, `state()` inside `state_space`;
  - the returned agents are exactly the live ones, and the process's resident memory does not grow.

The checks are `auv_hunt_env.checks` (the tests use the same library); episodes run through
`baselines.policies.rollout.rollout`, the checks in its `on_step` hook.

    .venv/bin/python scripts/soak.py                     # 1_000_000 steps, one process
    .venv/bin/python scripts/soak.py --steps 20000 --workers 2

Prints a progress bar, resident memory at start / after warm-up / at the end (per worker), the step rate,
the worst overlaps and speeds seen, and every violation kind (count, first example with seed and step).
Exits 1 on any violation (or a memory growth above `--max-growth-mb` after warm-up).
"""

from __future__ import annotations

import argparse
import gc
import multiprocessing as mp
import sys
import time
import traceback
import weakref
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import psutil

import auv_hunt_env
import baselines
from auv_hunt_env import checks
from baselines.policies.rollout import rollout

# share of the step budget per team policy (scripted ones are 10-50x slower per step than the env)
POLICY_WEIGHTS = {"random": 0.67, "nearest": 0.295, "ipf": 0.015, "pf": 0.015, "pso": 0.005}
EPISODES_PER_ENV = 3  # episodes (resets) per env instance before a new config is drawn
STATE_EVERY = 10  # state() check period (steps), and at every episode end
CURRENTS = ("none", "none", "uniform", "vortex", "shear")
PROGRESS_EVERY = 2000


# team policies ------------------------------------------------------------------------------------


class HeldRandom:
    """Random actions held for 5-60 steps each (bodies travel, so they reach walls and obstacles);
    continuous components drawn in [-1.3, 1.3] to exercise the clipping."""

    def __init__(self, action_type: str):
        self.discrete = action_type == "discrete"

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)
        self.held: dict[str, tuple[Any, int]] = {}

    def act(self, observations: dict) -> dict:
        out = {}
        for name in observations:
            a, left = self.held.get(name, (None, 0))
            if left <= 0:
                a = int(self.rng.integers(9)) if self.discrete else self.rng.uniform(-1.3, 1.3, 2)
                left = int(self.rng.integers(5, 61))
            self.held[name] = (a, left - 1)
            out[name] = a
        return out


def make_policy(kind: str, env):
    if kind == "random":
        return HeldRandom(env.config.action_type)
    return baselines.make("chase" if kind == "nearest" else kind, config=env.config)


# bookkeeping --------------------------------------------------------------------------------------


@dataclass
class Stats:
    steps: int = 0
    episodes: int = 0
    envs_made: int = 0
    envs_leaked: int = 0
    configs: set = field(default_factory=set)
    endings: dict = field(default_factory=lambda: {"success": 0, "failure": 0, "timeout": 0, "cut": 0})
    violations: dict = field(default_factory=dict)  # kind -> [count, first example]
    worst: dict = field(default_factory=dict)  # measure -> (value, example)
    rss_mb: dict = field(default_factory=dict)
    seconds: float = 0.0

    def violate(self, kind: str, where: dict, detail: str) -> None:
        entry = self.violations.setdefault(kind, [0, None])
        entry[0] += 1
        if entry[1] is None:
            entry[1] = {**where, "detail": detail}

    def note(self, measure: str, value: float, where: dict) -> None:
        if measure not in self.worst or value > self.worst[measure][0]:
            self.worst[measure] = (float(value), dict(where))

    def merge(self, other: Stats) -> None:
        self.steps += other.steps
        self.episodes += other.episodes
        self.envs_made += other.envs_made
        self.envs_leaked += other.envs_leaked
        self.configs |= other.configs
        for k, v in other.endings.items():
            self.endings[k] += v
        for k, (n, ex) in other.violations.items():
            e = self.violations.setdefault(k, [0, ex])
            e[0] += n
        for k, (v, ex) in other.worst.items():
            self.note(k, v, ex)
        self.seconds = max(self.seconds, other.seconds)


def rss_mb() -> float:
    gc.collect()
    return psutil.Process().memory_info().rss / 2**20


# the checks ---------------------------------------------------------------------------------------


def check_step(env, out, before: list[str], stats: Stats, where: dict, slop: float, speed_tol: float) -> None:
    """`auv_hunt_env.checks` on one step: its outputs, the state (every STATE_EVERY steps and at the end),
    the bodies (noting the worst overlaps and speed)."""
    found = checks.step_outputs(env, out, before)
    if where["step"] % STATE_EVERY == 0 or not env.agents:
        found += checks.state(env)
    in_world, worst = checks.bodies(env, slop, speed_tol)
    for v in found + in_world:
        stats.violate(v.kind, where, v.detail)
    for measure, (value, body) in worst.items():
        stats.note(measure, value, {**where, "body": body})


# episodes -----------------------------------------------------------------------------------------


def episode_overrides(rng: np.random.Generator, policy: str) -> dict[str, Any]:
    kw: dict[str, Any] = {
        "collision": "fail" if rng.random() < 0.15 else "penalty",
        "max_cycles": int(rng.choice([400, 1000, 4000, 4000])),
        "current": str(rng.choice(CURRENTS)),
    }
    if kw["current"] != "none":
        kw["current_speed"] = float(rng.uniform(0.02, 0.1))
        kw["current_heading_deg"] = float(rng.uniform(-180, 180))
    if policy in ("random", "nearest") and rng.random() < 0.25:
        kw["action_type"] = "discrete"
    if policy == "random" and rng.random() < 0.2:
        kw["learners"] = "all"
    if rng.random() < 0.2:
        kw["comm_range"] = float(rng.uniform(10.0, 60.0))
    return kw


def run_job(scenario: str, policy: str, budget: int, seed: int, stats: Stats, slop: float, speed_tol: float,
            progress) -> None:
    """Blocks of EPISODES_PER_ENV episodes (one env instance, one drawn config each) of `scenario` driven by
    `policy` until `budget` steps are spent."""
    rng = np.random.default_rng(seed)
    left = budget
    while left > 0:
        kw = episode_overrides(rng, policy)
        stats.configs.add((scenario, policy, tuple(sorted(kw.items()))))
        env = auv_hunt_env.parallel_env(scenario, **kw)
        team = make_policy(policy, env)
        targets = HeldRandom(env.config.action_type) if env.targets_learn else None
        for _ in range(EPISODES_PER_ENV):
            if left <= 0:
                break
            left = run_episode(env, team, targets, int(rng.integers(2**31)), left, stats, slop, speed_tol,
                               progress, {"scenario": scenario, "policy": policy, "overrides": kw})
        env.close()
        stats.envs_made += 1
        probe = weakref.ref(env)
        del env, team
        gc.collect()
        if probe() is not None:
            stats.envs_leaked += 1


def run_episode(env, team, targets, ep_seed: int, left: int, stats: Stats, slop: float, speed_tol: float,
                progress, where: dict) -> int:
    """One episode of at most `left` steps, checked every step; returns the steps left."""
    where = {**where, "seed": ep_seed, "step": 0}

    def on_step(env, before, out) -> None:
        where["step"] += 1
        stats.steps += 1
        check_step(env, out, before, stats, where, slop, speed_tol)
        if stats.steps % PROGRESS_EVERY == 0:
            progress(PROGRESS_EVERY)

    try:
        rollout(env, team, ep_seed, targets=targets, max_steps=left, on_step=on_step)
    except Exception:  # noqa: BLE001 - a crash is a violation; carry on with the next episode
        stats.violate("exception", where, traceback.format_exc(limit=6))
        stats.episodes += where["step"] > 0  # it was reset
        return left - where["step"] - 1
    stats.episodes += 1
    if env.agents:
        ending = "cut"
    elif env.episode_stats()["success"]:
        ending = "success"
    else:
        ending = "timeout" if env.steps >= env.config.max_cycles else "failure"
    stats.endings[ending] += 1
    return left - where["step"]


def plan(total: int, seed: int) -> list[tuple[str, str, int, int]]:
    """(scenario, policy, budget, seed) jobs, budgets split by `POLICY_WEIGHTS` ("nearest" is `chase`)."""
    weights = POLICY_WEIGHTS
    scenarios = sorted(auv_hunt_env.SCENARIOS)
    jobs, k = [], 0
    for policy, wgt in weights.items():
        for sc in scenarios:
            jobs.append((sc, policy, int(round(total * wgt / len(scenarios))), seed * 1000 + k))
            k += 1
    jobs[0] = (*jobs[0][:2], jobs[0][2] + total - sum(j[2] for j in jobs), jobs[0][3])  # exact total
    return jobs


def load_code_paths(jobs) -> None:
    """A few steps of every job's scenario and policy, with each action type and learner mode, so the
    numba kernels behind them are compiled or loaded before the warm-up memory reading (not counted)."""
    variants = ({}, {"action_type": "discrete"}, {"learners": "all"}, {"current": "vortex", "comm_range": 30.0})
    for sc, policy in dict.fromkeys((sc, policy) for sc, policy, _, _ in jobs):
        for kw in variants if policy in ("random", "nearest") else variants[:1]:
            env = auv_hunt_env.parallel_env(sc, **kw)
            targets = HeldRandom(env.config.action_type) if env.targets_learn else None
            rollout(env, make_policy(policy, env), 0, targets=targets, max_steps=5)
            env.close()


def worker(jobs, args, queue, drain=None) -> Stats:
    """Run `jobs`; progress goes to `queue` (a child process) or to the bar (the main process, which also
    drains the child's progress messages through `drain`)."""
    stats = Stats()
    stats.rss_mb["start"] = rss_mb()
    t0 = time.perf_counter()
    pending = [0]

    def progress(n: int) -> None:
        pending[0] += n
        if "warm" not in stats.rss_mb and stats.steps >= args.warmup:
            stats.rss_mb["warm"] = rss_mb()
        if queue is not None:
            queue.put(("progress", pending[0]))
        else:
            args.bar.update(pending[0])
            if drain is not None:
                drain(block=False)
        pending[0] = 0

    load_code_paths(jobs)
    for sc, policy, budget, seed in jobs:
        run_job(sc, policy, budget, seed, stats, args.slop, args.speed_tol, progress)
    stats.rss_mb.setdefault("warm", stats.rss_mb["start"])
    stats.rss_mb["end"] = rss_mb()
    stats.seconds = time.perf_counter() - t0
    return stats


def _child(jobs, args, queue) -> None:
    try:
        queue.put(("done", worker(jobs, args, queue)))
    except BaseException:  # noqa: BLE001
        queue.put(("crash", traceback.format_exc()))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=1_000_000, help="total env steps (default 1_000_000)")
    p.add_argument("--workers", type=int, default=1, choices=(1, 2),
                   help="processes: 2 = this one plus one child, scenarios/policies split by expected cost")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--slop", type=float, default=0.2, help="allowed body overlap with walls/obstacles (m)")
    p.add_argument("--speed-tol", type=float, default=1.0,
                   help="allowed relative excess over max_body_speed (default 1: up to the observation's vel_scale; "
                        "contacts with other bodies push beyond the commanded speed)")
    p.add_argument("--warmup", type=int, default=None, help="steps (per process) before the warm-up memory reading")
    p.add_argument("--max-growth-mb", type=float, default=5.0)
    args = p.parse_args(argv)
    if args.steps < 1:
        p.error("--steps must be >= 1")
    if args.warmup is None:
        args.warmup = min(50_000, max(1, args.steps // (20 * args.workers)))
    from tqdm import tqdm

    jobs = plan(args.steps, args.seed)
    print(f"scenarios: {sorted(auv_hunt_env.SCENARIOS)}")
    print(f"jobs: {len(jobs)}; steps: {args.steps:,}")
    cost = {"random": 1.0, "nearest": 1.3, "ipf": 8.0, "pf": 6.0, "pso": 40.0}  # relative time per step
    shares: list[list] = [[] for _ in range(args.workers)]
    load = [0.0] * args.workers
    for job in sorted(jobs, key=lambda j: -j[2] * cost[j[1]]):
        k = int(np.argmin(load))
        shares[k].append(job)
        load[k] += job[2] * cost[job[1]]
    t0 = time.perf_counter()
    stats = Stats()
    with tqdm(total=args.steps, unit="step", smoothing=0.05, mininterval=5.0) as bar:
        args.bar = None
        if args.workers == 1:
            args.bar = bar
            per = [worker(shares[0], args, None)]
        else:
            ctx = mp.get_context("spawn")
            queue = ctx.Queue()
            child = ctx.Process(target=_child, args=(shares[1], args, queue))
            child.start()
            results: list = []

            def drain(block: bool) -> None:
                while True:
                    try:
                        kind, data = queue.get(block=block)
                    except Exception:  # noqa: BLE001 - queue.Empty
                        return
                    if kind == "progress":
                        bar.update(data)
                    else:
                        results.append((kind, data))
                        return

            args.bar = bar
            mine = worker(shares[0], args, None, drain)
            args.bar = None
            while not results:
                drain(block=True)
            child.join()
            kind, data = results[0]
            if kind != "done":
                print(data, file=sys.stderr)
                stats.violate("worker crashed", {}, data)
                per = [mine]
            else:
                per = [mine, data]
        bar.update(args.steps - bar.n)
    wall = time.perf_counter() - t0
    for s in per:
        stats.merge(s)
    return report(stats, per, wall, args)


def report(stats: Stats, per: list[Stats], wall: float, args) -> int:
    print(f"\nsteps: {stats.steps:,} in {wall:.0f} s wall = {stats.steps / wall:,.0f} steps/s "
          f"({args.workers} process{'es' if args.workers > 1 else ''})")
    print(f"episodes: {stats.episodes:,} ({stats.endings}); distinct configs: {len(stats.configs)}; "
          f"env instances: {stats.envs_made:,}, still alive after close+gc: {stats.envs_leaked:,}")
    growth_bad = False
    for k, s in enumerate(per):
        m = s.rss_mb
        growth = m["end"] - m["warm"]
        growth_bad |= growth > args.max_growth_mb
        print(f"worker {k}: {s.steps:,} steps, {s.steps / max(s.seconds, 1e-9):,.0f} steps/s; RSS start "
              f"{m['start']:.1f} MB, after warm-up {m['warm']:.1f} MB, end {m['end']:.1f} MB "
              f"(growth after warm-up {growth:+.2f} MB)")
    print("worst seen:")
    for k, (v, ex) in sorted(stats.worst.items()):
        print(f"  {k}: {v:.4f}  [{ex.get('scenario')}/{ex.get('policy')} seed={ex.get('seed')} "
              f"step={ex.get('step')} {ex.get('overrides')}]")
    if growth_bad:
        stats.violate("memory growth after warm-up", {}, f"> {args.max_growth_mb} MB")
    if stats.envs_leaked:
        stats.violate("env instance kept alive after close + gc", {},
                      f"{stats.envs_leaked} of {stats.envs_made} (functools.cache on observation_space/action_space)")
    if not stats.violations:
        print("violations: none")
        return 0
    print("VIOLATIONS:")
    for kind, (n, ex) in sorted(stats.violations.items()):
        print(f"  {kind}: {n:,} step(s); first: {ex}")
    return 1


if __name__ == "__main__":
    sys.exit(main())
