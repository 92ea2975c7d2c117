"""The benchmark run: `run_benchmark(spec)` and `main(argv)` (scripts/benchmark.py).

Episode `k` uses seed `seed + k` for every policy (same layout and starts: paired episodes). The jobs
(policy, seed) not yet in OUT/partial.jsonl run on a backend of `runner`; each finished episode is appended
to the log as it arrives. Then the statistics, OUT/results.json, OUT/table.md and the figures (all written
atomically).
"""

from __future__ import annotations

import functools
import time
from typing import Any

import auv_hunt_env
from auv_hunt_env.extras import require_installed

from . import ablation, atomic, crossplay, log, outdir, report, runid, runner, traces
from .spec import BenchmarkSpec, parse_args
from .stats import batch_success, summarize, wilcoxon_table

__all__ = ["run_benchmark", "main"]


def run_benchmark(spec: BenchmarkSpec) -> dict:
    """Run (or resume) the benchmark described by `spec`; write OUT/*; return the results dict.

    Holds the lock of OUT throughout (`outdir.claim`): one writer per folder."""
    require_installed(("tqdm", "scipy", *(("matplotlib",) if spec.figures else ())), "the benchmark")  # before any work
    lock = outdir.claim(spec.out, spec.resume, spec.overwrite)
    try:
        return _run(spec, lock)
    except OSError as e:  # e.g. a full disk: one line naming the file; the episodes logged so far are kept
        raise ValueError(f"{e.filename or spec.out}: {e.strerror or e}; the episodes logged so far are kept: "
                         f"{atomic.remedy(e)}") from None
    finally:
        outdir.release(lock)


def _run(spec: BenchmarkSpec, lock) -> dict:
    from tqdm import tqdm

    t_start = time.perf_counter()
    identity = runid.run_identity(spec)
    done = log.load(spec, identity) if spec.resume else {}
    first = spec.seed
    jobs = [(p, s, s == first) for s in spec.seeds for p in spec.policies if (p.label, s) not in done]
    records = dict(done)
    figure_eps: dict[str, dict] = {}
    n_all = len(spec.seeds) * len(spec.policies)
    with log.open_log(spec, identity, fresh=not spec.resume) as f, \
            tqdm(total=n_all, initial=n_all - len(jobs), desc="episodes", unit="ep", disable=spec.quiet,
                 dynamic_ncols=True) as bar:

        def on_result(res: dict) -> None:
            outdir.check_held(lock, spec.out)
            rec = log.append(f, res["record"], identity)
            records[(rec["policy"], rec["seed"])] = rec
            if "snapshot" in res:
                figure_eps[rec["policy"]] = res
                traces.save_trace(spec, identity, res)
            bar.update(1)

        init = functools.partial(runner.init_worker, spec.scenario, spec.overrides, targets=spec.targets)
        workers = runner.execute(jobs, init, spec.workers, on_result, backend=spec.backend, address=spec.address)
    episodes_wall = time.perf_counter() - t_start
    wanted = set(spec.seeds)
    by_policy = {p.label: [r for (lab, s), r in records.items() if lab == p.label and s in wanted]
                 for p in spec.policies}
    cfg = auv_hunt_env.make_scenario(spec.scenario, **spec.overrides)
    t_max = cfg.max_cycles * cfg.dt
    policies = {label: summarize(recs, t_max, ci=True) for label, recs in by_policy.items()}
    results: dict[str, Any] = {
        "scenario": spec.scenario, "capture_rule": cfg.capture_rule, "episodes": spec.n_total, "seed": spec.seed,
        "policies": policies,
        "overrides": {k: repr(v) for k, v in spec.overrides.items()},
        "targets": spec.targets.label if spec.targets is not None else "built-in",
        "wilcoxon": wilcoxon_table(by_policy, spec.reference, t_max, all_episodes=True),
        "ratios": report.ratios(policies),
        "ratios_all_episodes": report.ratios(policies, all_episodes=True),
        "batches": {"count": spec.batches, "size": spec.episodes,
                    "success_rate": {lab: batch_success(recs, spec.seed, spec.episodes, spec.batches)
                                     for lab, recs in by_policy.items()}},
        "paper": report.paper_block(),
        "identity": identity,
    }
    if spec.ablation:
        results["ablation"] = ablation.table(results)
    if spec.figures and not spec.ablation:  # the ablation draws ablation.png instead
        from . import figures

        for p in spec.policies:
            if p.label not in figure_eps:  # resumed run: the saved trace, else replay (deterministic per seed)
                figure_eps[p.label] = (traces.load_trace(spec, identity, p.label, first)
                                       or traces.replay_trace(spec, p, first))
        figures.benchmark_figures(results, figure_eps, spec.out)
    results["timing"] = {"wall_s": time.perf_counter() - t_start, "episodes_wall_s": episodes_wall,
                         "workers": workers, "backend": spec.backend, "episodes_run": len(jobs),
                         "episodes_resumed": n_all - len(jobs), "per_policy": report.timing(by_policy)}
    atomic.write_json(spec.out / "results.json", results)
    atomic.write_text(spec.out / "table.md", report.format_table(results))
    if spec.ablation:
        atomic.write_text(spec.out / "ablation.md", ablation.format_table(results))
        if spec.figures:
            from . import figures

            figures.ablation_figure(results, spec.out / "ablation.png")
    return results


def main(argv: list[str] | None = None, prog: str = "benchmark.py") -> dict:
    """Command-line entry point of scripts/benchmark.py and `auv-hunt benchmark`: the results dict, or with
    several `--targets` the cross-play table (`crossplay.run_crossplay`)."""
    spec = parse_args(argv, prog)
    if spec.crossplay is not None:  # --targets A,B,...: one run per target policy, then the cross-play table
        table = crossplay.run_crossplay(spec, run_benchmark)
        if not spec.quiet:
            print(crossplay.format_crossplay(table))
            print(f"wrote {spec.out}/crossplay.json, crossplay.md and one run per target policy in "
                  + ", ".join(f"{spec.out}/{r['folder']}/" for r in table["runs"].values()))
        return table
    results = run_benchmark(spec)
    if not spec.quiet:
        print(report.format_table(results))
        if spec.ablation:
            print(ablation.format_table(results))
        print(f"wrote {spec.out}/results.json, table.md"
              + (", ablation.md" if spec.ablation else "")
              + (", metrics.png, success_per_batch.png, trajectories.png" if spec.figures and not spec.ablation
                 else "")
              + (", ablation.png" if spec.ablation and spec.figures else ""))
    return results
