"""What to run: `PolicySpec`, `BenchmarkSpec`, the command line of scripts/benchmark.py, `--set` parsing.

`parse_overrides` is the one `--set FIELD=VALUE` parser (the benchmark, scripts/render_episode.py,
scripts/train.py and scripts/train_rllib.py use it); `make_policy` builds a `PolicySpec` with `baselines.make`.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import auv_hunt_env
import baselines

from . import runid

__all__ = ["PolicySpec", "BenchmarkSpec", "ZeroPolicy", "STANDINS", "DEFAULT_POLICIES", "BUILTIN_TARGETS",
           "make_policy", "make_targets",
           "parse_literal", "parse_overrides", "parse_policies", "policy_label", "build_parser", "parse_args"]

DEFAULT_POLICIES = "ipf,pf,pf_greedy,pso"

BUILTIN_TARGETS = "builtin"  # a `--targets` entry: the env's built-in escape

STANDINS = ("zero",)  # test stand-ins `baselines.make` does not know


class ZeroPolicy:
    """Stand-in team policy: every AUV stays put."""

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, observations: dict) -> dict:
        return {a: np.zeros(2, np.float32) for a in observations}


@dataclass(frozen=True)
class PolicySpec:
    """One `--policies` entry: NAME, NAME[key=value;...] (parameters), optionally :PATH (a learned model);
    `label` keys the results; `params` the sorted (key, value) pairs."""

    name: str
    path: str | None = None
    label: str = ""
    sha256: str | None = None  # of the model file (see `runid.model_label`)
    trust_model_code: bool = False  # load the full SB3 object (runs code from the file; see README)
    params: tuple[tuple[str, Any], ...] = ()
    json_sha256: str | None = None  # of the model's json, hashed with the model (`runid.model_pin`)
    pinned: bool = False  # the loader is handed both hashes and refuses other bytes

    @property
    def pin(self) -> dict | None:
        """{"model": sha256, "json": sha256} the loader must find (None: not pinned)."""
        return {"model": self.sha256, "json": self.json_sha256} if self.pinned else None


def make_policy(spec: PolicySpec, config) -> Any:
    """`baselines.make(name, config=config, **params[, path=path])`, or the stand-in `zero` (unless registered)."""
    if spec.name in STANDINS and spec.path is None and not spec.params and spec.name not in baselines.REGISTRY:
        return ZeroPolicy()
    kwargs = dict(spec.params) if spec.path is None else {**dict(spec.params), "path": spec.path}
    if spec.trust_model_code:
        kwargs["trust_model_code"] = True
    if spec.pin is not None:  # the bytes loaded are the bytes hashed when --policies was parsed
        kwargs["pin"] = spec.pin
    return baselines.make(spec.name, config=config, **kwargs)


def make_targets(spec: PolicySpec, config) -> Any:
    """The team policy driving the targets (`--targets NAME[:PATH]`) in an env of `config` (learners="all"):
    a learned model must be a targets model that fits the targets' observations (refused, naming it)."""
    pol = make_policy(spec, config.replace(learners="all"))
    if spec.path is not None and getattr(pol, "team", "targets") != "targets":
        raise ValueError(f"model {spec.path} acts for the {pol.team}, not the targets")
    return pol


@dataclass
class BenchmarkSpec:
    scenario: str = "comparison"
    policies: list[PolicySpec] = field(default_factory=list)
    episodes: int = 50
    batches: int = 1
    seed: int = 0
    workers: int | None = 1  # None: all the backend's CPUs
    out: Path = Path("results")
    resume: bool = False
    quiet: bool = False
    overrides: dict = field(default_factory=dict)
    figures: bool = True
    overwrite: bool = False
    backend: str = "local"  # a name of runner.BACKENDS; not part of the run identity (same records)
    address: str | None = None  # --backend ray: the cluster (None: a local Ray instance)
    ablation: bool = False
    targets: PolicySpec | None = None  # drives the targets (env learners="all") instead of the built-in escape
    crossplay: list[PolicySpec | None] | None = None  # `--targets A,B,...`: one run each (None: built-in escape)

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


# --set ------------------------------------------------------------------------------


def parse_literal(text: str) -> Any:
    """A Python literal (lists become tuples, as HuntConfig's fields are), else the text itself; `ValueError` for
    one nested too deeply to read."""
    try:
        v = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text
    except (RecursionError, MemoryError):  # thousands of nested brackets or signs: the parser gives up
        raise ValueError(f"value {_short(text)} is nested too deeply to read ({len(text)} characters)") from None
    return _tuples(v)


def _short(text: str, n: int = 40) -> str:
    return repr(text if len(text) <= n else text[:n] + "...")


def _tuples(v: Any) -> Any:
    return tuple(_tuples(x) for x in v) if isinstance(v, (list, tuple)) else v


def parse_overrides(pairs: list[str] | None) -> dict[str, Any]:
    """`["FIELD=VALUE", ...]` (repeated `--set`) -> {field: value}; values are Python literals (numbers, tuples,
    strings). A malformed entry or an unknown HuntConfig field raises `ValueError` naming `--set`."""
    fields = {f.name for f in dataclasses.fields(auv_hunt_env.HuntConfig)}
    out: dict[str, Any] = {}
    for item in pairs or []:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set: expected FIELD=VALUE, got {item!r}")
        if key not in fields:
            raise ValueError(f"--set: unknown HuntConfig field {key!r}; allowed: {', '.join(sorted(fields))}")
        try:
            out[key] = parse_literal(raw.strip())
        except ValueError as e:
            raise ValueError(f"--set {key}: {e}") from None
    return out


# the command line ----------------------------------------------------------------------


def build_parser(prog: str = "benchmark.py") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog,
        description="Paired benchmark of hunting policies (paper Section 3.4: Table 1, Fig. 8).",
    )
    p.add_argument("--scenario", default="comparison", help="scenario name (default: comparison)")
    p.add_argument("--policies", default=None,
                   help="comma list of NAME, NAME[key=value;...] (parameters, e.g. ipf[w_dispersion=0]) or "
                        f"NAME:PATH (learned model); default {DEFAULT_POLICIES}")
    p.add_argument("--ablation", action="store_true",
                   help="run the ablation of IPF (each degree and each rule beyond the paper off) instead of "
                        "--policies; also writes ablation.md and ablation.png")
    p.add_argument("--episodes", type=int, default=50, help="episodes per batch (default 50)")
    p.add_argument("--batches", type=int, default=1, help="batches of --episodes (Fig. 8; default 1)")
    p.add_argument("--seed", type=int, default=0, help="episode k uses seed+k for every policy (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: all cores, of the cluster with --backend ray; 1 = in-process)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where the episodes run: local (this machine: in-process or a process pool; default) or "
                        "ray (Ray actors: a local Ray instance, or the cluster at --address); same records")
    p.add_argument("--address", default=None,
                   help="--backend ray: the Ray cluster (auto, HOST:6379 or ray://HOST:10001); default: start a "
                        "local Ray instance for the run")
    p.add_argument("--out", default="results", type=os.path.expanduser, help="output directory (default results/)")
    p.add_argument("--resume", action="store_true",
                   help="continue the identical run recorded in OUT/partial.jsonl (refused, naming every "
                        "difference, for another scenario, config, policy, model file or code version)")
    p.add_argument("--overwrite", action="store_true", help="replace the run already in OUT (else refused)")
    p.add_argument("--trust-model-code", action="store_true",
                   help="load NAME:PATH models as full SB3 objects, which runs code stored in the file: only for "
                        "files you trust (default: weights only, nothing unpickled)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no table on stdout")
    p.add_argument("--max-cycles", type=int, default=None, help="override the scenario's max_cycles")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override any HuntConfig field (Python literal), repeatable")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--targets", default=None, metavar="NAME[:PATH][,...]",
                   help="a team policy (e.g. ppo:models/ppo_targets_comparison.zip) drives the targets instead of "
                        f"the built-in escape ({BUILTIN_TARGETS!r} names that escape); a comma list runs the "
                        "benchmark once per entry in OUT/targets-LABEL/ over the same seeds and writes "
                        "OUT/crossplay.json and crossplay.md (p against the first entry)")
    return p


def parse_args(argv: list[str] | None = None, prog: str = "benchmark.py") -> BenchmarkSpec:
    """Parse and validate the command line (ValueError naming the option on bad input)."""
    a = build_parser(prog).parse_args(argv)
    names = sorted(auv_hunt_env.SCENARIOS) + sorted(auv_hunt_env.TRAINING_SCENARIOS)
    if a.scenario not in names:
        raise ValueError(f"--scenario must be one of {names}, got {a.scenario!r}")
    for opt, v in (("--episodes", a.episodes), ("--batches", a.batches)):
        if v < 1:
            raise ValueError(f"{opt} must be an integer >= 1, got {v}")
    workers = a.workers
    if workers is None and a.backend == "local":
        workers = os.cpu_count() or 1
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {workers}")
    if a.address is not None and a.backend != "ray":
        raise ValueError("--address needs --backend ray")
    if a.backend == "ray":
        from .ray_backend import require_ray

        require_ray()
    if a.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {a.seed}")
    overrides = parse_overrides(a.set)
    if a.max_cycles is not None:
        if a.max_cycles < 1:
            raise ValueError(f"--max-cycles must be an integer >= 1, got {a.max_cycles}")
        overrides["max_cycles"] = a.max_cycles
    try:
        cfg = auv_hunt_env.make_scenario(a.scenario, **overrides)
    except ValueError as e:
        raise ValueError(f"--set/--max-cycles: {e}") from None
    if a.ablation and a.policies is not None:
        raise ValueError("--ablation runs its own policies (baselines.bench.ablation); drop --policies")
    if a.ablation:
        from .ablation import POLICIES

        specs = parse_policies(POLICIES)
    else:
        specs = parse_policies(DEFAULT_POLICIES if a.policies is None else a.policies)
    if a.trust_model_code:
        specs = [dataclasses.replace(s, trust_model_code=True) for s in specs]
    for s in specs:  # build each once: unknown names, bad model files, models that do not fit fail before any work
        try:
            pol = make_policy(s, cfg)
        except Exception as e:  # noqa: BLE001 - any failure to build is a bad --policies entry
            raise ValueError(f"--policies: cannot build policy {s.label!r}: {e}") from None
        if getattr(pol, "team", "pursuers") != "pursuers":
            raise ValueError(f"--policies: {s.label!r} acts for the {pol.team}; the benchmark needs a pursuer team")
    crossplay = None if a.targets is None else _parse_targets(a.targets, a.trust_model_code, cfg, overrides)
    targets = crossplay[0] if crossplay is not None and len(crossplay) == 1 else None
    if crossplay is not None and len(crossplay) == 1:
        crossplay = None
    return BenchmarkSpec(
        scenario=a.scenario, policies=specs, episodes=a.episodes, batches=a.batches, seed=a.seed,
        workers=workers, out=Path(a.out), resume=a.resume, quiet=a.quiet, overrides=overrides,
        figures=not a.no_figures, overwrite=a.overwrite, backend=a.backend, address=a.address, ablation=a.ablation,
        targets=targets, crossplay=crossplay,
    )


def _parse_targets(text: str, trust: bool, cfg, overrides: dict) -> list[PolicySpec | None]:
    """`--targets`: its entries (None for `builtin`), each built once (refused, naming it, before any work)."""
    entries = [e.strip() for e in _split_top(text)]
    if not all(entries):
        raise ValueError(f"--targets: empty entry in {text!r}; entries are {BUILTIN_TARGETS!r}, NAME or NAME:PATH")
    out: list[PolicySpec | None] = []
    for e in entries:
        if e == BUILTIN_TARGETS:
            out.append(None)
            continue
        if "learners" in overrides:
            raise ValueError("--targets: sets learners='all'; do not --set learners")
        found = parse_policies(e)
        if len(found) != 1:
            raise ValueError(f"--targets entry {e!r} must name one policy")
        t = dataclasses.replace(found[0], trust_model_code=trust)
        try:
            make_targets(t, cfg)
        except Exception as err:  # noqa: BLE001 - any failure to build is a bad --targets entry
            raise ValueError(f"--targets: cannot build target policy {t.label!r}: {err}") from None
        out.append(t)
    labels = [BUILTIN_TARGETS if t is None else t.label for t in out]
    if len(set(labels)) != len(labels):
        raise ValueError(f"--targets has duplicate entries: {labels}")
    return out


def parse_policies(text: str) -> list[PolicySpec]:
    """`--policies`: comma list of NAME[key=value;...]:PATH entries (parameters and path optional); values are
    Python literals (`true`/`false` too). Labels: `policy_label` (name + sorted parameters), plus :STEM@HASH8
    for models."""
    entries = [e.strip() for e in _split_top(text) if e.strip()]
    if not entries:
        raise ValueError(f"--policies must name at least one policy, got {text!r}")
    specs = [_parse_entry(e) for e in entries]
    labeled = [dataclasses.replace(s, label=runid.model_label(policy_label(s.name, s.params), s.path, s.sha256)
                                   if s.path else policy_label(s.name, s.params)) for s in specs]
    labels = [s.label for s in labeled]
    if len(set(labels)) != len(labels):
        raise ValueError(f"--policies has duplicate entries: {labels}")
    return labeled


def policy_label(name: str, params: tuple[tuple[str, Any], ...] | dict = ()) -> str:
    """NAME, or NAME[key=value;...] with the keys sorted (strings bare, other values as `repr`)."""
    items = sorted(dict(params).items())
    if not items:
        return name
    return name + "[" + ";".join(f"{k}={v if isinstance(v, str) else repr(v)}" for k, v in items) + "]"


def _split_top(text: str) -> list[str]:
    """`text` split at the commas outside brackets."""
    out, depth, cur = [], 0, []
    for ch in text:
        depth += (ch == "[") - (ch == "]")
        if ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    return out + ["".join(cur)]


_BOOL_WORDS = {"true": True, "false": False}


def _parse_entry(e: str) -> PolicySpec:
    bad = f"--policies entries must be NAME, NAME[key=value;...] or NAME:PATH, got {e!r}"
    head, params = e, ()
    if "[" in e.partition(":")[0]:
        name, _, rest = e.partition("[")
        body, close, tail = rest.partition("]")
        if not close or "[" in body or (tail.strip() and not tail.strip().startswith(":")):
            raise ValueError(bad)
        head, params = name + tail.strip(), _parse_params(e, body)
    name, sep, path = head.partition(":")
    name = name.strip()
    if not name or "]" in head or (sep and not path.strip()):
        raise ValueError(bad)
    path = path.strip() or None
    if path is None:
        return PolicySpec(name, params=params)
    pin = runid.model_pin(name, path)  # each file read and hashed once, here
    if pin is None:
        return PolicySpec(name, path, sha256=runid.model_sha256(path), params=params)
    return PolicySpec(name, path, sha256=pin["model"], json_sha256=pin["json"], pinned=pin["model"] is not None,
                      params=params)


def _parse_params(entry: str, body: str) -> tuple[tuple[str, Any], ...]:
    out: dict[str, Any] = {}
    for item in (x.strip() for x in body.split(";")):
        if not item:
            continue
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise ValueError(f"--policies entry {entry!r}: parameters must be key=value, got {item!r}")
        if key in out:
            raise ValueError(f"--policies entry {entry!r}: parameter {key!r} given twice")
        raw = raw.strip()
        try:
            out[key] = _BOOL_WORDS[raw.lower()] if raw.lower() in _BOOL_WORDS else parse_literal(raw)
        except ValueError as e:
            raise ValueError(f"--policies entry {_short(entry)}: parameter {key}: {e}") from None
    return tuple(sorted(out.items()))
