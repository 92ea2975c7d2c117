"""`auv-hunt warmup`: compile the numba kernels a run will use ahead of it, into numba's cache.

    auv-hunt warmup [--scenarios comparison] [--policies ipf,pf,pf_greedy,pso] [--episodes 2]

plays `--episodes` whole episodes (seeds 0, 1, ...) of every scenario with every policy (the defaults are
the benchmark's), printing a line per scenario and policy: how long it took and how many of this project's
numba functions it compiled; then where numba keeps the cache. Run it where the first run should not wait,
e.g. as a step of a container image (`RUN pip install . && auv-hunt warmup`), a CI job whose cache is kept,
or each node of a cluster. numba keys its cache by the CPU's name and features and by each source file's
time stamp: an image built on another CPU model, or a reinstall, compiles again at its first run
(`jitcache.CompileNotice` says so). `random` as a policy warms the env alone.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import auv_hunt_env
from auv_hunt_env.jitcache import on_compile

from .. import make, run_episode
from ..bench.spec import DEFAULT_POLICIES

__all__ = ["SCRIPTED", "main", "warm"]

SCRIPTED = ("ipf", "ipf_current", "pf", "pf_greedy", "pso", "chase", "random")  # no model file to load


def warm(scenarios: list[str], policies: list[str], episodes: int, report=print) -> int:
    """Play the episodes (see the module docstring); returns how many functions they compiled."""
    compiled: list[str] = []
    on_compile(compiled.append)
    for scenario in scenarios:
        for name in policies:
            t, before = time.perf_counter(), len(compiled)
            env = auv_hunt_env.parallel_env(scenario)
            policy = make(name, config=env.config)
            steps = sum(run_episode(env, policy, seed)["steps"] for seed in range(episodes))
            report(f"{scenario}, {name}: {episodes} episode(s), {steps} steps, {time.perf_counter() - t:.1f} s, "
                   f"{len(compiled) - before} functions compiled")
    return len(compiled)


def _names(text: str, allowed, flag: str) -> list[str]:
    names = [s.strip() for s in text.split(",") if s.strip()]
    bad = [s for s in names if s not in allowed]
    if bad or not names:
        raise ValueError(f"{flag}: unknown {bad or 'empty list'}; choose from {', '.join(sorted(allowed))}")
    return names


def main(argv: list[str] | None = None, prog: str = "auv-hunt warmup") -> int:
    p = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", default="comparison", help="comma-separated scenarios (default: comparison)")
    p.add_argument("--policies", default=DEFAULT_POLICIES,
                   help=f"comma-separated scripted team policies (default: {DEFAULT_POLICIES}; random: the env alone)")
    p.add_argument("--episodes", type=int, default=2, help="episodes per scenario and policy, 1-20 (default: 2)")
    a = p.parse_args(argv)
    scenarios = _names(a.scenarios, auv_hunt_env.SCENARIOS, "--scenarios")
    policies = _names(a.policies, SCRIPTED, "--policies")
    if not 1 <= a.episodes <= 20:
        raise ValueError(f"--episodes must be in 1-20, got {a.episodes}")
    t = time.perf_counter()
    n = warm(scenarios, policies, a.episodes)
    sources = f"{Path(auv_hunt_env.__file__).parent} and {Path(__file__).parent}"
    cache = os.environ.get("NUMBA_CACHE_DIR") or f"__pycache__ beside the sources in {sources}"
    print(f"{n} functions compiled in {time.perf_counter() - t:.1f} s; numba's cache: {cache}")
    return 0
