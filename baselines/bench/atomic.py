"""Crash-safe file output: atomic replace for whole files, fsynced appends for logs, opens that never follow a
symbolic link (`open_nofollow`, `check_inside`), and the remedy for an OSError (`remedy`)."""

from __future__ import annotations

import errno
import json
import os
import tempfile
from pathlib import Path
from typing import IO, Any

__all__ = ["write_bytes", "write_text", "write_json", "save_figure", "append_jsonl", "append_line", "read_jsonl",
           "current_umask", "fsync_dir", "open_nofollow", "check_inside", "remedy"]

def _link(path: Path) -> ValueError:
    return ValueError(f"{path} is a symbolic link: files inside the output folder are never followed; remove the "
                      "link (or use another --out)")


def open_nofollow(path: str | os.PathLike, mode: str = "r", truncate: bool = False) -> IO[str]:
    """Text file `path` opened with O_NOFOLLOW: "r" reads, "a" appends (O_APPEND: every write lands at the end,
    whoever else appends), "a+" also reads; "a"/"a+" create it, `truncate` empties it. A link: `ValueError`."""
    extra = os.O_NOFOLLOW | os.O_CLOEXEC | (os.O_TRUNC if truncate else 0)
    try:
        return open(path, mode, encoding="utf-8", opener=lambda p, flags: os.open(p, flags | extra, 0o666))
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise _link(Path(path)) from None
        raise


def check_inside(root: str | os.PathLike, path: str | os.PathLike) -> None:
    """`ValueError` when `path` or a folder between `root` and it is a symbolic link (`root` itself may be one)."""
    root, cur = Path(root), Path(root)
    for part in Path(path).relative_to(root).parts:
        cur = cur / part
        if cur.is_symlink():
            raise _link(cur)


def remedy(e: OSError, then: str = "rerun with --resume") -> str:
    """What to do about `e` before `then`: free space for a full disk, permissions for a refused write."""
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        return f"free space, then {then}"
    if e.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return f"make the folder writable for this user (or use another --out), then {then}"
    return f"remove the cause, then {then}"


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
