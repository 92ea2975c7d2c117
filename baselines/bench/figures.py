"""Paper-style figures (matplotlib, Agg) from `env.snapshot()` and `env.events`.

`draw_world` draws one panel like the paper's Figs. 3-7: walls, obstacles
filled grey (moving ones hatched), AUV trails R1..Rn in distinct colours with
start squares, target trails T1.. dashed with start triangles, diamonds where a
target was first found, stars and the capture circle where it was caught, and
crosses where an AUV broke down. `success_curve_figure` draws the training scripts' success
curves. Every file is written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from auv_hunt_env.extras import require

from . import atomic
from .report import PAPER

require("matplotlib", "drawing figures").use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle as CirclePatch  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

__all__ = ["draw_world", "trajectories_figure", "metrics_figure", "success_batch_figure", "benchmark_figures",
           "stages_figure", "frame_image", "success_curve_figure"]

AUV_COLOURS = tuple(c for k, c in enumerate(plt.get_cmap("tab10").colors) if k != 3)  # red is for targets
TARGET_COLOURS = ("#d62728", "#000000", "#bcbd22", "#8c1a11")
POLICY_COLOURS = {"ipf": "#1f77b4", "pf": "#ff7f0e", "pso": "#2ca02c"}


def _policy_colour(label: str, k: int) -> Any:
    return POLICY_COLOURS.get(label.split(":")[0], AUV_COLOURS[(k + 3) % len(AUV_COLOURS)])


def draw_world(ax, snap: dict, events: list | tuple = (), dt: float | None = None, title: str | None = None,
               legend: bool = True) -> None:
    """Draw the snapshot `snap` with the `events` up to its time on `ax`."""
    size = float(snap["size"])
    trails = np.asarray(snap["trails"])
    n_auv = len(snap["auv_pos"])
    steps = len(trails) - 1
    if dt is None:
        dt = float(snap["time"]) / steps if steps else 1.0
    ax.add_patch(Rectangle((0, 0), size, size, fill=False, lw=2.5, ec="black", zorder=5))
    for x, y, r in np.asarray(snap["circles"]).reshape(-1, 3):
        ax.add_patch(CirclePatch((x, y), r, fc="0.6", ec="0.3", zorder=1))
    for poly in snap["polygons"]:
        ax.add_patch(PolygonPatch(np.asarray(poly), closed=True, fc="0.6", ec="0.3", zorder=1))
    for x, y, r in np.asarray(snap["dynamic"]).reshape(-1, 3):
        ax.add_patch(CirclePatch((x, y), r, fc="0.8", ec="0.3", hatch="///", zorder=1))
    for i in range(n_auv):
        c = AUV_COLOURS[i % len(AUV_COLOURS)]
        tr = trails[:, i]
        ax.plot(tr[:, 0], tr[:, 1], "-", color=c, lw=1.2, label=f"R{i + 1}", zorder=3)
        ax.plot(*tr[0], "s", color=c, ms=6, mfc="white", mew=1.5, zorder=4)
        if snap["auv_working"][i]:
            ax.plot(*tr[-1], "o", color=c, ms=5, zorder=4)
    for j in range(trails.shape[1] - n_auv):
        c = TARGET_COLOURS[j % len(TARGET_COLOURS)]
        tr = trails[:, n_auv + j]
        ax.plot(tr[:, 0], tr[:, 1], "--", color=c, lw=1.4, label=f"T{j + 1}", zorder=3)
        ax.plot(*tr[0], "^", color=c, ms=8, mfc="white", mew=1.5, zorder=4)
        ax.plot(*tr[-1], "^", color=c, ms=7, zorder=4)
    t_now = float(snap["time"])
    for t, kind, idx in events:
        if t > t_now + 1e-9:
            continue
        k = min(int(round(t / dt)), steps)
        if kind == "caught":
            p = trails[k, n_auv + idx]
            ax.plot(*p, "*", color="gold", mec="black", ms=16, zorder=6)
            ax.add_patch(CirclePatch(p, float(snap["capture_radius"]), fill=False, ls=":", ec="black", zorder=6))
        elif kind == "breakdown":
            ax.plot(*trails[k, idx], "x", color="black", ms=11, mew=2.5, zorder=6)
        elif kind == "found":
            ax.plot(*trails[k, n_auv + idx], "D", color=TARGET_COLOURS[idx % len(TARGET_COLOURS)], mec="black",
                    ms=6, zorder=6)
    ax.set_xlim(-2, size + 2)
    ax.set_ylim(-2, size + 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title, fontsize=10)
    if legend:
        ax.legend(loc="upper left", fontsize=7, ncol=2, framealpha=0.8)


def _save(fig, path: str | Path, dpi: int = 110, **layout: Any) -> Path:
    """`fig.tight_layout(**layout)`, write it to `path` atomically, close it; returns the path."""
    fig.tight_layout(**layout)
    out = atomic.save_figure(fig, path, dpi=dpi)
    plt.close(fig)
    return out


def success_curve_figure(lines: list[tuple[Any, Any, str, dict]], path: str | Path, title: str, xlabel: str,
                         ylabel: str, figsize: tuple[float, float] = (6, 3.5),
                         legend_fontsize: float | None = None) -> Path:
    """A training curve: success rates in [0, 1] against `xlabel`, one `ax.plot(xs, ys, fmt, **kwargs)` per
    entry of `lines`; a legend when `legend_fontsize` is given."""
    fig, ax = plt.subplots(figsize=figsize)
    for xs, ys, fmt, kwargs in lines:
        ax.plot(xs, ys, fmt, **kwargs)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    if legend_fontsize is not None:
        ax.legend(fontsize=legend_fontsize)
    ax.set_title(title, fontsize=9)
    return _save(fig, path)


def _figure_legend(fig, ax) -> None:
    """One legend for all panels, below them (keeps the trails visible)."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 10), fontsize=8, frameon=False)


def _outcome(snap: dict, events: list) -> str:
    caught = int(np.sum(snap["target_caught"]))
    broken = sum(kind == "breakdown" and t <= float(snap["time"]) + 1e-9 for t, kind, _ in events)
    return f"t = {float(snap['time']):.0f} s, caught {caught}/{len(snap['target_caught'])}" + (
        f", {broken} breakdown(s)" if broken else "")


def trajectories_figure(traces: dict[str, dict], path: str | Path, seed: int | None = None) -> Path:
    """One panel per policy of the same (paired) episode."""
    n = len(traces)
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 5.2), squeeze=False)
    for ax, (label, tr) in zip(axes[0], traces.items(), strict=True):
        rec = tr.get("record", {})
        status = "success" if rec.get("success") else ("collision" if rec.get("collisions") else "not caught")
        draw_world(ax, tr["snapshot"], tr["events"], tr.get("dt"),
                   title=f"{label.upper()}: {status}, {_outcome(tr['snapshot'], tr['events'])}", legend=False)
    _figure_legend(fig, axes[0, 0])
    if seed is not None:
        fig.suptitle(f"Trajectories, seed {seed} (squares/triangles: starts; diamonds: target found; "
                     "stars: caught; x: breakdown)", fontsize=10)
    return _save(fig, path, rect=(0, 0.07, 1, 0.95))


def metrics_figure(results: dict, path: str | Path) -> Path:
    """Box plots of path length and hunting time over successful episodes, paper mean ± std beside them."""
    labels = list(results["policies"])
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ax, key, unit in ((axes[0], "path_length_m", "total path length (m)"),
                          (axes[1], "hunting_time_s", "hunting time (s)")):
        data = [[e[key] for e in results["policies"][lab]["episodes"] if e["success"]] for lab in labels]
        pos = np.arange(len(labels))
        keep = [k for k, d in enumerate(data) if d]
        if keep:
            bp = ax.boxplot([data[k] for k in keep], positions=pos[keep], widths=0.5, patch_artist=True)
            for patch, k in zip(bp["boxes"], keep, strict=True):
                patch.set_facecolor(_policy_colour(labels[k], k))
                patch.set_alpha(0.6)
        for k, lab in enumerate(labels):
            ref = PAPER.get(lab.split(":")[0], {}).get(key) if results["scenario"] == "comparison" else None
            if ref:
                ax.errorbar(k + 0.35, ref[0], yerr=ref[1], fmt="D", color="black", capsize=4,
                            label="paper mean ± std" if k == 0 or not ax.get_legend_handles_labels()[0] else None)
            if not data[k]:
                ax.text(k, 0.5, "no success", transform=ax.get_xaxis_transform(), ha="center", fontsize=8)
        ax.set_xticks(pos, [f"{lab}\n{len(d)} ok" for lab, d in zip(labels, data, strict=True)])
        ax.set_ylabel(unit)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle(f"{results['scenario']}: {results['episodes']} paired episodes (successful ones)", fontsize=11)
    return _save(fig, path)


def success_batch_figure(results: dict, path: str | Path) -> Path:
    """Fig. 8 analogue: success rate per batch per policy (lines over > 3 batches, else grouped bars)."""
    rates = results["batches"]["success_rate"]
    labels = list(rates)
    n_b = results["batches"]["count"]
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    x = np.arange(n_b)
    width = 0.8 / len(labels)
    for k, lab in enumerate(labels):
        y = 100 * np.asarray(rates[lab])
        if n_b > 3:  # the paper's Fig. 8 style: one line per policy over the batches
            ax.plot(x, y, "o-", label=lab, color=_policy_colour(lab, k), lw=1.5, ms=5)
        else:
            bars = ax.bar(x + (k - (len(labels) - 1) / 2) * width, y, width, label=lab, color=_policy_colour(lab, k))
            ax.bar_label(bars, fmt="%.0f%%", fontsize=8)
    ax.set_xticks(x, [str(b + 1) for b in range(n_b)])
    ax.set_xlabel(f"batch ({results['batches']['size']} episodes each)")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 105)
    ax.axhline(80, color="0.5", ls=":", lw=1)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(f"{results['scenario']}: success rate per batch", fontsize=11)
    return _save(fig, path)


def ablation_figure(results: dict, path: str | Path) -> Path:
    """The ablation: success rate and all-episode mean hunting time per variant, with 95% bootstrap intervals."""
    rows = results["ablation"]
    y = np.arange(len(rows))[::-1]
    fig, axes = plt.subplots(1, 2, figsize=(11, 0.42 * len(rows) + 1.6), sharey=True)
    for ax, key, unit, scale in ((axes[0], "success", "success rate (%)", 100.0),
                                 (axes[1], "time", "hunting time, all episodes (s)", 1.0)):
        m = np.array([r["success_rate"] if key == "success" else r["hunting_time_s_all"]["mean"] for r in rows])
        ci = [r["success_ci95"] if key == "success" else r["hunting_time_s_all"]["ci95"] for r in rows]
        lo = np.array([m[k] - (c[0] if c else m[k]) for k, c in enumerate(ci)])
        hi = np.array([(c[1] if c else m[k]) - m[k] for k, c in enumerate(ci)])
        colours = ["tab:blue" if r["label"] == "ipf" else "tab:orange" if r["label"].startswith("pf") else "0.6"
                   for r in rows]
        ax.barh(y, scale * m, xerr=scale * np.stack([lo, hi]), color=colours, capsize=3)
        ax.axvline(scale * m[0], color="tab:blue", lw=0.8, ls=":")
        ax.set_xlabel(unit)
    names = [r["label"] if "goal_exclusion=False;" not in r["label"] else r["label"].split("[")[0] + "[all rules off]"
             for r in rows]
    axes[0].set_yticks(y, names, fontsize=8)
    axes[0].set_xlim(0, 105)
    fig.suptitle(f"Ablation of IPF, {results['scenario']}, {results['episodes']} paired episodes from seed "
                 f"{results['seed']} (95% bootstrap intervals; failures at T_max)", fontsize=10)
    return _save(fig, path)


def benchmark_figures(results: dict, traces: dict[str, dict], out: str | Path) -> list[Path]:
    """metrics.png, success_per_batch.png and trajectories.png (first seed) in `out`."""
    out = Path(out)
    return [
        metrics_figure(results, out / "metrics.png"),
        success_batch_figure(results, out / "success_per_batch.png"),
        trajectories_figure({lab: traces[lab] for lab in results["policies"] if lab in traces},
                            out / "trajectories.png", seed=results["seed"]),
    ]


def stages_figure(stages: list[tuple[str, dict]], events: list, dt: float, path: str | Path,
                  title: str | None = None) -> Path:
    """Panels (a), (b), ... of one episode at the given (caption, snapshot) stages (paper Figs. 3-6)."""
    n = len(stages)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.4 * cols, 4.6 * rows + 0.6), squeeze=False)
    flat = axes.ravel()
    for k, (caption, snap) in enumerate(stages):
        draw_world(flat[k], snap, events, dt, title=f"({chr(97 + k)}) {caption}\n{_outcome(snap, events)}",
                   legend=False)
    for ax in flat[n:]:
        ax.set_axis_off()
    _figure_legend(fig, flat[0])
    if title:
        fig.suptitle(title, fontsize=11)
    height = 4.6 * rows + 0.6
    return _save(fig, path, dpi=100, rect=(0, 0.5 / height, 1, 1 - 0.3 / height), h_pad=1.5)


def frame_image(snap: dict, events: list, dt: float, px: int = 320) -> np.ndarray:
    """An (px, px, 3) uint8 frame of the snapshot (matplotlib; for GIFs when the env has no renderer)."""
    fig = plt.figure(figsize=(px / 80, px / 80), dpi=80)
    ax = fig.add_axes((0, 0, 1, 1))
    draw_world(ax, snap, events, dt, legend=False)
    ax.set_axis_off()
    ax.text(2, float(snap["size"]) - 2, f"t = {float(snap['time']):.0f} s", va="top", fontsize=8, zorder=7)
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return img
