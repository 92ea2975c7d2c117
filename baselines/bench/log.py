"""The resume log OUT/partial.jsonl: a header line (the run identity), then one line per finished episode.

Every line is sealed with `crc` (crc32 of its canonical json) and flushed and fsynced as it is written;
every record carries `run`, the id of the identity in the header. `load` reads it back: a torn last line
(killed mid-write) is dropped; any other line must pass its checksum and the record schema (keys and
types, finite numbers, a policy of this run, a seed >= 0, this run's id, no repeated (policy, seed)), else
a `ValueError` names the line. An empty or torn header (killed while starting) is rewritten from the
identity; a header that is not a json object is an error naming the line. A header from another run is refused
with every difference named; with no log, so is a results.json of another run. The log is opened for append
(O_APPEND) and never through a symbolic link.
"""

from __future__ import annotations

import json
import math
import zlib
from pathlib import Path
from typing import IO, Any

from .. import identity as ident
from . import atomic
from .spec import BenchmarkSpec

__all__ = ["PARTIAL", "RECORD_KEYS", "seal", "log_path", "read", "load", "has_episodes", "open_log", "append",
           "check_record"]

PARTIAL = "partial.jsonl"
RESULTS = "results.json"
RECORD_KEYS: dict[str, type] = {
    "policy": str, "seed": int, "success": bool, "path_length_m": float, "hunting_time_s": float, "steps": int,
    "collisions": int, "captures": int, "breakdowns": int, "coverage": float, "pinned_fraction": float,
    "act_us": float, "env_us": float,
}


def seal(obj: dict) -> str:
    """`obj` plus its checksum, as one json line (no newline)."""
    body = {k: v for k, v in obj.items() if k != "crc"}
    return json.dumps(body | {"crc": _crc(body)}, allow_nan=False)


def _crc(body: dict) -> str:
    return f"{zlib.crc32(ident.canonical(body).encode()):08x}"


def _unseal(line: str) -> dict:
    """The object of a sealed line, else ValueError saying why."""
    try:
        obj = json.loads(line)
    except json.JSONDecodeError as e:
        raise ValueError(f"not json ({e.msg})") from None
    if not isinstance(obj, dict) or "crc" not in obj:
        raise ValueError("no checksum (not written by this version of the benchmark)")
    crc = obj.pop("crc")
    bad = [k for k, v in obj.items() if isinstance(v, float) and not math.isfinite(v)]
    if bad:  # NaN / inf: no episode writes them, and they are not canonical json
        raise ValueError(f"{', '.join(bad)} must be a finite number, got {obj[bad[0]]!r}")
    if crc != _crc(obj):
        raise ValueError("checksum does not match (the line was edited or corrupted)")
    return obj


def log_path(spec: BenchmarkSpec) -> Path:
    return spec.out / PARTIAL


def read(path: Path) -> tuple[dict | None, list[tuple[int, dict]], bool]:
    """(header or None when empty/torn, [(line number, record)], a torn last line was dropped)."""
    if not path.exists():
        return None, [], False
    with atomic.open_nofollow(path) as f:
        lines = f.buffer.read().decode("utf-8", errors="replace").split("\n")
    while lines and not lines[-1].strip():
        lines.pop()
    objs: list[tuple[int, dict]] = []
    torn = False
    for k, line in enumerate(lines, 1):
        try:
            objs.append((k, _unseal(line)))
        except ValueError as e:
            if k == len(lines):  # killed mid-write
                torn = True
                break
            raise ValueError(f"{path} line {k}: {e}; delete the file or pass --overwrite") from None
    if not objs:
        return None, [], torn
    (_, first), rest = objs[0], objs[1:]
    if set(first) != {"header"}:
        raise ValueError(f"{path} line 1: not a header; delete the file or pass --overwrite")
    if not isinstance(first["header"], dict):
        raise ValueError(f"{path} line 1: the header must be the run identity (a json object), got "
                         f"{json.dumps(first['header'])[:40]}; delete the file or pass --overwrite")
    return first["header"], rest, torn


def has_episodes(path: Path) -> bool:
    """Whether the log holds anything beyond a (possibly torn) header: then it is a run's results."""
    try:
        return len(read(path)[1]) > 0
    except ValueError:
        return True


def check_record(rec: Any, labels: set[str] | dict, run: str) -> str | None:
    """Why `rec` is not a valid episode record of this run, or None."""
    if not isinstance(rec, dict):
        return "not a record"
    for key, typ in RECORD_KEYS.items():
        if key not in rec:
            return f"missing key {key!r}"
        v = rec[key]
        if typ is float:
            bad = isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
        elif typ is int:
            bad = isinstance(v, bool) or not isinstance(v, int)
        else:
            bad = not isinstance(v, typ)
        if bad:
            return f"{key} must be a {'finite number' if typ is float else typ.__name__}, got {v!r}"
    if rec["policy"] not in labels:
        return f"policy {rec['policy']!r} is not one of this run's ({', '.join(sorted(labels))})"
    if rec["seed"] < 0:
        return f"seed must be >= 0, got {rec['seed']}"
    if rec.get("run") != run:
        return f"recorded by another run (run id {rec.get('run')!r}, the header's is {run!r})"
    return None


def load(spec: BenchmarkSpec, identity: dict) -> dict[tuple[str, int], dict]:
    """Finished episodes {(policy label, seed): record} of a previous identical run; see the module doc."""
    path = log_path(spec)
    head, recs, torn = read(path)
    run = ident.digest(identity)
    if head is None:
        if recs or path.exists():
            atomic.write_text(path, seal({"header": identity}) + "\n")  # empty or torn header: repaired
        else:
            _check_results(spec.out / RESULTS, identity)
        return {}
    _same_run(path, "log", head, identity)
    done: dict[tuple[str, int], dict] = {}
    where: dict[tuple[str, int], int] = {}
    for k, rec in recs:
        why = check_record(rec, identity["policies"], run)
        if why:
            raise ValueError(f"{path} line {k}: {why}; delete the file or pass --overwrite")
        key = (rec["policy"], rec["seed"])
        if key in done:
            raise ValueError(f"{path} line {k} repeats ({key[0]}, seed {key[1]}) of line {where[key]}; "
                             "delete the file or pass --overwrite")
        done[key], where[key] = rec, k
    if torn:  # drop the torn tail so appends start on a fresh line
        atomic.write_text(path, "".join(seal(x) + "\n" for x in [{"header": identity}, *done.values()]))
    return done


def _same_run(path: Path, what: str, head: Any, identity: dict) -> None:
    diff = ident.differences(head, identity)
    if diff:
        raise ValueError(f"--resume: {path} was recorded by another run; differences ({what} -> this run): "
                         f"{'; '.join(diff)}. Use another --out, or --overwrite to replace it")


def _check_results(path: Path, identity: dict) -> None:
    """With no log to continue: a results.json in OUT must be this run's (rerunning then rewrites the same)."""
    if not path.exists() and not path.is_symlink():
        return
    with atomic.open_nofollow(path) as f:
        try:
            head = json.load(f).get("identity")
        except (ValueError, AttributeError):  # not json (or not utf-8), not an object
            head = None
    if not isinstance(head, dict):
        raise ValueError(f"--resume: {path} holds results without a readable run identity and there is no "
                         f"{PARTIAL} to continue; use another --out, or --overwrite to replace them")
    _same_run(path, "results.json", head, identity)


def open_log(spec: BenchmarkSpec, identity: dict, fresh: bool) -> IO[str]:
    """The log open for appending (O_APPEND, no link followed): continued unless `fresh`, else started with the
    header."""
    path = log_path(spec)
    if not fresh and path.exists():
        return atomic.open_nofollow(path, "a")
    f = atomic.open_nofollow(path, "a", truncate=True)
    atomic.append_line(f, seal({"header": identity}))
    return f


def append(f: IO[str], record: dict, identity: dict) -> dict:
    """Seal and append one finished episode, flushed and fsynced (survives a kill); returns the record."""
    rec = record | {"run": ident.digest(identity)}
    why = check_record(rec, identity["policies"], rec["run"])
    if why:
        raise ValueError(f"episode ({record.get('policy')}, seed {record.get('seed')}): {why}")
    atomic.append_line(f, seal(rec))
    return rec
