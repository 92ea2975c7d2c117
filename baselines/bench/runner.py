"""Executing the benchmark's jobs: one job = one episode `(policy spec, seed, keep the trace)`.

The worker side: `init_worker(scenario, overrides)` builds the env of this process once, `run_job(job)` plays
one episode in it (`baselines.rollout`) and returns `{"record": ...}` (plus the final snapshot and events
with `trace`).

The backends run `run_job` for every job and hand each result to `on_result` in this process as it finishes
(in any order): `execute(jobs, init, workers, on_result, backend="local")`. `init(pooled)` prepares each
worker process (`pooled`: several workers share the cores). `backend` is a name of `BACKENDS` or a `Backend`
object (`get_backend("ray", address=...)`):
  local  this machine: in-process for one worker, else a multiprocessing pool
  ray    Ray actors on a local Ray instance or a cluster (`ray_backend`; Ray imported only when used)
Any caller (the benchmark, a sweep, a calibration) gets every backend through `execute`. `workers=None`:
all the backend's CPUs.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable
from typing import Any, Protocol

import auv_hunt_env

from ..policies.rollout import Rollout, rollout
from .ray_backend import RayBackend
from .spec import PolicySpec, make_policy, make_targets

__all__ = ["Job", "init_worker", "run_job", "episode_record", "Backend", "LocalBackend", "BACKENDS", "get_backend",
           "execute"]

Job = tuple[PolicySpec, int, bool]  # (policy, seed, keep the final snapshot and events)
OnResult = Callable[[dict], None]

# the worker side -------------------------------------------------------------------

_WORKER: dict[str, Any] = {}


def init_worker(scenario: str, overrides: dict, pooled: bool = False, targets: PolicySpec | None = None) -> None:
    """Build this process's env (and forget its policies); `pooled`: one torch thread per worker; `targets`:
    a team policy drives the targets (the env then has learners="all")."""
    _WORKER.clear()
    _WORKER["pooled"] = pooled
    extra = {"learners": "all"} if targets is not None else {}
    _WORKER["env"] = env = auv_hunt_env.parallel_env(scenario, **overrides, **extra)
    _WORKER["policies"] = {}
    _WORKER["targets"] = make_targets(targets, env.config) if targets is not None else None


def episode_record(label: str, seed: int, ro: Rollout, policy: Any = None) -> dict:
    """The benchmark's record of one episode (a line of partial.jsonl); a `policy` with `episode_metrics()`
    (e.g. IPF's degree pushes) adds them as `metrics`."""
    st = ro.stats
    n = max(st["steps"], 1)
    rec = {
        "policy": label, "seed": int(seed), "success": bool(st["success"]),
        "path_length_m": float(st["total_path_length_m"]), "hunting_time_s": float(st["hunting_time_s"]),
        "steps": int(st["steps"]), "collisions": int(st["collisions"]), "captures": int(st["captures"]),
        "breakdowns": int(st["breakdowns"]), "coverage": float(st["coverage"]),
        "pinned_fraction": float(st["pinned_fraction"]), "act_us": 1e6 * ro.act_s / n, "env_us": 1e6 * ro.env_s / n,
    }
    extra = getattr(policy, "episode_metrics", None)
    if extra is not None:
        rec["metrics"] = extra()
    return rec


def run_job(job: Job) -> dict:
    """Run one episode of `job = (policy spec, seed, trace)` in this process's env (call `init_worker` first).

    Returns {"record"}; with `trace`, also the final "snapshot", the "events" and "dt".
    """
    spec, seed, trace = job
    env = _WORKER["env"]
    pols = _WORKER["policies"]
    if spec.label not in pols:
        pols[spec.label] = make_policy(spec, env.config)
        if _WORKER.get("pooled") and "torch" in sys.modules:  # one thread per worker process
            sys.modules["torch"].set_num_threads(1)
    ro = rollout(env, pols[spec.label], seed, targets=_WORKER.get("targets"))
    rec = episode_record(spec.label, seed, ro, pols[spec.label])
    if trace:
        return {"record": rec, "snapshot": env.snapshot(), "events": list(env.events), "dt": env.config.dt}
    return {"record": rec}


# backends -------------------------------------------------------------------------------


class Backend(Protocol):
    def execute(self, work: Callable[[Job], dict], jobs: list[Job], init: Callable[[bool], None],
                workers: int | None, on_result: OnResult) -> int:
        """Run `work(job)` for every job (non-empty list) in at most `workers` processes (None: all CPUs)
        prepared by `init(pooled)`; `on_result` gets each result in this process. Returns the workers used."""


class LocalBackend:
    """This machine: in-process for one worker, else a multiprocessing pool of `workers` processes."""

    name = "local"

    def execute(self, work: Callable[[Job], dict], jobs: list[Job], init: Callable[[bool], None],
                workers: int | None, on_result: OnResult) -> int:
        workers = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
        if workers == 1:
            init(False)
            for job in jobs:
                on_result(work(job))
            return 1
        import multiprocessing as mp

        # fork is fast; after torch has started its thread pools (a learned policy was loaded to validate
        # --policies) a forked child can hang, so start fresh interpreters then.
        ctx = mp.get_context("spawn" if "torch" in sys.modules else None)
        with ctx.Pool(workers, initializer=init, initargs=(True,)) as pool:
            for res in pool.imap_unordered(work, jobs, chunksize=1):
                on_result(res)
        return workers


BACKENDS: dict[str, Backend] = {"local": LocalBackend(), "ray": RayBackend()}  # ray: a local instance


def get_backend(backend: str | Backend = "local", address: str | None = None) -> Backend:
    """The `Backend` named `backend` (a name of `BACKENDS`; `address`: the Ray cluster), or `backend` itself."""
    if not isinstance(backend, str):
        return backend
    if backend not in BACKENDS:
        raise ValueError(f"--backend must be one of {sorted(BACKENDS)}, got {backend!r}")
    if address is not None and backend != "ray":
        raise ValueError(f"--address is for --backend ray, not {backend!r}")
    return BACKENDS[backend] if address is None else RayBackend(address)


def execute(jobs: Iterable[Job], init: Callable[[bool], None], workers: int | None, on_result: OnResult,
            backend: str | Backend = "local", address: str | None = None) -> int:
    """Run the episode `jobs` on `backend` (see `get_backend`) with at most `workers` processes (None: all the
    backend's CPUs); returns the workers used."""
    jobs = list(jobs)
    be = get_backend(backend, address)
    if not jobs:
        return 1
    return be.execute(run_job, jobs, init, workers, on_result)
