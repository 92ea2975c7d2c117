"""Where a first run's numba compile goes: CPU seconds per compiled function, split into type inference,
lowering, LLVM and numba's other passes, from numba's own compile events.

    python -m baselines.perf.compile_profile [env|ipf|ipf_comparison] [--json PATH] [--checkout DIR]

runs the workload (`cold.COLD`) in a new process with an empty numba cache (`NUMBA_CACHE_DIR` in a
temporary folder, as on the first run after installing) and prints, per kernel, the CPU seconds of its
first compile: inclusive for the kernels Python calls (everything they pull in), exclusive for every
compiled function (numba's library functions grouped as one row). `--checkout` times another checkout's
code (e.g. an older commit) with the same workload. The listener adds a few percent to the run; compare
profiles with profiles, and the plain cold-start times with `scripts/bench_env.py`.

Attribution: numba broadcasts `numba:compile` around each function's compile (nested for the functions a
kernel calls), `numba:run_pass` around each compiler pass and `numba:llvm_lock` around every call into
LLVM. Each slice of CPU time goes to the innermost function being compiled and the innermost pass:
`typing` (nopython_type_inference), `lowering` (native_lowering, the numba IR to LLVM IR translation),
`llvm` (LLVM's optimisation and machine code, wherever it runs) and `other` (numba's other passes).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

__all__ = ["profile", "run_profile", "format_profile"]

OURS = ("auv_hunt_env.", "baselines.")
PARTS = ("typing", "lowering", "llvm", "other")
_PASS_PART = {"nopython_type_inference": "typing", "native_lowering": "lowering"}


def _label(dispatcher) -> str:
    f = getattr(dispatcher, "py_func", None)
    name = f"{f.__module__}.{f.__qualname__}" if f is not None else repr(dispatcher)
    return name if name.startswith(OURS) else "numba library functions"


def profile(code: str) -> dict:
    """Run `code` (a fresh process's first compile is what it measures) under numba's compile events;
    returns the totals and the per-function and per-kernel CPU seconds (see the module docstring)."""
    from numba.core import event

    t0, c0 = time.perf_counter(), time.process_time()
    exclusive: dict[str, dict[str, float]] = defaultdict(lambda: dict.fromkeys(PARTS, 0.0))
    inclusive: dict[str, float] = defaultdict(float)
    signatures: dict[str, int] = defaultdict(int)

    class Listener(event.Listener):
        def __init__(self):
            self.stack: list[tuple[str, str, float]] = []  # (kind, name, start cpu)
            self.in_llvm = 0
            self.last = time.process_time()

        def _flush(self) -> None:
            now = time.process_time()
            fn = next((n for k, n, _ in reversed(self.stack) if k == "compile"), None)
            if fn is not None:
                pss = next((n for k, n, _ in reversed(self.stack) if k == "pass"), "")
                part = "llvm" if self.in_llvm else _PASS_PART.get(pss, "other")
                exclusive[fn][part] += now - self.last
            self.last = now

        def on_start(self, e) -> None:
            self._flush()
            if e.kind == "numba:llvm_lock":
                self.in_llvm += 1
            elif e.kind == "numba:compile":
                name = _label(e.data["dispatcher"])
                signatures[name] += 1
                self.stack.append(("compile", name, self.last))
            else:
                self.stack.append(("pass", e.data["name"].split(" [")[0], self.last))

        def on_end(self, e) -> None:
            self._flush()
            if e.kind == "numba:llvm_lock":
                self.in_llvm -= 1
                return
            kind, name, start = self.stack.pop()
            if kind == "compile" and not any(k == "compile" for k, _, _ in self.stack):
                inclusive[name] += self.last - start

    listener = Listener()
    kinds = ("numba:compile", "numba:run_pass", "numba:llvm_lock")
    for k in kinds:
        event.register(k, listener)
    try:
        exec(compile(code, "<workload>", "exec"), {"__name__": "__workload__"})
    finally:
        for k in kinds:
            event.unregister(k, listener)
    compile_s = sum(sum(p.values()) for p in exclusive.values())
    return {"cpu_s": time.process_time() - c0, "wall_s": time.perf_counter() - t0, "compile_s": compile_s,
            "parts": {p: sum(v[p] for v in exclusive.values()) for p in PARTS},
            "exclusive": {k: dict(v) for k, v in exclusive.items()}, "inclusive": dict(inclusive),
            "signatures": dict(signatures)}


def run_profile(code: str, checkout: Path | None = None) -> dict:
    """`profile(code)` in a new process with an empty numba cache, importing the code of `checkout`
    (default: this one)."""
    root = Path(checkout or Path(__file__).resolve().parents[2]).resolve()
    with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(root)}
        # -c, not the file: the script's folder on sys.path would shadow modules with this package's names
        child = f"import sys; exec(compile(open({str(Path(__file__).resolve())!r}).read(), 'compile_profile', 'exec'))"
        out = subprocess.run([sys.executable, "-c", child, "--child"], input=code, env=env, cwd=root, check=True,
                             capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def format_profile(p: dict, top: int = 40) -> str:
    """The profile as a text table."""
    parts = p["parts"]
    lines = [f"process CPU {p['cpu_s']:.2f} s (wall {p['wall_s']:.2f} s), of which compiling {p['compile_s']:.2f} s: "
             + ", ".join(f"{k} {parts[k]:.2f}" for k in PARTS),
             "", "kernels called from Python (inclusive: with everything they compile):"]
    for name, s in sorted(p["inclusive"].items(), key=lambda kv: -kv[1])[:top]:
        lines.append(f"  {s:6.2f}  {name}")
    lines += ["", "every compiled function (exclusive; " + " / ".join(PARTS) + "; signatures):"]
    for name, v in sorted(p["exclusive"].items(), key=lambda kv: -sum(kv[1].values()))[:top]:
        lines.append(f"  {sum(v.values()):6.2f}  {' / '.join(f'{v[k]:.2f}' for k in PARTS)}  "
                     f"x{p['signatures'].get(name, 0)}  {name}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from .cold import COLD  # here, not above: the child process runs this file's text without its package

    ap = argparse.ArgumentParser(prog="python -m baselines.perf.compile_profile", description=__doc__.split("\n")[0])
    ap.add_argument("workload", nargs="?", default="env", choices=sorted(COLD))
    ap.add_argument("--json", help="also write the profile to this file")
    ap.add_argument("--checkout", help="import the code of this checkout (default: this one)")
    ap.add_argument("--top", type=int, default=40, help="rows per table (default 40)")
    a = ap.parse_args(argv)
    p = run_profile(COLD[a.workload], Path(a.checkout) if a.checkout else None)
    print(format_profile(p, a.top))
    if a.json:
        Path(a.json).write_text(json.dumps(p, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    if sys.argv[1:] == ["--child"]:
        print(json.dumps(profile(sys.stdin.read())))
    else:
        sys.exit(main())
