"""Episodes for figures: the benchmark's saved figure episodes, and `record_episode` (paper Figs. 3-6).

The benchmark keeps the final snapshot and events of its first seed per policy in OUT/traces/LABEL.json
(plain json, checked against the run identity), so a resumed run draws trajectories.png without replaying it.
`record_episode` plays one episode and keeps its stages (and GIF frames) for scripts/render_episode.py.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env

from .. import identity as ident
from ..policies.rollout import rollout
from . import atomic, runner
from .spec import BenchmarkSpec, PolicySpec, make_policy, make_targets

__all__ = ["trace_path", "save_trace", "load_trace", "replay_trace", "record_episode"]


# the benchmark's figure episodes ------------------------------------------------------------


def trace_path(spec: BenchmarkSpec, label: str) -> Path:
    safe = "".join(c if c.isalnum() or c in "-_.@" else "_" for c in label)
    return spec.out / "traces" / f"{safe}.json"


def _encode(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return {"__ndarray__": x.tolist(), "dtype": x.dtype.str}
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, dict):
        return {k: _encode(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_encode(v) for v in x]
    return x


def _decode(x: Any) -> Any:
    if isinstance(x, dict):
        if set(x) == {"__ndarray__", "dtype"}:
            return np.asarray(x["__ndarray__"], dtype=np.dtype(x["dtype"]))
        return {k: _decode(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_decode(v) for v in x]
    return x


def save_trace(spec: BenchmarkSpec, identity: dict, res: dict) -> None:
    """Keep the figure episode (a `run_job` result with its snapshot + events) as json (nothing to unpickle)."""
    rec = res["record"]
    blob = {"run": ident.digest(identity), "seed": rec["seed"], "trace": _encode(res)}
    path = trace_path(spec, rec["policy"])
    atomic.check_inside(spec.out, path)  # a linked traces/ (or file) is refused, not written through
    atomic.write_text(path, json.dumps(blob, allow_nan=False))


def load_trace(spec: BenchmarkSpec, identity: dict, label: str, seed: int) -> dict | None:
    """The saved figure episode of `label` at `seed` of this very run (same identity), else None."""
    path = trace_path(spec, label)
    try:
        atomic.check_inside(spec.out, path)
        with atomic.open_nofollow(path) as f:
            blob = json.load(f)
    except (OSError, ValueError):  # missing, linked or damaged: the episode is replayed instead
        return None
    ok = isinstance(blob, dict) and blob.get("run") == ident.digest(identity) and blob.get("seed") == seed
    if not ok:
        return None
    try:
        tr = _decode(blob["trace"])
        tr["events"] = [tuple(e) for e in tr["events"]]
        return tr if {"record", "snapshot", "dt"} <= set(tr) else None
    except (KeyError, TypeError, ValueError):
        return None


def replay_trace(spec: BenchmarkSpec, p: PolicySpec, seed: int) -> dict:
    """Play the figure episode again in this process (episodes are deterministic per seed)."""
    runner.init_worker(spec.scenario, spec.overrides, targets=spec.targets)
    return runner.run_job((p, seed, True))


# one episode at its stages ----------------------------------------------------------------


class _Stages:
    """`rollout` hooks keeping the stages (and every `gif_every`-th frame) of one episode."""

    def __init__(self, gif_every: int | None):
        self.gif_every = gif_every
        self.stages: list[tuple[str, dict]] = []
        self.frames: list[np.ndarray] = []
        self.use_env_render = True
        self.n_seen, self.detected = 0, False

    def grab(self, env) -> None:
        if self.use_env_render:
            try:
                img = env.render()
            except ImportError:  # env without a renderer module: draw the snapshot instead
                img, self.use_env_render = None, False
            if img is not None:
                self.frames.append(np.asarray(img))
                return
        from . import figures

        self.frames.append(figures.frame_image(env.snapshot(), env.events, env.config.dt))

    def on_reset(self, env) -> None:
        self.stages.append(("initial state", env.snapshot()))
        self.n_seen, self.detected = len(env.events), bool(env.events)
        if self.gif_every:
            self.grab(env)

    def on_step(self, env, agents_before, out) -> None:
        if len(env.events) > self.n_seen:
            new = env.events[self.n_seen:]
            self.n_seen = len(env.events)
            captions = []
            if not self.detected and any(k == "found" for _, k, _ in new):
                self.detected = True
                j = next(i for _, k, i in new if k == "found")
                captions.append(f"search: T{j + 1} found")
            captions += [f"R{i + 1} breaks down" for _, k, i in new if k == "breakdown"]
            caught = sum(k == "caught" for _, k, _ in env.events)
            if any(k == "caught" for _, k, _ in new) and caught < env.config.n_targets:
                captions += [f"T{i + 1} caught" for _, k, i in new if k == "caught"]
            if captions:
                self.stages.append((", ".join(captions), env.snapshot()))
        if self.gif_every and env.steps % self.gif_every == 0:
            self.grab(env)


def record_episode(scenario: str, spec: PolicySpec, seed: int, overrides: dict | None = None,
                   gif_every: int | None = None, max_panels: int = 5, targets: PolicySpec | None = None) -> dict:
    """Play one episode and keep the paper's stages (Figs. 3-6): initial state, first detection
    (or mid-episode), each breakdown, each capture before the last, final state.

    Returns {"stages": [(caption, snapshot)], "events", "dt", "record", "frames"} where `frames`
    (with `gif_every`) are RGB arrays of every `gif_every`-th step from the env's rgb_array renderer,
    or matplotlib drawings of snapshots when the env has no renderer.
    """
    overrides = dict(overrides or {}) | ({"learners": "all"} if targets is not None else {})
    env = auv_hunt_env.parallel_env(scenario, render_mode="rgb_array" if gif_every else None, **overrides)
    rec = _Stages(gif_every)
    tpol = make_targets(targets, env.config) if targets is not None else None
    st = rollout(env, make_policy(spec, env.config), seed, targets=tpol, on_step=rec.on_step,
                 on_reset=rec.on_reset).stats
    if gif_every and env.steps % gif_every:
        rec.grab(env)
    final = env.snapshot()
    events = list(env.events)
    stages = rec.stages
    if len(stages) == 1 and st["steps"] > 1:  # nothing happened on the way: show mid-episode
        stages.append(("search (mid-episode)", _snapshot_at(scenario, spec, seed, overrides, st["steps"] // 2,
                                                            targets)))
    if len(stages) > max_panels - 1:
        stages = stages[: max_panels - 1]
    outcome = "success" if st["success"] else ("collision" if st["collisions"] else "not caught")
    stages.append((f"final trajectories ({outcome})", final))
    env.close()
    return {"stages": stages, "events": events, "dt": env.config.dt, "record": st, "frames": rec.frames}


def _snapshot_at(scenario: str, spec: PolicySpec, seed: int, overrides: dict, steps: int,
                 targets: PolicySpec | None = None) -> dict:
    """Snapshot after `steps` control steps of the (deterministic) episode `seed`."""
    env = auv_hunt_env.parallel_env(scenario, **overrides)
    tpol = make_targets(targets, env.config) if targets is not None else None
    rollout(env, make_policy(spec, env.config), seed, targets=tpol, max_steps=steps)
    return env.snapshot()
