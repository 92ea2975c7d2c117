"""Training checkpoints: models/NAME.zip + NAME.json written atomically, checked before `--resume` uses them.

NAME.json carries the run's identity (`train`: team, scenario, algo, seed, opponent; `config`: the full
HuntConfig), the network (`policy`, for safe loading), `model_sha256` of the zip it describes, the project
version and code hash. `check_resume` refuses a checkpoint of another run, naming each differing field,
and a torn or corrupt file, naming it, and returns the bytes it checked (what `resume.load` loads);
`save_model` writes a model and its json for any SB3 model.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path
from typing import Any

from ... import identity as ident
from ...bench.atomic import write_bytes, write_json
from .safe_load import network_json

__all__ = ["IDENTITY_FIELDS", "run_identity", "save_checkpoint", "save_model", "check_resume", "read_json",
           "check_writable"]

IDENTITY_FIELDS = ("team", "scenario", "algo", "seed", "opponent")


def run_identity(train: dict, config: dict | None, fields: tuple[str, ...] = IDENTITY_FIELDS) -> dict:
    """What a checkpoint must share with the run resuming it (`fields` of its `train`, and `config` unless None)."""
    return {k: train.get(k) for k in fields} | ({"config": config} if config is not None else {})


def check_writable(folder: Path, out: Any) -> None:
    """One-line `ValueError` naming `out` unless files can be created in `folder` (before any work)."""
    import os

    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe.{os.getpid()}"
        probe.write_bytes(b"x")
        probe.unlink()
    except OSError as e:
        raise ValueError(f"--out {out}: cannot write there ({e.strerror or e})") from None


def _zip_bytes(model: Any) -> bytes:
    buf = io.BytesIO()
    model.save(buf)
    return buf.getvalue()


def save_checkpoint(model: Any, zip_path: Path, json_path: Path, record: dict) -> dict:
    """The zip, then the json naming its sha256 (each atomic); a kill between them is caught on resume."""
    data = _zip_bytes(model)
    record = record | {"model_sha256": hashlib.sha256(data).hexdigest(), "policy": network_json(model.policy),
                       "version": ident.project_version(), "code_sha256": ident.code_sha256()}
    write_bytes(zip_path, data)
    write_json(json_path, record)
    return record


def save_model(model: Any, path: str | Path, config: Any, team: str = "pursuers", **train: Any) -> Path:
    """Save any SB3 `model` trained on `config` for `team` as PATH.zip + PATH.json (loadable safely)."""
    from .policy import model_paths

    zip_path, json_path = model_paths(path)
    algo = type(model).__name__.lower()
    algo = {"recurrentppo": "recurrent_ppo"}.get(algo, algo)  # sb3-contrib's RecurrentPPO
    tr = {"team": team, "scenario": config.scenario, "algo": algo} | train
    save_checkpoint(model, zip_path, json_path, {"config": ident.config_json(config), "train": tr,
                                                 "timesteps_done": int(model.num_timesteps)})
    return zip_path


def read_json(path: Path, what: str = "the checkpoint's record") -> dict:
    try:
        out = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ValueError(f"{path}: not readable json ({e}); it is {what}: restore it, or train afresh "
                         "without --resume") from None
    if not isinstance(out, dict) or not isinstance(out.get("train"), dict):
        raise ValueError(f"{path}: not a checkpoint record (no 'train' object)")
    return out


def check_resume(zip_path: Path, json_path: Path, train: dict, config: dict | None,
                 fields: tuple[str, ...] = IDENTITY_FIELDS) -> tuple[dict, bytes]:
    """(the checkpoint's json, the zip's bytes) after checking the json belongs to this run (`fields` of `train`,
    and `config` unless None) and describes these very bytes (its `model_sha256`); `resume.load` loads them."""
    from ..modelfile import read, zip_damage

    if not json_path.exists():
        raise ValueError(f"--resume: {zip_path} has no {json_path.name}, which names the run it belongs to; use "
                         "another --out, or remove the zip to train afresh")
    rec = read_json(json_path)
    theirs = run_identity(rec["train"], None if config is None else rec.get("config"), fields)
    diff = ident.differences(theirs, run_identity(train, config, fields))
    if diff:
        raise ValueError(f"--resume: {zip_path} was trained by another run; differences (checkpoint -> this "
                         f"run): {'; '.join(diff)}. Use another --out, or the checkpoint's settings")
    raw = read(zip_path)
    damage = zip_damage(raw)
    try:
        if damage:
            raise zipfile.BadZipFile(damage)
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            bad = z.testzip()
            names = z.namelist()
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise ValueError(f"--resume: {zip_path} is not a readable checkpoint ({e}); it is torn or corrupt") from None
    if bad is not None or "data" not in names or "policy.pth" not in names:
        raise ValueError(f"--resume: {zip_path} is corrupt (entry {bad or 'data/policy.pth'} damaged or missing)")
    want = rec.get("model_sha256")
    if want is not None and hashlib.sha256(raw).hexdigest() != want:
        raise ValueError(f"--resume: {zip_path} is not the model {json_path.name} describes (sha256 differs: "
                         "written by another run, or interrupted between the two files)")
    return rec, raw
