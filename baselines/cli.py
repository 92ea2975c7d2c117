"""The `auv-hunt` console script: one command, a subcommand per job, over the same code as scripts/.

    auv-hunt benchmark [--backend ray] ...   = python scripts/benchmark.py ...      (baselines.bench.run.main)
    auv-hunt train --team pursuers ...       = python scripts/train.py ...          (baselines.learn.train.main)
    auv-hunt render --out fig.png ...        = python scripts/render_episode.py ... (baselines.bench.render.main)
    auv-hunt bench-env --runs 5 ...          = python scripts/bench_env.py ...      (baselines.perf.speed.main)
    auv-hunt warmup [--policies ipf,pf]      compile the kernels into numba's cache (baselines.perf.warmup.main)
    auv-hunt sweep --sweep comm_range ...    = python scripts/sweep.py ...          (baselines.bench.sweep.main)
    auv-hunt calibrate --trials 40 ...       = python scripts/calibrate.py ...      (baselines.bench.calibrate.main)
    auv-hunt demo [--scenario one_target]    one IPF episode, its metrics and last frame (baselines.bench.demo.main)

`auv-hunt SUBCOMMAND --help` lists every flag. Each subcommand's module is imported only when it runs, so
`auv-hunt --help` needs nothing beyond the core install. Also `python -m baselines ...`.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["COMMANDS", "main"]

# subcommand -> (module, function, one-line description); the function is main(argv, prog=...)
COMMANDS: dict[str, tuple[str, str, str]] = {
    "benchmark": ("baselines.bench.run", "main",
                  "paired benchmark of hunting policies (paper Section 3.4: Table 1, Fig. 8); local or Ray"),
    "train": ("baselines.learn.train", "main", "train or evaluate a Stable-Baselines3 agent for either team"),
    "render": ("baselines.bench.render", "main", "paper-style figure of one episode at its stages, optionally a GIF"),
    "bench-env": ("baselines.perf.speed", "main",
                  "env steps/s against its floor and MPE2, AEC cycles/s, cold compile, install size"),
    "warmup": ("baselines.perf.warmup", "main", "compile the numba kernels into numba's cache ahead of a run"),
    "sweep": ("baselines.bench.sweep", "main",
              "one config field over a grid and seeds: success and hunting time with 95% intervals"),
    "calibrate": ("baselines.bench.calibrate", "main",
                  "Optuna's TPE over IPF's degree weights on calibration seeds (100000+), resumable"),
    "demo": ("baselines.bench.demo", "main", "one episode of the paper's IPF: its metrics and last frame (PNG)"),
}


def _usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: auv-hunt SUBCOMMAND [options]   (auv-hunt SUBCOMMAND --help: its options)", "",
             "Multi-AUV cooperative target hunting: the benchmark, training and figures.", "", "subcommands:"]
    lines += [f"  {name:<{width}}  {desc}" for name, (_, _, desc) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run `auv-hunt ARGV`; returns the exit status (errors: one line on stderr, status 1; usage errors 2)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage(), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2
    if argv[0] == "--version":
        from .identity import project_version

        print(f"auv-hunt {project_version()}")
        return 0
    cmd, rest = argv[0], argv[1:]
    if cmd not in COMMANDS:
        print(f"{_usage()}\nauv-hunt: error: unknown subcommand {cmd!r}; choose from {', '.join(COMMANDS)}",
              file=sys.stderr)
        return 2
    module, func, _ = COMMANDS[cmd]
    prog = f"auv-hunt {cmd}"
    from auv_hunt_env.extras import MissingExtraError

    try:
        out = getattr(importlib.import_module(module), func)(rest, prog=prog)
    except (ValueError, MissingExtraError) as e:  # a missing extra: the pip install that adds it, in one line
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 1
    return out if isinstance(out, int) else 0


if __name__ == "__main__":
    sys.exit(main())
