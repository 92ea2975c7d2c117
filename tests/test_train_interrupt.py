"""scripts/train.py killed mid-run keeps an intact checkpoint and --resume continues from it."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[1]


def _train(out: Path, timesteps: int, *extra: str) -> list[str]:
    return [sys.executable, str(ROOT / "scripts" / "train.py"), "--team", "pursuers", "--scenario", "hunt_small",
            "--algo", "a2c", "--timesteps", str(timesteps), "--seed", "0", "--out", str(out), "--n-envs", "1",
            "--eval-every", "1", "--eval-episodes", "1", "--set", "max_cycles=30", "--no-progress", *extra]


def test_killed_training_resumes_from_its_last_checkpoint(tmp_path):
    out = tmp_path / "run"
    meta_path = tmp_path / "run.json"
    proc = subprocess.Popen(_train(out, 10_000_000), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
            if meta_path.exists() and len(json.loads(meta_path.read_text())["history"]) >= 2:
                break
            time.sleep(0.2)
        else:
            pytest.fail("no second checkpoint within 240 s")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    meta = json.loads(meta_path.read_text())  # intact: written atomically
    done = meta["timesteps_done"]
    assert done > 0 and (tmp_path / "run.zip").stat().st_size > 0
    target = done + 1
    subprocess.run(_train(out, target, "--resume", "--trust-model-code"), cwd=ROOT, check=True, capture_output=True,
                   timeout=300)
    resumed = json.loads(meta_path.read_text())
    assert resumed["timesteps_done"] > done  # continued, not restarted
    assert resumed["history"][: len(meta["history"])] == meta["history"]  # earlier evaluations kept
    from baselines.learn.sb3 import LearnedPolicy

    LearnedPolicy.load(str(out))
