"""The paper's numbers and the markdown report: `format_table` (table.md), IPF/PF ratios, per-step timing.

`PAPER`: the paper (Applied Sciences 2018), Table 1 (scenario `comparison`) and the Fig. 8 success rates
(scenario `pso_comparison`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["PAPER", "PAPER_SCENARIO", "PAPER_RATIO", "paper_block", "ratios", "timing", "format_table"]

PAPER = {
    "ipf": {"path_length_m": (845.3, 52.1), "hunting_time_s": (681.9, 30.5), "success": "mostly 100% per batch"},
    "pf": {"path_length_m": (992.7, 75.6), "hunting_time_s": (807.6, 57.3), "success": None},
    "pso": {"path_length_m": None, "hunting_time_s": None, "success": "80-100% per batch"},
}
PAPER_SCENARIO = {"path_length_m": "comparison", "hunting_time_s": "comparison", "success": "pso_comparison"}
PAPER_RATIO = {"path_length_m": 845.3 / 992.7, "hunting_time_s": 681.9 / 807.6}


def paper_block() -> dict:
    """results.json's "paper" entry."""
    return {"table1_comparison": {k: {m: v[m] for m in ("path_length_m", "hunting_time_s")}
                                  for k, v in PAPER.items() if v["path_length_m"]},
            "ratio_comparison": PAPER_RATIO,
            "fig8_pso_comparison_success": {k: v["success"] for k, v in PAPER.items() if v["success"]}}


def ratios(pol: dict, all_episodes: bool = False) -> dict:
    """IPF/PF ratios of the mean path length and hunting time ({} without both policies): means over each
    policy's successful episodes, or with `all_episodes` over all (summaries with `all_episodes`)."""
    if "ipf" not in pol or "pf" not in pol:
        return {}
    if all_episodes and not all("all_episodes" in pol[k] for k in ("ipf", "pf")):
        return {}
    out = {}
    for key in ("path_length_m", "hunting_time_s"):
        a, b = ((pol[k]["all_episodes"] if all_episodes else pol[k])[key]["mean"] for k in ("ipf", "pf"))
        out[key] = None if a is None or b is None or b == 0 else a / b
    return out


def timing(by_policy: dict[str, list[dict]]) -> dict:
    """Mean µs per control step in act() and env.step() of each policy (weighted by the episodes' steps)."""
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


def _fmt(ms: dict, digits: int = 1) -> str:
    if ms["mean"] is None:
        return "-"
    ci = ms.get("ci95")
    return f"{ms['mean']:.{digits}f} ± {ms['std']:.{digits}f}" + ("" if not ci else f" [{_ci(ci, digits)}]")


def _ci(ci: list | None, digits: int = 1) -> str:
    return "-" if not ci else f"{ci[0]:.{digits}f}, {ci[1]:.{digits}f}"


def _fmt_all(ms: dict, digits: int = 1) -> str:
    return "-" if ms["mean"] is None else f"{ms['mean']:.{digits}f} [{_ci(ms.get('ci95'), digits)}]"


def _wil(w: dict | None) -> str:
    return "-" if w is None else f"{_fmt_p(w['path_length_m']['p'])} / {_fmt_p(w['hunting_time_s']['p'])} " \
                                 f"(n={w['n_pairs']})"


def _fmt_p(p: float | None) -> str:
    return "-" if p is None else (f"{p:.2e}" if p < 1e-3 else f"{p:.3f}")


def format_table(results: dict) -> str:
    """Markdown Table 1 analogue with the paper's numbers and the IPF/PF ratios."""
    pol = results["policies"]
    wil = results.get("wilcoxon", {"reference": None, "vs": {}})
    ref = wil["reference"]
    has_all = any("all_episodes" in s for s in pol.values())
    t_max = next((s["all_episodes"]["t_max_s"] for s in pol.values() if "all_episodes" in s), None)
    pinned = results.get("targets", "built-in") != "built-in"  # learned targets: show how much they hug surfaces
    lines = [
        f"Scenario `{results['scenario']}`, capture rule `{results.get('capture_rule', 'hull')}`, "
        f"{results['episodes']} paired episodes per policy "
        f"(seeds {results['seed']}..{results['seed'] + results['episodes'] - 1}); "
        "mean ± std over successful episodes" + (
            " [95% bootstrap interval]; *all episodes*: mean over every episode, a failure counted at "
            f"T_max = {t_max:g} s with its path length at the episode's end [95% bootstrap interval]; "
            "Wilcoxon signed-rank tests paired by seed." if has_all and t_max is not None else "."),
        "",
        "| policy | success | path length (m) | hunting time (s) | n success | "
        + ("pinned fraction | " if pinned else "") + f"Wilcoxon p vs {ref} (path / time) "
        + ("| path, all episodes (m) | time, all episodes (s) | Wilcoxon p, all episodes " if has_all else "")
        + "| paper path (m) | paper time (s) | paper success |",
        "|---|---|---|---|---|---|" + ("---|" if pinned else "") + ("---|---|---|" if has_all else "") + "---|---|---|",
    ]
    for label, s in pol.items():
        w = wil["vs"].get(label)
        paper = {k: v for k, v in PAPER.get(label.split(":")[0], {}).items()
                 if PAPER_SCENARIO[k] == results["scenario"]}  # the paper's numbers for this scenario only
        pp = paper.get("path_length_m")
        pt = paper.get("hunting_time_s")
        alls = ""
        if has_all:
            a = s.get("all_episodes")
            cells = "| - | - " if a is None else \
                f"| {_fmt_all(a['path_length_m'])} | {_fmt_all(a['hunting_time_s'])} "
            alls = cells + f"| {_wil(None if w is None else w.get('all_episodes'))} "
        lines.append(
            f"| {label} | {100 * s['success_rate']:.0f}% | {_fmt(s['path_length_m'])} | {_fmt(s['hunting_time_s'])} "
            f"| {s['n_success']}/{len(s['episodes'])} | "
            + (f"{s.get('pinned_fraction', float('nan')):.3f} | " if pinned else "") + f"{_wil(w)} {alls}"
            f"| {'-' if pp is None else f'{pp[0]} ± {pp[1]}'} "
            f"| {'-' if pt is None else f'{pt[0]} ± {pt[1]}'} | {paper.get('success') or '-'} |"
        )
    rat, rat_all = results.get("ratios", {}), results.get("ratios_all_episodes", {})
    if rat and results["scenario"] != "comparison":
        lines += ["", "(The paper's IPF/PF ratios are for scenario `comparison`.)"]
    if rat:
        lines += ["", "| ratio | ours | paper |", "|---|---|---|"]
        for key, label in (("path_length_m", "path length"), ("hunting_time_s", "hunting time")):
            for which, rr in (("successful episodes", rat), ("all episodes", rat_all)):
                if rr:
                    r = rr.get(key)
                    lines.append(f"| IPF/PF {label}, {which} | {'-' if r is None else f'{r:.3f}'} "
                                 f"| {PAPER_RATIO[key]:.3f} |")
    pushes = {label: s["metrics"] for label, s in pol.items() if s.get("metrics")}
    if pushes:
        lines += ["", "Mean push of each degree per exploring AUV-step, as a fraction of v_A (before the speed clip):",
                  "", "| policy | dispersion | homodromous | district | their sum | exploring pull |",
                  "|---|---|---|---|---|---|"]
        for label, m in pushes.items():
            lines.append(f"| {label} | " + " | ".join(f"{m.get(k, float('nan')):.3f}" for k in (
                "push_dispersion", "push_homodromous", "push_district", "push_total", "explore_pull")) + " |")
    batches = results.get("batches")
    if batches and batches["count"] > 1:
        lines += ["", f"Success rate per batch of {batches['size']} (Fig. 8 analogue):", ""]
        lines += [f"- {label}: " + ", ".join(f"{100 * x:.0f}%" for x in rates)
                  for label, rates in batches["success_rate"].items()]
    tim = results.get("timing")
    if tim:
        lines += ["", f"Wall time {tim['wall_s']:.1f} s with {tim['workers']} worker(s)"
                      + (f" on {tim['backend']}" if tim.get("backend", "local") != "local" else "") + ". "
                      "Mean cost per control step (µs):", "", "| policy | act() | env.step() |", "|---|---|---|"]
        for label, t in tim["per_policy"].items():
            a, e = t["act_us_per_step"], t["env_us_per_step"]
            lines.append(f"| {label} | {'-' if a is None else f'{a:.0f}'} | {'-' if e is None else f'{e:.0f}'} |")
    return "\n".join(lines) + "\n"
