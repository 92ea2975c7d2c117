"""Sweeps: policies over a grid of one HuntConfig field and seeds, with 95% intervals (scripts/sweep.py).

A sweep (`SWEEPS`) names the field, its values, the policies and fixed overrides. Every (policy, value,
seed) is one episode job run on a `runner` backend; finished episodes are appended to
OUT/<sweep>.jsonl as they arrive (`--resume` skips them). Then OUT/<sweep>.json (per policy and value:
episodes, success rate with its Wilson interval, mean hunting time over the successful episodes with a
bootstrap interval) and OUT/<sweep>.png, both written atomically. Episode k of every point uses seed
`seed + k` (paired across values and policies).
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env

from .. import identity
from ..policies.rollout import rollout
from . import atomic, runner
from .spec import make_policy, parse_policies

__all__ = ["Sweep", "SWEEPS", "run_sweep", "wilson", "bootstrap_mean", "main"]


@dataclass(frozen=True)
class Sweep:
    field: str
    values: tuple
    policies: tuple[str, ...] = ("ipf",)
    overrides: dict = field(default_factory=dict)
    label: str = ""  # x axis

    def config(self, value: Any, extra: dict | None = None) -> dict:
        """The overrides of the point `value` (plus `extra`, e.g. max_cycles)."""
        return {**self.overrides, **(extra or {}), self.field: value}


# uncompensated IPF, IPF with the velocity compensation alone, the current-aware IPF (compensation + search)
CURRENT_POLICIES = ("ipf", "ipf[current_compensation=True]", "ipf_current")

SWEEPS: dict[str, Sweep] = {
    "comm_range": Sweep("comm_range", (10.0, 20.0, 30.0, 60.0, 120.0, None), label="communication range (m)"),
    "position_noise": Sweep("position_noise", (0.0, 1.0, 2.0, 3.0, 5.0), ("ipf", "ipf[sighting_filter=False]"),
                            label="position noise sigma (m)"),
    "detection_prob": Sweep("detection_prob", (1.0, 0.9, 0.8, 0.65, 0.5), label="detection probability per step"),
    "current_uniform": Sweep("current_speed", (0.0, 0.05, 0.1, 0.15, 0.2), CURRENT_POLICIES,
                             {"current": "uniform"}, "uniform current speed (m/s)"),
    "current_vortex": Sweep("current_speed", (0.0, 0.05, 0.1, 0.15, 0.2), CURRENT_POLICIES,
                            {"current": "vortex"}, "vortex current speed at the edges (m/s)"),
}


# statistics --------------------------------------------------------------------------------------


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a success rate k / n."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def bootstrap_mean(x: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float]:
    """95% percentile bootstrap interval of the mean of `x` (NaNs for an empty `x`)."""
    x = np.asarray(x, float)
    if len(x) == 0:
        return math.nan, math.nan
    means = np.random.default_rng(seed).choice(x, (n_boot, len(x))).mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def summarize_point(records: list[dict]) -> dict:
    ok = [r["hunting_time_s"] for r in records if r["success"]]
    k, n = len(ok), len(records)
    lo, hi = wilson(k, n)
    t_lo, t_hi = bootstrap_mean(np.array(ok))
    return {"episodes": n, "success": k / n if n else None, "success_ci": [lo, hi],
            "hunting_time_s": float(np.mean(ok)) if ok else None, "hunting_time_ci": [t_lo, t_hi] if ok else None,
            "collisions": int(sum(r["collisions"] for r in records)), "act_us": float(np.mean(
                [r["act_us"] for r in records])) if records else None}


# the worker side -------------------------------------------------------------------------------------

_ENVS: dict = {}


def _init(pooled: bool = False) -> None:
    _ENVS.clear()


def run_point(job: tuple) -> dict:
    """One episode: job = (scenario, overrides as sorted items, policy name, value key, seed)."""
    scenario, items, policy, key, seed = job
    if items not in _ENVS:
        env = auv_hunt_env.parallel_env(scenario, **dict(items))
        _ENVS[items] = (env, {})
    env, pols = _ENVS[items]
    if policy not in pols:
        pols[policy] = make_policy(parse_policies(policy)[0], env.config)
    rec = runner.episode_record(policy, seed, rollout(env, pols[policy], seed))
    rec["value"] = key
    return {"record": rec}


def _key(v: Any) -> str:
    return "global" if v is None else repr(v)


# the run ------------------------------------------------------------------------------------------


def run_sweep(name: str, sweep: Sweep, scenario: str, episodes: int, seed: int, out: Path, workers: int,
              resume: bool, backend: str = "local", quiet: bool = False, extra: dict | None = None) -> dict:
    """Run (or resume) one sweep; write OUT/<name>.jsonl, .json and .png; return the summary."""
    from tqdm import tqdm

    out.mkdir(parents=True, exist_ok=True)
    log_path = out / f"{name}.jsonl"
    # records are keyed by policy, value and seed; code and version must match to resume
    head = {"header": {"sweep": name, "scenario": scenario, "field": sweep.field,
                       "overrides": repr(sorted(sweep.config(None, extra).items())),
                       "version": identity.project_version(), "code_sha256": identity.code_sha256()}}
    done: dict[tuple, dict] = {}
    if resume and log_path.exists():
        lines = atomic.read_jsonl(log_path)
        if lines and lines[0] != head:
            raise ValueError(f"--resume: {log_path} was recorded with {lines[0]}, not {head}")
        done = {(r["policy"], r["value"], r["seed"]): r for r in lines[1:]}
        atomic.write_text(log_path, "".join(_json(x) for x in [head, *done.values()]))
    seeds = range(seed, seed + episodes)
    jobs = [(scenario, tuple(sorted(sweep.config(v, extra).items())), p, _key(v), s)
            for v in sweep.values for p in sweep.policies for s in seeds if (p, _key(v), s) not in done]
    records = dict(done)
    total = len(sweep.values) * len(sweep.policies) * episodes
    t0 = time.perf_counter()
    mode = "a" if done else "w"
    with open(log_path, mode, encoding="utf-8") as f, tqdm(total=total, initial=total - len(jobs), desc=name,
                                                          unit="ep", disable=quiet, dynamic_ncols=True) as bar:
        if mode == "w":
            atomic.append_jsonl(f, head)

        def on_result(res: dict) -> None:
            r = res["record"]
            atomic.append_jsonl(f, r)
            records[(r["policy"], r["value"], r["seed"])] = r
            bar.update(1)

        if jobs:
            runner.BACKENDS[backend].execute(run_point, jobs, _init, min(workers, len(jobs)), on_result)
    summary = {"sweep": name, "scenario": scenario, "field": sweep.field, "overrides": sweep.overrides,
               "episodes": episodes, "seeds": [seed, seed + episodes - 1], "wall_s": time.perf_counter() - t0,
               "episodes_run": len(jobs), "version": head["header"]["version"],
               "code_sha256": head["header"]["code_sha256"], "workers": workers,
               "episodes_s": _episodes_time(records, sweep, seeds), "points": {
                   p: {_key(v): summarize_point([r for (q, k, s), r in records.items()
                                                 if q == p and k == _key(v) and s in seeds])
                       for v in sweep.values} for p in sweep.policies}}
    atomic.write_json(out / f"{name}.json", summary)
    plot_sweep(summary, sweep, out / f"{name}.png")
    return summary


def _episodes_time(records: dict, sweep: Sweep, seeds: range) -> float:
    """Seconds inside the sweep's episodes (policy + env, from their per-step costs), summed over workers
    and over resumed runs."""
    return float(sum((r["act_us"] + r["env_us"]) * r["steps"] * 1e-6 for (p, k, s), r in records.items()
                     if p in sweep.policies and s in seeds))


def _json(x: dict) -> str:
    import json

    return json.dumps(x) + "\n"


def plot_sweep(summary: dict, sweep: Sweep, path: Path) -> None:
    """Success rate (Wilson 95%) and mean hunting time of the successful episodes (bootstrap 95%)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    vals = list(sweep.values)
    numeric = [v for v in vals if v is not None]
    step = (max(numeric) - min(numeric)) / max(len(numeric) - 1, 1) if numeric else 1.0
    xs = [v if v is not None else max(numeric) + step for v in vals]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for k, (p, pts) in enumerate(summary["points"].items()):
        off = (k - (len(summary["points"]) - 1) / 2) * step * 0.04
        x = np.array(xs, float) + off
        s = [pts[_key(v)] for v in vals]
        rate = np.array([q["success"] for q in s], float)
        ci = np.array([q["success_ci"] for q in s], float)
        axes[0].errorbar(x, rate * 100, yerr=[(rate - ci[:, 0]) * 100, (ci[:, 1] - rate) * 100], marker="o",
                         capsize=3, label=p)
        t = np.array([q["hunting_time_s"] if q["hunting_time_s"] is not None else np.nan for q in s])
        tci = np.array([q["hunting_time_ci"] if q["hunting_time_ci"] is not None else [np.nan, np.nan] for q in s])
        axes[1].errorbar(x, t, yerr=[t - tci[:, 0], tci[:, 1] - t], marker="o", capsize=3, label=p)
    for ax, ylab in zip(axes, ("success rate (%)", "hunting time, successful episodes (s)")):
        ax.set_xlabel(sweep.label or sweep.field)
        ax.set_ylabel(ylab)
        ax.set_xticks(xs, [("global" if v is None else f"{v:g}") for v in vals])
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-3, 103)
    if len(summary["points"]) > 1:
        axes[0].legend()
    fig.suptitle(f"{summary['scenario']}: {summary['episodes']} episodes per point (seeds "
                 f"{summary['seeds'][0]}-{summary['seeds'][1]}), 95% intervals", fontsize=10)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None, prog: str = "sweep.py") -> dict:
    """Command-line entry point of scripts/sweep.py and `auv-hunt sweep`."""
    p = argparse.ArgumentParser(prog=prog, description="Policies over a grid of one config field.")
    p.add_argument("--sweep", default="all", help=f"one of {', '.join(SWEEPS)} or all (default)")
    p.add_argument("--scenario", default="comparison")
    p.add_argument("--episodes", type=int, default=20, help="episodes per point (default 20)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--backend", default="local", choices=sorted(runner.BACKENDS))
    p.add_argument("--out", default="docs/results/sweeps", type=os.path.expanduser)
    p.add_argument("--resume", action="store_true", help="skip the episodes already in OUT/<sweep>.jsonl")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--max-cycles", type=int, default=None, help="override the scenario's max_cycles")
    a = p.parse_args(argv)
    extra = {} if a.max_cycles is None else {"max_cycles": a.max_cycles}
    names = list(SWEEPS) if a.sweep == "all" else [a.sweep]
    for n in names:
        if n not in SWEEPS:
            raise ValueError(f"--sweep must be one of {', '.join(SWEEPS)} or all, got {n!r}")
    if a.episodes < 1:
        raise ValueError(f"--episodes must be an integer >= 1, got {a.episodes}")
    workers = a.workers or os.cpu_count() or 1
    out = {}
    for n in names:
        s = run_sweep(n, SWEEPS[n], a.scenario, a.episodes, a.seed, Path(a.out), workers, a.resume, a.backend,
                      a.quiet, extra)
        out[n] = s
        if not a.quiet:
            print(format_summary(s))
    return out


def format_summary(s: dict) -> str:
    """A markdown table of a sweep summary."""
    pols = list(s["points"])
    lines = [f"**{s['sweep']}** ({s['field']}; {s['episodes']} episodes per point, seeds {s['seeds'][0]}-"
             f"{s['seeds'][1]}; {s['wall_s']:.0f} s wall, {s.get('episodes_s', 0.0):.0f} s in episodes)", "",
             "| value | " + " | ".join(f"{p} success | {p} time (s)" for p in pols) + " |",
             "|---|" + "---|---|" * len(pols)]
    for key in s["points"][pols[0]]:
        cells = []
        for p in pols:
            q = s["points"][p][key]
            lo, hi = q["success_ci"]
            cells.append(f"{q['success'] * 100:.0f}% [{lo * 100:.0f}, {hi * 100:.0f}]")
            t, tci = q["hunting_time_s"], q["hunting_time_ci"]
            cells.append("-" if t is None else f"{t:.0f} [{tci[0]:.0f}, {tci[1]:.0f}]")
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
