"""Cross-play: `--targets A,B,...` runs the benchmark once per target policy and tabulates them side by side.

Each target policy's run is an ordinary benchmark run in OUT/targets-LABEL/ (its own partial.jsonl, identity,
lock, --resume and --overwrite), over the same seeds, so each pursuer policy's episodes are paired across
the columns. OUT/crossplay.json and OUT/crossplay.md: rows = pursuer policies, columns = target policies;
a cell = success rate, hunting time over all episodes (a failure at T_max) with 95% bootstrap intervals,
the pinned fraction, and the paired Wilcoxon test of that hunting time against the first column.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import atomic, outdir
from .spec import BUILTIN_TARGETS, BenchmarkSpec, PolicySpec
from .stats import wilcoxon_table

__all__ = ["ALPHA", "folder_name", "sub_specs", "run_crossplay", "crossplay_table", "format_crossplay"]

ALPHA = 0.05  # a cell's p below this is marked significant


def folder_name(label: str) -> str:
    """The sub-folder of a target policy's run: targets-LABEL, LABEL's unsafe characters as `_`."""
    return "targets-" + re.sub(r"[^A-Za-z0-9._@=+-]+", "_", label)


def _label(t: PolicySpec | None) -> str:
    return BUILTIN_TARGETS if t is None else t.label


def sub_specs(spec: BenchmarkSpec) -> list[tuple[str, BenchmarkSpec]]:
    """(target label, the run's spec) per `spec.crossplay` entry, in order; `ValueError` when two labels share a
    folder name."""
    out = [(_label(t), dataclasses.replace(spec, targets=t, crossplay=None, out=spec.out / folder_name(_label(t))))
           for t in spec.crossplay]
    folders = [s.out.name for _, s in out]
    if len(set(folders)) != len(folders):
        raise ValueError(f"--targets: two entries share a run folder: {folders}")
    return out


def run_crossplay(spec: BenchmarkSpec, run_benchmark: Callable[[BenchmarkSpec], dict]) -> dict:
    """Run (or resume) every target policy's benchmark with `run_benchmark` (`run.run_benchmark`), then write
    OUT/crossplay.json and crossplay.md."""
    subs = sub_specs(spec)
    for _, s in subs:  # a fresh run over a folder holding one is refused before any episode runs
        outdir.check_fresh(s.out, s.resume, s.overwrite)
    results = {label: run_benchmark(s) for label, s in subs}
    table = crossplay_table(results, {label: s.out for label, s in subs})
    atomic.write_json(spec.out / "crossplay.json", table)
    atomic.write_text(spec.out / "crossplay.md", format_crossplay(table))
    return table


def _cell(p: dict) -> dict[str, Any]:
    t = p["all_episodes"]["hunting_time_s"]
    return {"success_rate": p["success_rate"], "success_ci95": p.get("success_ci95"),
            "hunting_time_s_all": {"mean": t["mean"], "ci95": t["ci95"]}, "pinned_fraction": p["pinned_fraction"],
            "seeds": [e["seed"] for e in p["episodes"]]}


def crossplay_table(results: dict[str, dict], folders: dict[str, Path]) -> dict:
    """The cross-play table from each target policy's results.json (first entry: the reference column)."""
    targets = list(results)
    ref = targets[0]
    first = results[ref]
    pursuers = list(first["policies"])
    cells: dict[str, dict[str, Any]] = {}
    for p in pursuers:
        t_max = first["policies"][p]["all_episodes"]["t_max_s"]
        recs = {t: results[t]["policies"][p]["episodes"] for t in targets}
        vs = wilcoxon_table(recs, ref, t_max, all_episodes=True)["vs"]
        cells[p] = {}
        for t in targets:
            cell = _cell(results[t]["policies"][p])
            if t != ref:
                e = vs[t]["all_episodes"]
                h = e["hunting_time_s"]
                cell["vs_reference"] = {"n_pairs": e["n_pairs"], "p": h["p"], "mean_diff_s": h["mean_diff"],
                                        "significant": h["p"] is not None and h["p"] < ALPHA}
            cells[p][t] = cell
    return {"scenario": first["scenario"], "capture_rule": first["capture_rule"], "episodes": first["episodes"],
            "seed": first["seed"], "pursuers": pursuers, "targets": targets, "reference": ref,
            "t_max_s": first["policies"][pursuers[0]]["all_episodes"]["t_max_s"], "alpha": ALPHA,
            "runs": {t: {"folder": folders[t].name, "identity": results[t]["identity"]} for t in targets},
            "cells": cells}


def _ci(v: list[float] | None, fmt: str) -> str:
    return "" if v is None else " [" + ", ".join(format(x, fmt) for x in v) + "]"


def format_crossplay(table: dict) -> str:
    """crossplay.md: the table of `crossplay_table`."""
    ts = table["targets"]
    lines = [f"# Cross-play: {table['scenario']}, {table['episodes']} paired episodes (seed {table['seed']}, "
             f"capture rule {table['capture_rule']})", "",
             "Rows: pursuer policies; columns: target policies, each its own run in "
             + ", ".join(f"`{table['runs'][t]['folder']}/`" for t in ts) + ". A cell: success rate [95% CI]; "
             f"hunting time over all episodes (a failure counted at T_max = {table['t_max_s']:g} s) [95% CI]; "
             f"pinned fraction; p: paired Wilcoxon test of that hunting time against the `{table['reference']}` "
             f"column over the same seeds (* p < {table['alpha']:g}).", "",
             "| pursuers | " + " | ".join(ts) + " |", "|---" * (len(ts) + 1) + "|"]
    for p in table["pursuers"]:
        row = []
        for t in ts:
            c = table["cells"][p][t]
            h = c["hunting_time_s_all"]
            text = (f"{c['success_rate']:.2f}{_ci(c['success_ci95'], '.2f')}; {h['mean']:.1f} s{_ci(h['ci95'], '.1f')}"
                    f"; pinned {c['pinned_fraction']:.2f}")
            if "vs_reference" in c:
                v = c["vs_reference"]
                text += "; p=n/a" if v["p"] is None else f"; p={v['p']:.3g}" + ("*" if v["significant"] else "")
            row.append(text)
        lines.append(f"| {p} | " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"
