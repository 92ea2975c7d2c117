"""The bytes of a model file, read once: a size cap, a pinned sha256, and a zip's end checked.

`read(path, pin, role)` returns the file's bytes after checking they hash to `pin[role]`, the digest taken when
the model was named (e.g. by `--policies`): whatever replaces the file later is refused, naming it, and what is
loaded is exactly what was hashed. A `pin` is {"model": sha256, "json": sha256 or None} for the two files of a
model (SB3: NAME.zip + NAME.json; RLlib: policy.pt + policy.json); no pin, no check. `zip_damage(raw)` tells a
truncated zip (its directory is not at its end) from a file that is no zip at all, before `zipfile` misreads
either.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["MAX_MODEL_BYTES", "MAX_JSON_BYTES", "model_paths", "read", "zip_damage"]

MAX_MODEL_BYTES = 1 << 30
MAX_JSON_BYTES = 16 << 20
_EOCD = b"PK\x05\x06"  # a zip's end-of-central-directory record: 22 bytes + a comment, last in the file


def model_paths(path: str | Path) -> tuple[Path, Path]:
    """(model .zip, config .json) of an SB3 model `models/NAME` or `models/NAME.zip` (`~` expanded)."""
    p = Path(path).expanduser()
    stem = p.with_suffix("") if p.suffix == ".zip" else p
    return stem.with_name(stem.name + ".zip"), stem.with_name(stem.name + ".json")


def read(path: str | Path, pin: dict | None = None, role: str = "model", limit: int = MAX_MODEL_BYTES) -> bytes:
    """The bytes of `path` (at most `limit`); with a `pin`, they must hash to `pin[role]` (None: the file did not
    exist when it was hashed). `ValueError` naming the file otherwise."""
    path = Path(path)
    sha256 = None if pin is None else pin.get(role)
    if pin is not None and sha256 is None:
        raise ValueError(f"path: {path} did not exist when the model was named (and hashed); it is not loaded")
    try:
        with open(path, "rb") as f:
            raw = f.read(limit + 1)
    except OSError as e:
        raise ValueError(f"path: cannot read {path} ({e.strerror or e})") from None
    if len(raw) > limit:
        raise ValueError(f"path: {path} is larger than {limit >> 20} MiB; not a model this project writes")
    if sha256 is not None:
        got = hashlib.sha256(raw).hexdigest()
        if got != sha256:
            raise ValueError(f"path: {path} changed after it was hashed (sha256 {sha256[:8]}... when the model was "
                             f"named, {got[:8]}... now); refused: the results would be credited to the other file. "
                             "Name the model again (a new run) or restore the file")
    return raw


def zip_damage(raw: bytes) -> str | None:
    """Why `raw` is not a whole zip file (truncated, or no zip at all), or None."""
    tail = raw[-(22 + 0xFFFF):]
    at = tail.rfind(_EOCD)
    while at >= 0:
        comment = int.from_bytes(tail[at + 20:at + 22], "little") if at + 22 <= len(tail) else -1
        if at + 22 + comment == len(tail):
            return None
        at = tail.rfind(_EOCD, 0, at)
    if raw[:4] == b"PK\x03\x04":
        return f"truncated: it stops after {len(raw):,} bytes, before its zip directory (a partial download or copy?)"
    return "not a zip file"
