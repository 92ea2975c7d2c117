"""`auv-hunt warmup` fills numba's cache so that a later process compiles nothing; bad flags are refused first."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from baselines import cli

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("argv, message", [
    (["--scenarios", "nosuch"], "--scenarios: unknown ['nosuch']; choose from"),
    (["--policies", "ipf,ppo"], "--policies: unknown ['ppo']; choose from"),
    (["--policies", ","], "--policies: unknown empty list"),
    (["--episodes", "0"], "--episodes must be in 1-20, got 0"),
])
def test_bad_flags_are_refused_before_any_episode(argv, message, capsys):
    assert cli.main(["warmup", *argv]) == 1
    err = capsys.readouterr().err
    assert err.startswith("auv-hunt warmup: error: ") and message in err and err.count("\n") == 1


def test_a_warmed_cache_serves_the_next_process(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(tmp_path)}
    cmd = [sys.executable, "-m", "baselines", "warmup", "--scenarios", "one_target", "--policies", "ipf,random",
           "--episodes", "1"]
    runs = [subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600) for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr[-2000:] + runs[1].stderr[-2000:]
    total = [int(re.search(r"^(\d+) functions compiled in [\d.]+ s; numba's cache: (.+)$", r.stdout, re.M)[1])
             for r in runs]
    assert total[0] > 0 and total[1] == 0, total
    assert re.search(r"^one_target, ipf: 1 episode\(s\), \d+ steps, [\d.]+ s, [1-9]\d* functions compiled$",
                     runs[0].stdout, re.M)
    assert "CompileNotice" in runs[0].stderr and "CompileNotice" not in runs[1].stderr
    assert str(tmp_path) in runs[1].stdout
