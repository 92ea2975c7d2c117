"""The ablation of IPF (`scripts/benchmark.py --ablation`): full IPF, IPF without each degree, without all
three (= `pf`), without each rule beyond the paper, and with the paper's rules only, paired on the same seeds.

`VARIANTS` lists (entry of `--policies`, what is off); `table(results)` is results.json's `ablation` section
(one row per variant: success, all-episode means with bootstrap intervals, the paired difference and
Wilcoxon p against full IPF over all episodes, the degree pushes); `format_table` is ablation.md.
"""

from __future__ import annotations

from typing import Any

__all__ = ["VARIANTS", "RULES", "POLICIES", "table", "format_table"]

RULES = ("goal_exclusion", "sonar_memory", "safety_filter", "local_escape", "waiting_ring", "ring_staging",
         "wall_capture", "wall_align")  # the switches of the rules beyond the paper (FieldParams, RingParams)
_PAPER_ONLY = ";".join(f"{r}=False" for r in RULES)

VARIANTS: tuple[tuple[str, str], ...] = (
    ("ipf", "nothing (full IPF)"),
    ("ipf[w_dispersion=0]", "dispersion degree"),
    ("ipf[w_homodromous=0]", "homodromous degree"),
    ("ipf[w_district=0]", "district degree"),
    ("pf", "all three degrees (= pf)"),
    ("ipf[goal_exclusion=False]", "goal exclusion (explorers avoid each other's goal cells)"),
    ("ipf[sonar_memory=False]", "60 s sonar memory"),
    ("ipf[safety_filter=False]", "safety velocity filter"),
    ("ipf[local_escape=False]", "local-minimum escape (SPEC's, not the paper's)"),
    ("ipf[waiting_ring=False]", "waiting ring outside the target's sensing range"),
    ("ipf[ring_staging=False]", "ring shrinking in stages"),
    ("ipf[wall_capture=False]", "capture of wall-pinned targets"),
    ("ipf[wall_align=False]", "ring turned symmetric at surfaces"),
    (f"ipf[{_PAPER_ONLY}]", "every rule beyond the paper (the paper's IPF only)"),
    (f"pf[{_PAPER_ONLY}]", "the degrees and every rule beyond the paper"),
)
POLICIES = ",".join(entry for entry, _ in VARIANTS)  # the run's --policies, in order (full IPF the reference)


def table(results: dict) -> list[dict[str, Any]]:
    """results.json's `ablation` rows from a benchmark run of `POLICIES` (its policies in their order)."""
    labels = list(results["policies"])
    pol, vs = results["policies"], results["wilcoxon"]["vs"]
    rows = []
    for (_, off), label in zip(VARIANTS, labels):
        s = pol[label]
        a = s["all_episodes"]
        w = vs.get(label, {}).get("all_episodes")
        rows.append({
            "label": label, "off": off, "success_rate": s["success_rate"], "success_ci95": s["success_ci95"],
            "hunting_time_s_all": a["hunting_time_s"], "path_length_m_all": a["path_length_m"],
            "hunting_time_s_success": s["hunting_time_s"],
            "time_diff_vs_ipf_s": None if w is None else -w["hunting_time_s"]["mean_diff"],
            "wilcoxon_p_time_vs_ipf": None if w is None else w["hunting_time_s"]["p"],
            "wilcoxon_p_path_vs_ipf": None if w is None else w["path_length_m"]["p"],
            "pushes": s.get("metrics"),
        })
    return rows


def _p(p: float | None) -> str:
    return "-" if p is None else (f"{p:.1e}" if p < 1e-3 else f"{p:.3f}")


def _m(ms: dict) -> str:
    ci = ms.get("ci95")
    return "-" if ms["mean"] is None else f"{ms['mean']:.1f} [{ci[0]:.1f}, {ci[1]:.1f}]" if ci else \
        f"{ms['mean']:.1f}"


def format_table(results: dict) -> str:
    """ablation.md: the `ablation` rows as a markdown table."""
    rows = results.get("ablation") or table(results)
    t_max = next(iter(results["policies"].values()))["all_episodes"]["t_max_s"]
    lines = [
        f"Ablation of IPF, scenario `{results['scenario']}`, {results['episodes']} paired episodes (seeds "
        f"{results['seed']}..{results['seed'] + results['episodes'] - 1}). Means over all episodes, a failure "
        f"counted at T_max = {t_max:g} s (path at the episode's end), [95% bootstrap interval]; Δ time and "
        "Wilcoxon p: paired by seed against full IPF. Pushes: mean per exploring AUV-step, fraction of v_A.",
        "",
        "| variant | off | success | time, all (s) | Δ time vs ipf (s) | p time | path, all (m) | p path "
        "| push D / H / DD |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    foot = ["", f"`all rules off`: `{_PAPER_ONLY}`."]
    for r in rows:
        pu = r["pushes"]
        push = "-" if not pu else " / ".join(f"{pu[k]:.3f}" for k in ("push_dispersion", "push_homodromous",
                                                                        "push_district"))
        d = r["time_diff_vs_ipf_s"]
        name = r["label"].replace(_PAPER_ONLY, "all rules off")
        lines.append(
            f"| `{name}` | {r['off']} | {100 * r['success_rate']:.0f}% | {_m(r['hunting_time_s_all'])} "
            f"| {'-' if d is None else f'{d + 0.0:+.1f}'} | {_p(r['wilcoxon_p_time_vs_ipf'])} "
            f"| {_m(r['path_length_m_all'])} | {_p(r['wilcoxon_p_path_vs_ipf'])} | {push} |")
    return "\n".join(lines + foot) + "\n"
