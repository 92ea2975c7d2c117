"""The README's commands run as written from another working directory, with relative and `~` paths (issue 24).

Each command is read from README.md, run from a temporary folder holding links to `scripts/` (and copies of the
models it names), with flags appended that only make it short (fewer episodes, steps, timesteps)."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
SHORT_BENCH = ["--episodes", "1", "--max-cycles", "20", "--workers", "1", "--quiet", "--no-figures"]


def readme_command(fragment: str) -> list[str]:
    """argv (after the interpreter) of the README line holding `fragment`, its comment dropped."""
    lines = [ln for ln in README.splitlines() if fragment in ln and "scripts/" in ln]
    assert lines, f"no README command with {fragment!r}"
    argv = shlex.split(lines[0], comments=True)
    return argv[1:]  # python / .venv-rllib/bin/python


def run(cwd: Path, argv: list[str], home: Path | None = None) -> subprocess.CompletedProcess:
    env = os.environ | ({"HOME": str(home)} if home else {})
    r = subprocess.run([sys.executable, *argv], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return r


@pytest.fixture
def workdir(tmp_path):
    """A working directory that is not the checkout: scripts/ linked, models/ copied (written to freely)."""
    (tmp_path / "scripts").symlink_to(ROOT / "scripts", target_is_directory=True)
    (tmp_path / "models").mkdir()
    for name in ("ppo_pursuers_comparison", "ppo_pursuers_hunt_corners"):
        for ext in (".zip", ".json"):
            shutil.copy(ROOT / "models" / f"{name}{ext}", tmp_path / "models" / f"{name}{ext}")
    return tmp_path


def test_the_benchmark_with_a_relative_model_and_out(workdir):
    argv = readme_command("--policies ipf,pf,ppo:models/ppo_pursuers_comparison.zip --out results/ppo")
    run(workdir, [*argv, *SHORT_BENCH])
    res = json.loads((workdir / "results" / "ppo" / "results.json").read_text())
    assert any(k.startswith("ppo:ppo_pursuers_comparison@") for k in res["policies"])


def test_home_paths_work_in_the_benchmark_and_train(workdir):
    home = workdir / "home"
    (home / "m").mkdir(parents=True)
    for ext in (".zip", ".json"):
        shutil.copy(ROOT / "models" / f"ppo_pursuers_hunt_corners{ext}", home / "m" / f"hc{ext}")
    run(workdir, ["scripts/benchmark.py", "--scenario", "hunt_corners", "--policies", "ipf,ppo:~/m/hc.zip", "--out",
                  "~/res", *SHORT_BENCH], home=home)
    assert (home / "res" / "results.json").exists() and not (workdir / "~").exists()
    run(workdir, ["scripts/train.py", "--team", "pursuers", "--scenario", "hunt_small", "--algo", "a2c",
                  "--timesteps", "32", "--n-envs", "1", "--eval-every", "0", "--eval-episodes", "1", "--set",
                  "max_cycles=20", "--no-progress", "--out", "~/m/new"], home=home)
    assert (home / "m" / "new.zip").exists() and (home / "m" / "new.json").exists()
    run(workdir, ["scripts/render_episode.py", "--scenario", "one_target", "--max-cycles", "20", "--out",
                  "~/fig.png"], home=home)
    assert (home / "fig.png").exists()


def test_train_evaluate_and_render_as_written(workdir):
    argv = readme_command("--team pursuers --scenario hunt_corners --timesteps 800000")
    run(workdir, [*argv, "--timesteps", "64", "--n-envs", "1", "--eval-every", "0", "--eval-episodes", "1",
                  "--set", "max_cycles=20", "--no-progress"])
    assert json.loads((workdir / "models" / "ppo_pursuers_hunt_corners.json").read_text())["timesteps_done"] >= 64
    argv = readme_command("--evaluate models/ppo_pursuers_hunt_corners")
    run(workdir, [*argv, "--eval-episodes", "1"])
    assert (workdir / "models" / "ppo_pursuers_hunt_corners_eval.json").exists()
    argv = readme_command("render_episode.py --scenario breakdown")
    run(workdir, [*argv, "--max-cycles", "40", "--every", "20"])
    assert (workdir / "fig6.png").stat().st_size > 0 and (workdir / "fig6.gif").stat().st_size > 0
