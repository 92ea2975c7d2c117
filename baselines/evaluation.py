"""The paper's Section 3.4 benchmark: paired episodes, Table 1 statistics, Fig. 8 batches.

`main(argv)` is `scripts/benchmark.py`. Episode `k` uses seed `seed + k` for every
policy (same layout and starts: paired episodes). Jobs (policy, seed) run in a
process pool; each finished episode is appended to `DIR/partial.jsonl` (flushed
and fsynced), so `--resume` continues an interrupted run without redoing
finished episodes. Final outputs (`results.json`, `table.md`, figures) are
written atomically.

Statistics (SPEC 5): success rate; path length and hunting time mean and
sample standard deviation (ddof=1; 0 with one success, null with none) over the
successful episodes; paired Wilcoxon signed-rank test of the reference policy
(IPF when present, else the first) against each other policy over the seeds
where both succeeded.
"""

from __future__ import annotations

import argparse
import ast
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import atomic

__all__ = [
    "PAPER", "BenchmarkSpec", "PolicySpec", "parse_args", "make_policy", "run_episode", "summarize",
    "wilcoxon_table", "batch_success", "parse_literal", "parse_policies", "record_episode", "format_table",
    "run_benchmark", "main", "ZeroPolicy",
]

# the paper (Applied Sciences 2018): Table 1 (scenario comparison) and Fig. 8 success rates (pso_comparison)
PAPER = {
    "ipf": {"path_length_m": (845.3, 52.1), "hunting_time_s": (681.9, 30.5), "success": "mostly 100% per batch"},
    "pf": {"path_length_m": (992.7, 75.6), "hunting_time_s": (807.6, 57.3), "success": None},
    "pso": {"path_length_m": None, "hunting_time_s": None, "success": "80-100% per batch"},
}
PAPER_SCENARIO = {"path_length_m": "comparison", "hunting_time_s": "comparison", "success": "pso_comparison"}
PAPER_RATIO = {"path_length_m": 845.3 / 992.7, "hunting_time_s": 681.9 / 807.6}
EPISODE_KEYS = ("seed", "success", "path_length_m", "hunting_time_s", "steps", "collisions", "captures")
PARTIAL = "partial.jsonl"
STANDINS = ("zero",)  # test stand-ins `baselines.make` does not know


# policies ----------------------------------------------------------------------


class ZeroPolicy:
    """Stand-in team policy: every AUV stays put."""

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, observations: dict) -> dict:
        return {a: np.zeros(2, np.float32) for a in observations}


@dataclass(frozen=True)
class PolicySpec:
    """One `--policies` entry: NAME or NAME:PATH (a learned model); `label` keys the results."""

    name: str
    path: str | None = None
    label: str = ""


def make_policy(spec: PolicySpec, config) -> Any:
    """`baselines.make(name, config=config[, path=path])`, or the built-in stand-in `zero`."""
    kwargs = {} if spec.path is None else {"path": spec.path}
    try:
        import baselines

        return baselines.make(spec.name, config=config, **kwargs)
    except (ValueError, KeyError, AttributeError, ImportError, NotImplementedError):
        if spec.name in STANDINS and spec.path is None:
            return ZeroPolicy()
        raise


# arguments -----------------------------------------------------------------------


@dataclass
class BenchmarkSpec:
    scenario: str = "comparison"
    policies: list[PolicySpec] = field(default_factory=list)
    episodes: int = 50
    batches: int = 1
    seed: int = 0
    workers: int = 1
    out: Path = Path("results")
    resume: bool = False
    quiet: bool = False
    overrides: dict = field(default_factory=dict)
    figures: bool = True

    @property
    def n_total(self) -> int:
        return self.episodes * self.batches

    @property
    def seeds(self) -> list[int]:
        return [self.seed + k for k in range(self.n_total)]

    @property
    def reference(self) -> str:
        labels = [p.label for p in self.policies]
        return next((p.label for p in self.policies if p.name == "ipf"), labels[0])


def parse_literal(text: str) -> Any:
    try:
        v = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text
    return _tuples(v)


def _tuples(v: Any) -> Any:
    return tuple(_tuples(x) for x in v) if isinstance(v, (list, tuple)) else v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="benchmark.py",
        description="Paired benchmark of hunting policies (paper Section 3.4: Table 1, Fig. 8).",
    )
    p.add_argument("--scenario", default="comparison", help="scenario name (default: comparison)")
    p.add_argument("--policies", default="ipf,pf,pso",
                   help="comma list of NAME or NAME:PATH (learned model), default ipf,pf,pso")
    p.add_argument("--episodes", type=int, default=50, help="episodes per batch (default 50)")
    p.add_argument("--batches", type=int, default=1, help="batches of --episodes (Fig. 8; default 1)")
    p.add_argument("--seed", type=int, default=0, help="episode k uses seed+k for every policy (default 0)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores; 1 = in-process)")
    p.add_argument("--out", default="results", help="output directory (default results/)")
    p.add_argument("--resume", action="store_true", help="skip episodes already recorded in OUT/partial.jsonl")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no table on stdout")
    p.add_argument("--max-cycles", type=int, default=None, help="override the scenario's max_cycles")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override any HuntConfig field (Python literal), repeatable")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    return p


def parse_args(argv: list[str] | None = None) -> BenchmarkSpec:
    """Parse and validate the command line (ValueError naming the option on bad input)."""
    import auv_hunt_env

    a = build_parser().parse_args(argv)
    names = sorted(auv_hunt_env.SCENARIOS) + sorted(auv_hunt_env.TRAINING_SCENARIOS)
    if a.scenario not in names:
        raise ValueError(f"--scenario must be one of {names}, got {a.scenario!r}")
    for opt, v in (("--episodes", a.episodes), ("--batches", a.batches)):
        if v < 1:
            raise ValueError(f"{opt} must be an integer >= 1, got {v}")
    workers = (os.cpu_count() or 1) if a.workers is None else a.workers
    if workers < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {workers}")
    if a.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {a.seed}")
    overrides: dict[str, Any] = {}
    for item in a.set:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set must be FIELD=VALUE, got {item!r}")
        overrides[key.strip()] = parse_literal(value.strip())
    if a.max_cycles is not None:
        if a.max_cycles < 1:
            raise ValueError(f"--max-cycles must be an integer >= 1, got {a.max_cycles}")
        overrides["max_cycles"] = a.max_cycles
    try:
        cfg = auv_hunt_env.make_scenario(a.scenario, **overrides)
    except ValueError as e:
        raise ValueError(f"--set/--max-cycles: {e}") from None
    specs = parse_policies(a.policies)
    for s in specs:  # build each once: unknown names and bad model paths fail before any work
        try:
            make_policy(s, cfg)
        except Exception as e:  # noqa: BLE001 - any failure to build is a bad --policies entry
            raise ValueError(f"--policies: cannot build policy {s.label!r}: {e}") from None
    return BenchmarkSpec(
        scenario=a.scenario, policies=specs, episodes=a.episodes, batches=a.batches, seed=a.seed,
        workers=workers, out=Path(a.out), resume=a.resume, quiet=a.quiet, overrides=overrides,
        figures=not a.no_figures,
    )


def parse_policies(text: str) -> list[PolicySpec]:
    entries = [e.strip() for e in text.split(",") if e.strip()]
    if not entries:
        raise ValueError(f"--policies must name at least one policy, got {text!r}")
    specs = []
    for e in entries:
        name, sep, path = e.partition(":")
        name = name.strip()
        if not name or (sep and not path.strip()):
            raise ValueError(f"--policies entries must be NAME or NAME:PATH, got {e!r}")
        specs.append(PolicySpec(name, path.strip() or None))
    names = [s.name for s in specs]
    labeled = [PolicySpec(s.name, s.path, s.name if names.count(s.name) == 1 else f"{s.name}:{s.path}")
               for s in specs]
    labels = [s.label for s in labeled]
    if len(set(labels)) != len(labels):
        raise ValueError(f"--policies has duplicate entries: {labels}")
    return labeled


# episodes ---------------------------------------------------------------------

_WORKER: dict[str, Any] = {}


def _init_worker(scenario: str, overrides: dict, pooled: bool = False) -> None:
    import auv_hunt_env

    _WORKER.clear()
    _WORKER["pooled"] = pooled
    _WORKER["env"] = auv_hunt_env.parallel_env(scenario, **overrides)
    _WORKER["key"] = (scenario, tuple(sorted(overrides.items())))
    _WORKER["policies"] = {}


def run_episode(job: tuple[PolicySpec, int, bool]) -> dict:
    """Run one episode of `job = (policy spec, seed, trace)` in this process's env.

    Returns the episode record; with `trace`, also the final `snapshot` and `events`.
    Call `_init_worker` first (the pool initializer does).
    """
    spec, seed, trace = job
    env = _WORKER["env"]
    pols = _WORKER["policies"]
    if spec.label not in pols:
        pols[spec.label] = make_policy(spec, env.config)
        if _WORKER.get("pooled") and "torch" in sys.modules:  # one thread per worker process
            sys.modules["torch"].set_num_threads(1)
    policy = pols[spec.label]
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    clock = time.perf_counter
    t_act = t_env = 0.0
    agents = env.agents
    while agents:
        t0 = clock()
        actions = policy.act(obs)
        t1 = clock()
        obs = env.step(actions)[0]
        t2 = clock()
        t_act += t1 - t0
        t_env += t2 - t1
        if len(env.agents) != len(obs):  # drop AUVs that just broke down or finished
            obs = {a: obs[a] for a in env.agents}
        agents = env.agents
    st = env.episode_stats()
    n = max(st["steps"], 1)
    rec = {
        "policy": spec.label, "seed": int(seed), "success": bool(st["success"]),
        "path_length_m": float(st["total_path_length_m"]), "hunting_time_s": float(st["hunting_time_s"]),
        "steps": int(st["steps"]), "collisions": int(st["collisions"]), "captures": int(st["captures"]),
        "breakdowns": int(st["breakdowns"]), "coverage": float(st["coverage"]),
        "act_us": 1e6 * t_act / n, "env_us": 1e6 * t_env / n,
    }
    if trace:
        return {"record": rec, "snapshot": env.snapshot(), "events": list(env.events), "dt": env.config.dt}
    return {"record": rec}


# statistics ------------------------------------------------------------------------


def _mean_std(x: np.ndarray) -> dict:
    if len(x) == 0:
        return {"mean": None, "std": None}
    return {"mean": float(np.mean(x)), "std": float(np.std(x, ddof=1)) if len(x) > 1 else 0.0}


def summarize(records: list[dict]) -> dict:
    """One policy's entry of results.json from its episode records (any order)."""
    recs = sorted(records, key=lambda r: r["seed"])
    ok = [r for r in recs if r["success"]]
    return {
        "success_rate": len(ok) / len(recs) if recs else 0.0,
        "path_length_m": _mean_std(np.array([r["path_length_m"] for r in ok])),
        "hunting_time_s": _mean_std(np.array([r["hunting_time_s"] for r in ok])),
        "n_success": len(ok),
        "episodes": [{k: r[k] for k in EPISODE_KEYS} for r in recs],
    }


def wilcoxon_table(by_policy: dict[str, list[dict]], reference: str) -> dict:
    """Paired Wilcoxon signed-rank p-values of `reference` against every other policy,
    on path length and hunting time over the seeds where both succeeded."""
    from scipy.stats import wilcoxon

    ref = {r["seed"]: r for r in by_policy[reference] if r["success"]}
    out = {}
    for label, recs in by_policy.items():
        if label == reference:
            continue
        other = {r["seed"]: r for r in recs if r["success"]}
        seeds = sorted(set(ref) & set(other))
        entry: dict[str, Any] = {"n_pairs": len(seeds)}
        for key in ("path_length_m", "hunting_time_s"):
            d = np.array([ref[s][key] - other[s][key] for s in seeds])
            p = None
            if len(d) >= 2 and np.any(d != 0):
                p = float(wilcoxon(d).pvalue)
                p = None if math.isnan(p) else p
            entry[key] = {"p": p, "median_diff": float(np.median(d)) if len(d) else None}
        out[label] = entry
    return {"reference": reference, "vs": out}


def batch_success(records: list[dict], seed: int, episodes: int, batches: int) -> list[float]:
    """Success rate of each batch (batch b holds seeds seed + b*episodes ... + episodes - 1)."""
    by_seed = {r["seed"]: r["success"] for r in records}
    return [float(np.mean([by_seed[seed + b * episodes + i] for i in range(episodes)])) for b in range(batches)]


def _fmt(ms: dict, digits: int = 1) -> str:
    return "-" if ms["mean"] is None else f"{ms['mean']:.{digits}f} ± {ms['std']:.{digits}f}"


def _fmt_p(p: float | None) -> str:
    return "-" if p is None else (f"{p:.2e}" if p < 1e-3 else f"{p:.3f}")


def format_table(results: dict) -> str:
    """Markdown Table 1 analogue with the paper's numbers and the IPF/PF ratios."""
    pol = results["policies"]
    wil = results.get("wilcoxon", {"reference": None, "vs": {}})
    ref = wil["reference"]
    lines = [
        f"Scenario `{results['scenario']}`, {results['episodes']} paired episodes per policy "
        f"(seeds {results['seed']}..{results['seed'] + results['episodes'] - 1}); "
        "mean ± std over successful episodes.",
        "",
        f"| policy | success | path length (m) | hunting time (s) | n success | Wilcoxon p vs {ref} (path / time) "
        "| paper path (m) | paper time (s) | paper success |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, s in pol.items():
        w = wil["vs"].get(label)
        wp = "-" if w is None else f"{_fmt_p(w['path_length_m']['p'])} / {_fmt_p(w['hunting_time_s']['p'])} " \
                                   f"(n={w['n_pairs']})"
        paper = {k: v for k, v in PAPER.get(label.split(":")[0], {}).items()
                 if PAPER_SCENARIO[k] == results["scenario"]}  # the paper's numbers for this scenario only
        pp = paper.get("path_length_m")
        pt = paper.get("hunting_time_s")
        lines.append(
            f"| {label} | {100 * s['success_rate']:.0f}% | {_fmt(s['path_length_m'])} | {_fmt(s['hunting_time_s'])} "
            f"| {s['n_success']}/{len(s['episodes'])} | {wp} | {'-' if pp is None else f'{pp[0]} ± {pp[1]}'} "
            f"| {'-' if pt is None else f'{pt[0]} ± {pt[1]}'} | {paper.get('success') or '-'} |"
        )
    ratios = results.get("ratios", {})
    if ratios and results["scenario"] != "comparison":
        lines += ["", "(The paper's IPF/PF ratios are for scenario `comparison`.)"]
    if ratios:
        lines += ["", "| ratio | ours | paper |", "|---|---|---|"]
        for key, label in (("path_length_m", "path length"), ("hunting_time_s", "hunting time")):
            r = ratios.get(key)
            lines.append(f"| IPF/PF {label} | {'-' if r is None else f'{r:.3f}'} | {PAPER_RATIO[key]:.3f} |")
    batches = results.get("batches")
    if batches and batches["count"] > 1:
        lines += ["", f"Success rate per batch of {batches['size']} (Fig. 8 analogue):", ""]
        lines += [f"- {label}: " + ", ".join(f"{100 * x:.0f}%" for x in rates)
                  for label, rates in batches["success_rate"].items()]
    timing = results.get("timing")
    if timing:
        lines += ["", f"Wall time {timing['wall_s']:.1f} s with {timing['workers']} worker(s). "
                      "Mean cost per control step (µs):", "", "| policy | act() | env.step() |", "|---|---|---|"]
        for label, t in timing["per_policy"].items():
            a, e = t["act_us_per_step"], t["env_us_per_step"]
            lines.append(f"| {label} | {'-' if a is None else f'{a:.0f}'} | {'-' if e is None else f'{e:.0f}'} |")
    return "\n".join(lines) + "\n"


def _ratios(pol: dict) -> dict:
    if "ipf" not in pol or "pf" not in pol:
        return {}
    out = {}
    for key in ("path_length_m", "hunting_time_s"):
        a, b = pol["ipf"][key]["mean"], pol["pf"][key]["mean"]
        out[key] = None if a is None or b is None or b == 0 else a / b
    return out


def _timing(by_policy: dict[str, list[dict]]) -> dict:
    out = {}
    for label, recs in by_policy.items():
        steps = np.array([r["steps"] for r in recs], float)
        tot = steps.sum()
        out[label] = {
            "act_us_per_step": float(np.dot(steps, [r["act_us"] for r in recs]) / tot) if tot else None,
            "env_us_per_step": float(np.dot(steps, [r["env_us"] for r in recs]) / tot) if tot else None,
            "steps": int(tot),
        }
    return out


# the run ---------------------------------------------------------------------------


def _header(spec: BenchmarkSpec) -> dict:
    return {"header": {"scenario": spec.scenario, "overrides": repr(sorted(spec.overrides.items()))}}


def _load_partial(spec: BenchmarkSpec) -> dict[tuple[str, int], dict]:
    """Finished episodes of a previous run in OUT/partial.jsonl (checked against this run's settings);
    the file is rewritten without any torn last line so appends start on a fresh line."""
    path = spec.out / PARTIAL
    lines = atomic.read_jsonl(path)
    if not lines:
        return {}
    head = lines[0].get("header")
    if head != _header(spec)["header"]:
        raise ValueError(
            f"--resume: {path} was recorded with {head}, not {_header(spec)['header']}; "
            "use another --out or drop --resume"
        )
    done = {(r["policy"], r["seed"]): r for r in lines[1:] if "policy" in r and "seed" in r}
    atomic.write_text(path, "".join(json.dumps(x) + "\n" for x in [lines[0], *done.values()]))
    return done


def _execute(spec: BenchmarkSpec, jobs: list, on_result) -> None:
    """Run `jobs` in-process (workers=1) or in a pool, calling `on_result` in this process as each finishes."""
    if not jobs:
        return
    workers = min(spec.workers, len(jobs))
    if workers == 1:
        _init_worker(spec.scenario, spec.overrides)
        for job in jobs:
            on_result(run_episode(job))
        return
    import multiprocessing as mp

    # fork is fast; after torch has started its thread pools (a learned policy was loaded to validate
    # --policies) a forked child can hang, so start fresh interpreters then.
    ctx = mp.get_context("spawn" if "torch" in sys.modules else None)
    with ctx.Pool(workers, initializer=_init_worker, initargs=(spec.scenario, spec.overrides, True)) as pool:
        for res in pool.imap_unordered(run_episode, jobs, chunksize=1):
            on_result(res)


def _trace_path(spec: BenchmarkSpec, label: str) -> Path:
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in label)
    return spec.out / "traces" / f"{safe}.pkl"


def _save_trace(spec: BenchmarkSpec, res: dict) -> None:
    """Keep the figure episode (snapshot + events) so a resumed run need not replay it."""
    import pickle

    rec = res["record"]
    blob = {"header": _header(spec)["header"], "seed": rec["seed"], "trace": res}
    atomic.write_bytes(_trace_path(spec, rec["policy"]), pickle.dumps(blob, protocol=pickle.HIGHEST_PROTOCOL))


def _load_trace(spec: BenchmarkSpec, label: str, seed: int) -> dict | None:
    import pickle

    path = _trace_path(spec, label)
    try:
        blob = pickle.loads(path.read_bytes())
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ValueError):
        return None
    ok = isinstance(blob, dict) and blob.get("header") == _header(spec)["header"] and blob.get("seed") == seed
    return blob["trace"] if ok else None


def _trace_alone(spec: BenchmarkSpec, p: PolicySpec, seed: int) -> dict:
    _init_worker(spec.scenario, spec.overrides)
    return run_episode((p, seed, True))


def run_benchmark(spec: BenchmarkSpec) -> dict:
    """Run (or resume) the benchmark described by `spec`; write OUT/*; return the results dict."""
    from tqdm import tqdm

    t_start = time.perf_counter()
    spec.out.mkdir(parents=True, exist_ok=True)
    done = _load_partial(spec) if spec.resume else {}
    first = spec.seed
    jobs = [(p, s, s == first) for s in spec.seeds for p in spec.policies if (p.label, s) not in done]
    records = dict(done)
    traces: dict[str, dict] = {}
    partial_path = spec.out / PARTIAL
    mode = "a" if spec.resume and partial_path.exists() else "w"
    with open(partial_path, mode, encoding="utf-8") as f, \
            tqdm(total=len(spec.seeds) * len(spec.policies), initial=len(spec.seeds) * len(spec.policies) - len(jobs),
                 desc="episodes", unit="ep", disable=spec.quiet, dynamic_ncols=True) as bar:
        if mode == "w":
            atomic.append_jsonl(f, _header(spec))

        def on_result(res: dict) -> None:
            rec = res["record"]
            atomic.append_jsonl(f, rec)
            records[(rec["policy"], rec["seed"])] = rec
            if "snapshot" in res:
                traces[rec["policy"]] = res
                _save_trace(spec, res)
            bar.update(1)

        _execute(spec, jobs, on_result)
    episodes_wall = time.perf_counter() - t_start
    wanted = set(spec.seeds)
    by_policy = {p.label: [r for (lab, s), r in records.items() if lab == p.label and s in wanted]
                 for p in spec.policies}
    policies = {label: summarize(recs) for label, recs in by_policy.items()}
    results: dict[str, Any] = {
        "scenario": spec.scenario, "episodes": spec.n_total, "seed": spec.seed, "policies": policies,
        "overrides": {k: repr(v) for k, v in spec.overrides.items()},
        "wilcoxon": wilcoxon_table(by_policy, spec.reference),
        "ratios": _ratios(policies),
        "batches": {"count": spec.batches, "size": spec.episodes,
                    "success_rate": {lab: batch_success(recs, spec.seed, spec.episodes, spec.batches)
                                     for lab, recs in by_policy.items()}},
        "paper": {"table1_comparison": {k: {m: v[m] for m in ("path_length_m", "hunting_time_s")}
                                        for k, v in PAPER.items() if v["path_length_m"]},
                  "ratio_comparison": PAPER_RATIO,
                  "fig8_pso_comparison_success": {k: v["success"] for k, v in PAPER.items() if v["success"]}},
    }
    if spec.figures:
        from . import figures

        for p in spec.policies:
            if p.label not in traces:  # resumed run: the saved trace, else replay (deterministic per seed)
                traces[p.label] = _load_trace(spec, p.label, first) or _trace_alone(spec, p, first)
        figures.benchmark_figures(results, traces, spec.out)
    n_all = len(spec.seeds) * len(spec.policies)
    results["timing"] = {"wall_s": time.perf_counter() - t_start, "episodes_wall_s": episodes_wall,
                         "workers": min(spec.workers, max(len(jobs), 1)), "episodes_run": len(jobs),
                         "episodes_resumed": n_all - len(jobs), "per_policy": _timing(by_policy)}
    atomic.write_json(spec.out / "results.json", results)
    atomic.write_text(spec.out / "table.md", format_table(results))
    return results


def main(argv: list[str] | None = None) -> dict:
    """Command-line entry point of scripts/benchmark.py."""
    spec = parse_args(argv)
    results = run_benchmark(spec)
    if not spec.quiet:
        print(format_table(results))
        print(f"wrote {spec.out}/results.json, table.md"
              + (", metrics.png, success_per_batch.png, trajectories.png" if spec.figures else ""))
    return results


# one episode for figures ---------------------------------------------------------------


def record_episode(scenario: str, spec: PolicySpec, seed: int, overrides: dict | None = None,
                   gif_every: int | None = None, max_panels: int = 5) -> dict:
    """Play one episode and keep the paper's stages (Figs. 3-6): initial state, first detection
    (or mid-episode), each breakdown, each capture before the last, final state.

    Returns {"stages": [(caption, snapshot)], "events", "dt", "record", "frames"} where `frames`
    (with `gif_every`) are RGB arrays of every `gif_every`-th step from the env's rgb_array renderer,
    or matplotlib drawings of snapshots when the env has no renderer.
    """
    import auv_hunt_env

    from . import figures

    overrides = dict(overrides or {})
    env = auv_hunt_env.parallel_env(scenario, render_mode="rgb_array" if gif_every else None, **overrides)
    policy = make_policy(spec, env.config)
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    dt = env.config.dt
    stages: list[tuple[str, dict]] = [("initial state", env.snapshot())]
    frames: list[np.ndarray] = []
    use_env_render = True

    def grab() -> None:
        nonlocal use_env_render
        if use_env_render:
            try:
                img = env.render()
            except ImportError:  # env without a renderer module: draw the snapshot instead
                img, use_env_render = None, False
            if img is not None:
                frames.append(np.asarray(img))
                return
        frames.append(figures.frame_image(env.snapshot(), env.events, dt))

    if gif_every:
        grab()
    n_seen, detected, n_caught_total = len(env.events), bool(env.events), env.config.n_targets
    while env.agents:
        obs = env.step(policy.act(obs))[0]
        if len(env.agents) != len(obs):
            obs = {a: obs[a] for a in env.agents}
        if len(env.events) > n_seen:
            new = env.events[n_seen:]
            n_seen = len(env.events)
            captions = []
            if not detected and any(k == "found" for _, k, _ in new):
                detected = True
                j = next(i for _, k, i in new if k == "found")
                captions.append(f"search: T{j + 1} found")
            captions += [f"R{i + 1} breaks down" for _, k, i in new if k == "breakdown"]
            caught = sum(k == "caught" for _, k, _ in env.events)
            if any(k == "caught" for _, k, _ in new) and caught < n_caught_total:
                captions += [f"T{i + 1} caught" for _, k, i in new if k == "caught"]
            if captions:
                stages.append((", ".join(captions), env.snapshot()))
        if gif_every and env.steps % gif_every == 0:
            grab()
    if gif_every and env.steps % gif_every:
        grab()
    final = env.snapshot()
    events = list(env.events)
    st = env.episode_stats()
    if len(stages) == 1 and st["steps"] > 1:  # nothing happened on the way: show mid-episode
        stages.append(("search (mid-episode)", _snapshot_at(scenario, spec, seed, overrides, st["steps"] // 2)))
    if len(stages) > max_panels - 1:
        stages = stages[: max_panels - 1]
    outcome = "success" if st["success"] else ("collision" if st["collisions"] else "not caught")
    stages.append((f"final trajectories ({outcome})", final))
    env.close()
    return {"stages": stages, "events": events, "dt": dt, "record": st, "frames": frames}


def _snapshot_at(scenario: str, spec: PolicySpec, seed: int, overrides: dict, steps: int) -> dict:
    """Snapshot after `steps` control steps of the (deterministic) episode `seed`."""
    import auv_hunt_env

    env = auv_hunt_env.parallel_env(scenario, **overrides)
    policy = make_policy(spec, env.config)
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    while env.agents and env.steps < steps:
        obs = env.step(policy.act(obs))[0]
        if len(env.agents) != len(obs):
            obs = {a: obs[a] for a in env.agents}
    return env.snapshot()
