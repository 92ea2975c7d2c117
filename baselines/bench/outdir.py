"""One writer per output folder: an exclusive lock on OUT/.lock, and no silent replacing of results.

`claim(out, resume, overwrite)` is called before anything is written: it creates OUT (one-line `ValueError`
naming the path when it cannot), takes `fcntl.flock(LOCK_EX | LOCK_NB)` on OUT/.lock (a second run on the
same folder stops at once, naming the pid holding it), and refuses a fresh run on a folder that holds
results unless `overwrite` (which then removes every file the benchmark writes) or `resume`. No symbolic link
inside OUT is followed: the lock is opened with O_NOFOLLOW, and a link under any name the benchmark writes is
refused by name. `check_held` stops a run whose lock file was removed or replaced (a second writer could then
take the folder). The lock lasts until `release`.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path
from typing import IO

from . import atomic, log

__all__ = ["LOCK", "TRACES", "RESULT_FILES", "WRITTEN", "claim", "check_fresh", "check_held", "release", "os_error"]

LOCK = ".lock"
TRACES = "traces"
RESULT_FILES = ("results.json", "table.md", "metrics.png", "success_per_batch.png", "trajectories.png",
                "ablation.md", "ablation.png")
WRITTEN = (log.PARTIAL, *RESULT_FILES, TRACES)  # every name the benchmark writes in OUT, besides LOCK


def os_error(path: Path | str, e: OSError) -> ValueError:
    return ValueError(f"{path}: {e.strerror or e}")


def claim(out: Path, resume: bool, overwrite: bool) -> IO[str]:
    """The held lock file of `out` (see the module doc)."""
    if resume and overwrite:
        raise ValueError("--resume continues the run in --out and --overwrite replaces it: choose one")
    try:
        out.mkdir(parents=True, exist_ok=True)
        f = atomic.open_nofollow(out / LOCK, "a+")
    except ValueError as e:
        raise ValueError(f"--out {out}: {e}") from None
    except OSError as e:
        raise ValueError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        pid = f.read().strip() or "?"
        f.close()
        raise ValueError(f"--out {out}: another benchmark run (pid {pid}) is writing there; wait for it to end "
                         "or use another --out") from None
    try:
        f.seek(0)
        f.truncate()
        f.write(f"{os.getpid()}\n")
        f.flush()
        probe = out / f".probe.{os.getpid()}"
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600))
        probe.unlink()
        _refuse_links(out)
        if not resume:
            _fresh(out, overwrite)
    except OSError as e:
        release(f)
        raise ValueError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    except BaseException:
        release(f)
        raise
    return f


def _refuse_links(out: Path) -> None:
    """`ValueError` naming the first symbolic link among the names the benchmark writes in `out` (and traces/*)."""
    for name in WRITTEN:
        atomic.check_inside(out, out / name)
    traces = out / TRACES
    for p in sorted(traces.iterdir()) if traces.is_dir() else ():
        atomic.check_inside(out, p)


def check_held(f: IO[str], out: Path) -> None:
    """`ValueError` unless OUT/.lock is still the file `f` holds locked (not removed or replaced by hand)."""
    try:
        now = os.lstat(out / LOCK)
    except FileNotFoundError:
        now = None
    mine = os.fstat(f.fileno())
    if now is None or (now.st_dev, now.st_ino) != (mine.st_dev, mine.st_ino):
        raise ValueError(f"--out {out}: {LOCK} was removed or replaced during the run, so another run may be "
                         "writing there; stopped (the episodes logged so far are kept: check the folder, then "
                         "--resume)")


def check_fresh(out: Path, resume: bool, overwrite: bool) -> None:
    """Without touching `out`: the `ValueError` `claim` would raise for a fresh run on a folder holding one."""
    if resume or overwrite:
        return
    held = [n for n in RESULT_FILES[:1] if (out / n).exists()]
    if log.has_episodes(out / log.PARTIAL):
        held.append(log.PARTIAL)
    if held:
        raise ValueError(f"--out {out} already holds a run ({', '.join(held)}); pass --resume to continue it "
                         "or --overwrite to replace it")


def _fresh(out: Path, overwrite: bool) -> None:
    check_fresh(out, False, overwrite)
    if overwrite:
        for name in (*RESULT_FILES, log.PARTIAL):
            (out / name).unlink(missing_ok=True)
        shutil.rmtree(out / TRACES, ignore_errors=True)


def release(f: IO[str]) -> None:
    try:
        fcntl.flock(f, fcntl.LOCK_UN)
    finally:
        f.close()
