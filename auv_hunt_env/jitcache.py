"""numba's cache of this project's kernels: a corrupt one repairs itself instead of crashing mid-episode, and
the first compile in a process says what the wait is.

numba keeps compiled kernels in `__pycache__` (`*.nbi` index, `*.nbc` data; pickles). A torn or damaged
file made the first call of a kernel raise `EOFError` / `UnpicklingError` with no hint. `install()` wraps
numba's `Cache.load_overload` so that, for kernels under the folders in `ROOTS` only (auv_hunt_env and
baselines), such a failure deletes that kernel's cache files, warns naming the folder and recompiles; if the
files cannot be deleted it raises a `RuntimeError` naming the folder to delete. Other numba users are
untouched.

The first run on a machine (an empty or stale cache) compiles the kernels: several seconds at the first
`reset()`, more at a scripted team's first `act()`. `install()` also registers a numba compile listener that
warns once per process (`CompileNotice`, a `UserWarning`: silence it with
`warnings.filterwarnings("ignore", category=auv_hunt_env.jitcache.CompileNotice)`) when the first of this
project's kernels starts compiling. A warm run compiles nothing and says nothing.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

__all__ = ["ROOTS", "install", "on_compile", "CorruptCacheWarning", "CompileNotice"]

ROOTS: list[Path] = [Path(__file__).resolve().parent, Path(__file__).resolve().parents[1] / "baselines"]


class CorruptCacheWarning(RuntimeWarning):
    """A damaged numba cache file was deleted and the kernel recompiled."""


class CompileNotice(UserWarning):
    """The first of this project's numba kernels is being compiled in this process (see the module docstring)."""


NOTICE = ("auv_hunt_env: compiling the numba kernels for this machine (first run only: seconds for the env, "
          "more for a scripted team; later runs load them from numba's cache; `auv-hunt warmup` compiles them "
          "ahead of a run)")
_PACKAGES = ("auv_hunt_env.", "baselines.")


def _ours(cache_path: str) -> bool:
    p = Path(cache_path).resolve()
    return any(p == r or r in p.parents for r in ROOTS)


def _files(cache) -> list[Path]:
    index = Path(cache._cache_file._index_path)
    return [index, *index.parent.glob(f"{cache._impl.filename_base}.*.nbc")]


def on_compile(callback) -> None:
    """Call `callback(name)` with the qualified name of each of this project's functions numba starts to
    compile in this process (a `numba:compile` listener; a cache hit compiles nothing)."""
    from numba.core import event

    class Listener(event.Listener):
        def on_start(self, ev):
            f = getattr(ev.data["dispatcher"], "py_func", None)
            name = f"{getattr(f, '__module__', '')}.{getattr(f, '__qualname__', '')}"
            if name.startswith(_PACKAGES):
                callback(name)

        def on_end(self, ev):
            pass

    event.register("numba:compile", Listener())


def _caller_level() -> int:
    """`warnings.warn`'s stacklevel of the frame that called into this project (the user's call)."""
    frame, level, outermost = sys._getframe(2), 2, 2  # the warn call's caller, seen from the warn call
    while frame is not None:
        if _ours(frame.f_code.co_filename):
            outermost = level
        frame, level = frame.f_back, level + 1
    return outermost + 1


def _notice_on_first_compile() -> None:
    """Warn `NOTICE` at the first compile of one of our functions in this process."""
    said = False

    def notice(name: str) -> None:
        nonlocal said
        if not said:
            said = True
            warnings.warn(NOTICE, CompileNotice, stacklevel=_caller_level())

    on_compile(notice)


def install() -> None:
    """Wrap numba's cache loading and register the first-compile notice, once per process (idempotent)."""
    from numba.core import caching

    original = caching.Cache.load_overload
    if getattr(original, "_auv_hunt_guard", False):
        return

    def load_overload(self, sig, target_context):
        try:
            return original(self, sig, target_context)
        except Exception as e:  # noqa: BLE001 - a damaged pickle fails in many ways
            if not _ours(self.cache_path):
                raise
            try:
                for p in _files(self):
                    p.unlink(missing_ok=True)
            except OSError:
                raise RuntimeError(f"the numba cache of {self._name} in {self.cache_path} is corrupt "
                                   f"({type(e).__name__}: {e}); delete the folder {self.cache_path} and "
                                   "run again (the kernels then compile afresh)") from e
            warnings.warn(f"numba cache of {self._name} in {self.cache_path} was corrupt ({type(e).__name__}); "
                          "deleted its files, recompiling", CorruptCacheWarning, stacklevel=2)
            return None

    load_overload._auv_hunt_guard = True
    caching.Cache.load_overload = load_overload
    _notice_on_first_compile()
