"""A corrupt numba cache in __pycache__ is repaired (deleted, recompiled, said so) instead of crashing."""

from __future__ import annotations

import pickle
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import warnings, auv_hunt_env
warnings.simplefilter("always")
env = auv_hunt_env.parallel_env("one_target", max_cycles=5)
env.reset(seed=0)
while env.agents:
    env.step({a: [0.5, 0.0] for a in env.agents})
print("OK")
"""


def test_corrupt_numba_cache_is_cleared_and_recompiled(tmp_path):
    pkg = tmp_path / "auv_hunt_env"
    shutil.copytree(ROOT / "auv_hunt_env", pkg)  # keeps mtimes: the copied cache is valid for the copy
    warm = subprocess.run([sys.executable, "-c", SCRIPT], cwd=tmp_path, capture_output=True, text=True,
                          env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"}, timeout=600)
    assert warm.returncode == 0, warm.stderr[-2000:]
    cache = pkg / "__pycache__"
    newest = lambda pattern: max(cache.glob(pattern), key=lambda f: f.stat().st_mtime)  # noqa: E731 - not a stale entry
    index = newest("world._ramp-*.nbi")
    with open(index, "rb") as f:
        pickle.load(f)  # numba's version key, then the pickled index
        torn = index.read_bytes()[: f.tell() + 12]
    index.write_bytes(torn)  # torn index: the version checks, the rest is cut
    data = newest("perception._new_bundles-*.nbc")
    data.write_bytes(b"\x80\x04garbage")  # damaged data: UnpicklingError
    run = subprocess.run([sys.executable, "-c", SCRIPT], cwd=tmp_path, capture_output=True, text=True,
                         env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"}, timeout=600)
    assert run.returncode == 0 and run.stdout.strip() == "OK", run.stderr[-2000:]
    assert "CorruptCacheWarning" in run.stderr and str(cache) in run.stderr
    assert "_ramp" in run.stderr and "_new_bundles" in run.stderr
    again = subprocess.run([sys.executable, "-c", SCRIPT], cwd=tmp_path, capture_output=True, text=True,
                           env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"}, timeout=600)
    assert again.returncode == 0 and "CorruptCacheWarning" not in again.stderr  # rewritten whole


def test_a_second_run_compiles_nothing(tmp_path):
    """The first run fills the cache (`NUMBA_CACHE_DIR`, empty as after installing); a second process then
    loads every kernel of the default env's reset and steps from it: no compile at all."""
    count = SCRIPT.replace('print("OK")', "print(len(compiled))").replace(
        "import warnings, auv_hunt_env",
        "import warnings\nfrom numba.core import event\ncompiled = []\n"
        "class L(event.Listener):\n    def on_start(self, e): compiled.append(e.data['dispatcher'])\n"
        "    def on_end(self, e): pass\n"
        "event.register('numba:compile', L())\nimport auv_hunt_env",
    ).replace('"one_target", max_cycles=5', "max_cycles=100")
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "NUMBA_CACHE_DIR": str(tmp_path)}
    counts, notices = [], []
    for _ in range(2):
        run = subprocess.run([sys.executable, "-c", count], cwd=tmp_path, capture_output=True, text=True, env=env,
                             timeout=600)
        assert run.returncode == 0, run.stderr[-2000:]
        counts.append(int(run.stdout.split()[-1]))
        notices.append([line for line in run.stderr.splitlines() if "CompileNotice" in line])
    assert counts[0] > 0 and counts[1] == 0, counts
    # the first run says once why it waits, at the user's line (the reset); the warm run says nothing
    assert len(notices[0]) == 1 and re.match(r"<string>:\d+: CompileNotice: auv_hunt_env: compiling", notices[0][0])
    assert notices[1] == []
