"""Crash-safe file output: atomic replace for whole files, fsynced appends for logs."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["write_bytes", "write_text", "write_json", "save_figure", "append_jsonl", "append_line", "read_jsonl",
           "current_umask", "fsync_dir"]


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` atomically: temp file in the same directory, flush + fsync, `os.replace`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~current_umask())
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)
    return path


def write_text(path: str | os.PathLike, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    return write_text(path, json.dumps(obj, indent=1, allow_nan=False) + "\n")


def save_figure(fig, path: str | os.PathLike, **savefig_kwargs: Any) -> Path:
    """`fig.savefig` to `path` atomically (format from the suffix)."""
    import io

    path = Path(path)
    buf = io.BytesIO()
    fmt = path.suffix.lstrip(".") or "png"
    fig.savefig(buf, format=fmt, **savefig_kwargs)
    return write_bytes(path, buf.getvalue())


def append_jsonl(f, obj: Any) -> None:
    """Append one JSON line to the open text file `f`, flushed and fsynced (survives a kill)."""
    append_line(f, json.dumps(obj, allow_nan=False))


def append_line(f, line: str) -> None:
    """Append `line` and a newline to the open text file `f` in one write, flushed and fsynced."""
    f.write(line + "\n")
    f.flush()
    os.fsync(f.fileno())


def read_jsonl(path: str | os.PathLike) -> list[dict]:
    """The complete JSON lines of `path` ([] if absent); a torn last line (killed mid-write) is skipped."""
    path = Path(path)
    if not path.exists():
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(rec, dict):
            out.append(rec)
    return out


def current_umask() -> int:
    """The process's umask (os.umask has no read-only form: set to 0 and restored at once)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def fsync_dir(directory: str | os.PathLike) -> None:
    """fsync `directory` so a rename inside it is durable (best effort: skipped where the OS refuses)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
