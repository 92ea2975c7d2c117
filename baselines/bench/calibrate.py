"""Calibration of IPF's degree weights (`scripts/calibrate.py`): the paper gives none.

Optuna's TPE sampler (seeded) chooses `w_dispersion`, `w_homodromous`, `w_district` (each the product of
eq. 1's gain w_gamma and eq. 3's weight, so the gains are in them) and the dispersion degree's window, to
minimise IPF's mean hunting time over `episodes` calibration episodes (seeds `seed`.., at least
`MIN_SEED` so they never overlap the reported seeds), a failure counted at T_max. Every trial plays the
same seeds (paired). The top `recheck` trials are then re-evaluated on `recheck_episodes` fresh calibration seeds,
with `pf` as the reference there; the chosen values are the best on the re-check.

The study lives in OUT/study.journal (Optuna journal storage): a killed run resumes (a trial cut short is
re-run with the same parameters). OUT/trials.csv and OUT/calibration.json are rewritten atomically after
every trial. Episodes run on the benchmark's runner (`runner.execute`, `workers` processes).
"""

from __future__ import annotations

import argparse
import functools
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env
import baselines

from . import atomic, runner
from .spec import PolicySpec, policy_label

__all__ = ["MIN_SEED", "SPACE", "evaluate", "run_calibration", "main"]

MIN_SEED = 100_000  # calibration seeds start here; reported seeds are 0-49 and 1000-1049
SPACE = {  # name: (low, high, kind), all log-uniform
    "w_dispersion": (1e-3, 1.0, float), "w_homodromous": (1e-3, 3.0, float), "w_district": (1e-2, 10.0, float),
    "dispersion_window": (20, 800, int),
}
SCENARIO = "comparison"


def evaluate(name: str, params: dict, seeds: list[int], workers: int, backend: Any = "local") -> dict:
    """Play `name` with `params` on `seeds` of scenario `comparison`; the all-episode mean time (failures at
    T_max), success rate, mean path and the mean degree pushes per exploring step."""
    cfg = auv_hunt_env.make_scenario(SCENARIO)
    t_max = cfg.max_cycles * cfg.dt
    spec = PolicySpec(name, label=policy_label(name, params), params=tuple(sorted(params.items())))
    recs: list[dict] = []
    runner.execute([(spec, s, False) for s in seeds], functools.partial(runner.init_worker, SCENARIO, {}), workers,
                   lambda res: recs.append(res["record"]), backend=backend)
    times = [r["hunting_time_s"] if r["success"] else t_max for r in recs]
    out = {"mean_time_s": float(np.mean(times)), "success_rate": float(np.mean([r["success"] for r in recs])),
           "mean_path_m": float(np.mean([r["path_length_m"] for r in recs]))}
    ms = [r["metrics"] for r in recs if r.get("metrics")]
    if ms:
        w = np.array([m["explore_steps"] for m in ms], float)
        for k in ("push_dispersion", "push_homodromous", "push_district"):
            out[k] = float(np.dot(w, [m[k] for m in ms]) / max(w.sum(), 1.0))
    return out


def _warm_up() -> None:
    """Load the compiled kernels in this process, so each trial's forked workers start with them."""
    from ..policies.rollout import rollout

    env = auv_hunt_env.parallel_env(SCENARIO)
    for name in ("ipf", "pf"):
        rollout(env, baselines.make(name, config=env.config), seed=MIN_SEED, max_steps=3)


def _write_log(out: Path, study, meta: dict) -> None:
    import optuna

    rows = []
    for t in study.trials:
        if t.state != optuna.trial.TrialState.COMPLETE:
            continue
        rows.append({"trial": t.number, **t.params, "mean_time_s": t.value, **t.user_attrs})
    keys = ["trial", *SPACE, "mean_time_s", "success_rate", "mean_path_m", "push_dispersion", "push_homodromous",
            "push_district", "wall_s"]
    csv = ",".join(keys) + "\n" + "".join(",".join(_cell(r.get(k)) for k in keys) + "\n" for r in rows)
    atomic.write_text(out / "trials.csv", csv)
    atomic.write_json(out / "calibration.json", {**meta, "trials": rows})


def _cell(v: Any) -> str:
    return "" if v is None else (f"{v:.6g}" if isinstance(v, float) else str(v))


def run_calibration(out: Path, trials: int, episodes: int, seed: int, workers: int, sampler_seed: int = 0,
                    recheck: int = 3, recheck_episodes: int | None = None, quiet: bool = False,
                    backend: Any = "local") -> dict:
    """Run (or resume) the study in `out` on `backend` (a `runner` backend name or object); returns
    calibration.json's content."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    from tqdm import tqdm

    if seed < MIN_SEED:
        raise ValueError(f"--seed must be >= {MIN_SEED} (calibration seeds never overlap reported ones), got {seed}")
    out.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    t0 = time.perf_counter()
    storage = JournalStorage(JournalFileBackend(str(out / "study.journal")))
    study = optuna.create_study(study_name="ipf-degrees", storage=storage, direction="minimize", load_if_exists=True,
                                sampler=optuna.samplers.TPESampler(seed=sampler_seed))
    meta = {"scenario": SCENARIO, "objective": "mean hunting time over all episodes, failures at T_max (s)",
            "seeds": [seed, seed + episodes - 1], "episodes_per_trial": episodes, "trials": trials,
            "sampler": f"TPESampler(seed={sampler_seed})", "space": {k: [lo, hi, "log"] for k, (lo, hi, _) in
                                                                  SPACE.items()}}
    prev = study.user_attrs.get("settings")
    settings = {k: meta[k] for k in ("seeds", "episodes_per_trial", "sampler")}
    if prev is not None and prev != settings:
        raise ValueError(f"{out}/study.journal was run with {prev}, not {settings}; use another --out")
    study.set_user_attr("settings", settings)
    for t in study.trials:  # cut short by a kill: fail it and run its parameters again
        if t.state == optuna.trial.TrialState.RUNNING:
            study._storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL)
            study.enqueue_trial(t.params)
    if not study.trials:
        study.enqueue_trial({k: lo for k, (lo, _, _) in SPACE.items()})  # ~ no degrees: the floor to beat
    _warm_up()
    seeds = list(range(seed, seed + episodes))
    done = sum(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)

    def objective(trial) -> float:
        params = {k: (trial.suggest_int if kind is int else trial.suggest_float)(k, lo, hi, log=True)
                  for k, (lo, hi, kind) in SPACE.items()}
        ts = time.perf_counter()
        res = evaluate("ipf", params, seeds, workers, backend)
        for k, v in res.items():
            if k != "mean_time_s":
                trial.set_user_attr(k, v)
        trial.set_user_attr("wall_s", time.perf_counter() - ts)
        return res["mean_time_s"]

    with tqdm(total=trials, initial=min(done, trials), desc="trials", unit="trial", disable=quiet) as bar:
        def on_trial(study, trial) -> None:
            bar.update(1)
            bar.set_postfix(best=f"{study.best_value:.1f} s")
            _write_log(out, study, meta)

        if trials > done:
            study.optimize(objective, n_trials=trials - done, callbacks=[on_trial])
    meta["recheck"] = _recheck(study, seed + episodes, recheck_episodes or 2 * episodes, workers, recheck, quiet,
                               backend)
    meta["chosen"] = meta["recheck"]["chosen"]
    meta["wall_s_this_run"] = time.perf_counter() - t0
    _write_log(out, study, meta)
    return {**meta, "trials_done": len(study.trials)}


def _recheck(study, seed: int, episodes: int, workers: int, top: int, quiet: bool, backend: Any = "local") -> dict:
    """The `top` trials and `pf` on fresh calibration seeds; the chosen values are the best there (cached in
    the study's user attributes, so a resumed run does not replay them)."""
    import optuna

    cached = study.user_attrs.get("recheck")
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    best = sorted(done, key=lambda t: t.value)[:top]
    key = [t.number for t in best]
    if cached and cached.get("trials") == key and cached.get("seeds") == [seed, seed + episodes - 1]:
        return cached
    seeds = list(range(seed, seed + episodes))
    rows = [{"trial": t.number, "params": t.params, **evaluate("ipf", t.params, seeds, workers, backend)} for t in best]
    pf = evaluate("pf", {}, seeds, workers, backend)
    chosen = min(rows, key=lambda r: r["mean_time_s"])
    res = {"seeds": [seed, seed + episodes - 1], "trials": key, "rows": rows, "pf": pf, "chosen": chosen["params"],
           "chosen_trial": chosen["trial"]}
    study.set_user_attr("recheck", res)
    if not quiet:
        for r in rows:
            print(f"recheck trial {r['trial']}: {r['mean_time_s']:.1f} s, success {100 * r['success_rate']:.0f}%")
        print(f"recheck pf: {pf['mean_time_s']:.1f} s, success {100 * pf['success_rate']:.0f}%")
    return res


def main(argv: list[str] | None = None, prog: str = "calibrate.py") -> dict:
    """Command-line entry point of scripts/calibrate.py and `auv-hunt calibrate`."""
    p = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    p.add_argument("--trials", type=int, default=40, help="Optuna trials (default 40)")
    p.add_argument("--episodes", type=int, default=20, help="calibration episodes per trial (default 20)")
    p.add_argument("--seed", type=int, default=MIN_SEED, help=f"first calibration seed (>= {MIN_SEED})")
    p.add_argument("--sampler-seed", type=int, default=0, help="TPE sampler seed (default 0)")
    p.add_argument("--recheck", type=int, default=3, help="best trials re-run on fresh seeds (default 3)")
    p.add_argument("--recheck-episodes", type=int, default=None,
                   help="fresh calibration seeds of the re-check (default: twice --episodes)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--backend", default="local", choices=sorted(runner.BACKENDS),
                   help="where the episodes run: local processes (default) or Ray tasks")
    p.add_argument("--address", default=None, help="with --backend ray: an existing Ray cluster (default: local Ray)")
    p.add_argument("--out", default="docs/results/calibration", type=os.path.expanduser,
                   help="output directory (study, trials.csv, json)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    a = p.parse_args(argv)
    for opt, v in (("--trials", a.trials), ("--episodes", a.episodes), ("--recheck", a.recheck)):
        if v < 1:
            raise ValueError(f"{opt} must be an integer >= 1, got {v}")
    workers = (os.cpu_count() or 1) if a.workers is None else a.workers
    if workers < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {workers}")
    if a.recheck_episodes is not None and a.recheck_episodes < 1:
        raise ValueError(f"--recheck-episodes must be an integer >= 1, got {a.recheck_episodes}")
    backend = runner.get_backend(a.backend, a.address)
    res = run_calibration(Path(a.out), a.trials, a.episodes, a.seed, workers, a.sampler_seed, a.recheck,
                          a.recheck_episodes, a.quiet, backend)
    if not a.quiet:
        print(f"chosen (trial {res['recheck']['chosen_trial']}): {res['chosen']}; wrote {a.out}/trials.csv, "
              "calibration.json")
    return res
