"""The run identity of a benchmark: what its episode records depend on (OUT/partial.jsonl's header, results.json).

Scenario, the full HuntConfig after overrides, each policy's name, parameters and model content hashes
(sha256 of the model file and of its json, taken once when `--policies` is parsed: `model_pin`), the project
version and the sha256 of the code of
auv_hunt_env and baselines. Episodes, batches, seed and workers are not part of it: records are keyed by
(policy label, seed), so a resumed run may extend or shorten the seed range.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import auv_hunt_env

from .. import identity as ident

__all__ = ["model_file", "model_sha256", "model_pin", "model_label", "policy_identity", "run_identity"]


def model_file(path: str | Path) -> Path:
    """The model file of a `NAME:PATH` entry: PATH itself when it exists, else PATH.zip (`~` expanded)."""
    p = Path(path).expanduser()
    return p if p.exists() or p.suffix else p.with_name(p.name + ".zip")


def model_pin(name: str, path: str | Path) -> dict | None:
    """{"model": sha256, "json": sha256 or None} of the two files policy `name` reads for `path` (its factory's
    `model_files`), hashed once, here: the loader is handed them and refuses other bytes. None: a factory that
    does not say which files it reads (it is hashed as before, but not pinned)."""
    from ..policies.registry import model_files

    files = model_files(name)
    if files is None:
        return None
    model, js = files(path)
    return {"model": ident.file_sha256(model) if model.is_file() else None,
            "json": ident.file_sha256(js) if js.is_file() else None}


def _json_beside(path: str | Path) -> Path:
    p = model_file(path)
    return p.with_name((p.stem if p.suffix else p.name) + ".json")


def model_sha256(path: str | Path) -> str | None:
    """sha256 of the model file (a folder: of its files, by relative path), None when there is none."""
    p = model_file(path)
    if p.is_file():
        return ident.file_sha256(p)
    if p.is_dir():
        h = hashlib.sha256()
        for f in sorted(q for q in p.rglob("*") if q.is_file()):
            h.update(f.relative_to(p).as_posix().encode() + b"\0" + ident.file_sha256(f).encode())
        return h.hexdigest()
    return None


def model_label(name: str, path: str, sha256: str | None) -> str:
    """`NAME:STEM@HASH8`: two entries with other model files never share a label."""
    p = model_file(path)
    stem = p.stem if p.suffix else p.name
    return f"{name}:{stem}@{sha256[:8]}" if sha256 else f"{name}:{path}"


def policy_identity(p: Any) -> dict:
    """name, parameters (sorted) and, for a model, its file name and content hashes."""
    params = getattr(p, "params", None) or {}
    if not isinstance(params, dict):
        params = dict(params)
    out: dict[str, Any] = {"name": p.name, "params": json.loads(json.dumps(dict(sorted(params.items())),
                                                                           default=repr))}
    if p.path is not None:
        pin = getattr(p, "pin", None)
        if pin is None:
            js = _json_beside(p.path)
            pin = {"model": getattr(p, "sha256", None) or model_sha256(p.path),
                   "json": ident.file_sha256(js) if js.is_file() else None}
        out |= {"model": model_file(p.path).name, "sha256": pin["model"], "json_sha256": pin["json"]}
    return out


def run_identity(spec: Any) -> dict:
    """The identity of `spec` (a `BenchmarkSpec`)."""
    cfg = auv_hunt_env.make_scenario(spec.scenario, **spec.overrides)
    return {
        "scenario": spec.scenario,
        "config": ident.config_json(cfg),
        "policies": {p.label: policy_identity(p) for p in spec.policies},
        **({"targets": policy_identity(spec.targets)} if getattr(spec, "targets", None) is not None else {}),
        "version": ident.project_version(),
        "code_sha256": ident.code_sha256(),
    }
