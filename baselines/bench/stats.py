"""Statistics of the episode records (SPEC 5): per-policy summaries, paired Wilcoxon tests, batch success.

Success rate; path length and hunting time mean and sample standard deviation (ddof=1; 0 with one success,
null with none) over the successful episodes; paired Wilcoxon signed-rank test of the reference policy
against each other policy over the seeds where both succeeded.

Because those means are over each policy's own successful episodes (different seed sets), every metric is
also given over all episodes (`all_episodes`), a failure counted at T_max (`t_max`) with its path length at
the episode's end, with the paired Wilcoxon test over all seeds. Means carry a 95% bootstrap interval
(`ci95`, BCa, `scipy.stats.bootstrap` seeded with `BOOT_SEED`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from auv_hunt_env.extras import require

__all__ = ["EPISODE_KEYS", "METRICS", "BOOT_SEED", "bootstrap_ci", "all_episode_values", "summarize",
           "wilcoxon_table", "batch_success"]

EPISODE_KEYS = ("seed", "success", "path_length_m", "hunting_time_s", "steps", "collisions", "captures",
                "pinned_fraction")
METRICS = ("path_length_m", "hunting_time_s")
BOOT_SEED = 0


def bootstrap_ci(x: np.ndarray, seed: int = BOOT_SEED, n_resamples: int = 9999) -> list[float] | None:
    """95% BCa bootstrap interval of the mean of `x` ([v, v] if all equal, None with fewer than 2 values)."""
    bootstrap = require("scipy.stats", "the bootstrap intervals").bootstrap

    x = np.asarray(x, float)
    if len(x) < 2:
        return None
    if np.ptp(x) == 0:
        return [float(x[0]), float(x[0])]
    res = bootstrap((x,), np.mean, n_resamples=n_resamples, confidence_level=0.95, method="BCa",
                    rng=np.random.default_rng(seed))
    lo, hi = res.confidence_interval
    if not (math.isfinite(lo) and math.isfinite(hi)):  # degenerate BCa: fall back to the percentile interval
        res = bootstrap((x,), np.mean, n_resamples=n_resamples, method="percentile", rng=np.random.default_rng(seed))
        lo, hi = res.confidence_interval
    return [float(lo), float(hi)]


def _mean_std(x: np.ndarray, ci: bool = False) -> dict:
    if len(x) == 0:
        return {"mean": None, "std": None, **({"ci95": None} if ci else {})}
    out = {"mean": float(np.mean(x)), "std": float(np.std(x, ddof=1)) if len(x) > 1 else 0.0}
    if ci:
        out["ci95"] = bootstrap_ci(x)
    return out


def all_episode_values(rec: dict, key: str, t_max: float | None) -> float:
    """`rec[key]`, except a failed episode's hunting time, which counts as `t_max` (when given)."""
    if key == "hunting_time_s" and not rec["success"] and t_max is not None:
        return float(t_max)
    return float(rec[key])


def summarize(records: list[dict], t_max: float | None = None, ci: bool = False) -> dict:
    """One policy's entry of results.json from its episode records (any order). With `ci`, the means get
    bootstrap intervals, and `all_episodes` / `success_ci95` are added (failures' time counted at `t_max`);
    records with `metrics` (e.g. IPF's degree pushes) add `metrics`, weighted by `explore_steps`."""
    recs = sorted(records, key=lambda r: r["seed"])
    ok = [r for r in recs if r["success"]]
    out = {
        "success_rate": len(ok) / len(recs) if recs else 0.0,
        "path_length_m": _mean_std(np.array([r["path_length_m"] for r in ok]), ci),
        "hunting_time_s": _mean_std(np.array([r["hunting_time_s"] for r in ok]), ci),
        "n_success": len(ok),
        "pinned_fraction": float(np.mean([r["pinned_fraction"] for r in recs])) if recs else 0.0,
        "episodes": [{k: r[k] for k in EPISODE_KEYS} for r in recs],
    }
    if ci:
        out["success_ci95"] = bootstrap_ci(np.array([float(r["success"]) for r in recs]))
        out["all_episodes"] = {"n": len(recs), "t_max_s": t_max, **{
            k: _mean_std(np.array([all_episode_values(r, k, t_max) for r in recs]), True) for k in METRICS}}
    with_m = [r["metrics"] for r in recs if r.get("metrics")]
    if with_m:
        w = np.array([m.get("explore_steps", 1) for m in with_m], float)
        keys = [k for k in with_m[0] if k != "explore_steps"]
        out["metrics"] = {k: float(np.dot(w, [m[k] for m in with_m]) / max(w.sum(), 1.0)) for k in keys}
        out["metrics"]["explore_steps"] = int(w.sum())
    return out


def _paired(ref: dict, other: dict, seeds: list[int], key: str, t_max: float | None = None) -> dict:
    wilcoxon = require("scipy.stats", "the Wilcoxon test").wilcoxon

    d = np.array([all_episode_values(ref[s], key, t_max) - all_episode_values(other[s], key, t_max)
                  for s in seeds])
    p = None
    if len(d) >= 2 and np.any(d != 0):
        p = float(wilcoxon(d).pvalue)
        p = None if math.isnan(p) else p
    return {"p": p, "median_diff": float(np.median(d)) if len(d) else None}


def wilcoxon_table(by_policy: dict[str, list[dict]], reference: str, t_max: float | None = None,
                   all_episodes: bool = False) -> dict:
    """Paired Wilcoxon signed-rank p-values of `reference` against every other policy, on path length and
    hunting time over the seeds where both succeeded; with `all_episodes`, also over every common seed
    (`all_episodes` entry, failures' time at `t_max`, with `mean_diff`, reference minus other)."""
    ref_all = {r["seed"]: r for r in by_policy[reference]}
    ref = {s: r for s, r in ref_all.items() if r["success"]}
    out = {}
    for label, recs in by_policy.items():
        if label == reference:
            continue
        other_all = {r["seed"]: r for r in recs}
        other = {s: r for s, r in other_all.items() if r["success"]}
        seeds = sorted(set(ref) & set(other))
        entry: dict[str, Any] = {"n_pairs": len(seeds), **{k: _paired(ref, other, seeds, k) for k in METRICS}}
        if all_episodes:
            common = sorted(set(ref_all) & set(other_all))
            entry["all_episodes"] = {"n_pairs": len(common)}
            for k in METRICS:
                e = _paired(ref_all, other_all, common, k, t_max)
                diffs = [all_episode_values(ref_all[s], k, t_max) - all_episode_values(other_all[s], k, t_max)
                         for s in common]
                e["mean_diff"] = float(np.mean(diffs)) if diffs else None
                entry["all_episodes"][k] = e
        out[label] = entry
    return {"reference": reference, "vs": out}


def batch_success(records: list[dict], seed: int, episodes: int, batches: int) -> list[float]:
    """Success rate of each batch (batch b holds seeds seed + b*episodes ... + episodes - 1)."""
    by_seed = {r["seed"]: r["success"] for r in records}
    return [float(np.mean([by_seed[seed + b * episodes + i] for i in range(episodes)])) for b in range(batches)]
