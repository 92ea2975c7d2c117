"""The `auv-hunt` console script (baselines/cli.py): help, each subcommand over the same code as scripts/."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from baselines import cli

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = {"benchmark": "benchmark.py", "train": "train.py", "render": "render_episode.py", "bench-env": "bench_env.py",
           "sweep": "sweep.py", "calibrate": "calibrate.py"}  # every script with its own command line


def _flags(text: str) -> set[str]:
    return set(re.findall(r"(?<![\w-])--[a-z][a-z-]*", text))


def test_top_level_help_lists_every_subcommand(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: auv-hunt SUBCOMMAND")
    assert all(re.search(rf"^  {c}\s", out, re.M) for c in cli.COMMANDS)
    assert set(SCRIPTS) <= set(cli.COMMANDS)
    assert cli.main([]) == 2 and "usage: auv-hunt" in capsys.readouterr().err
    assert cli.main(["nosuch"]) == 2 and "unknown subcommand 'nosuch'" in capsys.readouterr().err


@pytest.mark.parametrize("cmd", sorted(SCRIPTS))
def test_subcommand_help_has_the_scripts_flags(cmd, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main([cmd, "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: auv-hunt {cmd} ")
    script = subprocess.run([sys.executable, str(ROOT / "scripts" / SCRIPTS[cmd]), "--help"], capture_output=True,
                            text=True, timeout=120, cwd=ROOT)
    assert script.returncode == 0, script.stderr
    assert script.stdout.startswith(f"usage: {SCRIPTS[cmd]} ")
    assert _flags(out) == _flags(script.stdout) and "--help" in _flags(out)


def test_benchmark_subcommand_runs_and_reports_errors(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["--scenario", "one_target", "--policies", "random,zero", "--max-cycles", "20", "--episodes", "2",
            "--workers", "1", "--no-figures", "--quiet", "--out", str(out)]
    assert cli.main(["benchmark", *args]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["episodes"] == 2 and res["timing"]["backend"] == "local" and set(res["policies"]) == {"random", "zero"}
    assert cli.main(["benchmark", *args, "--episodes", "0", "--overwrite"]) == 1
    assert "auv-hunt benchmark: error: --episodes must be an integer >= 1" in capsys.readouterr().err


def test_console_script_declared_and_python_m():
    tomllib = pytest.importorskip("tomllib")
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"auv-hunt": "baselines.cli:main"}
    proc = subprocess.run([sys.executable, "-m", "baselines", "--help"], capture_output=True, text=True, timeout=120,
                          cwd=ROOT)
    assert proc.returncode == 0 and "benchmark" in proc.stdout


def test_every_script_with_a_command_line_has_its_subcommand():
    """scripts/ holds the subcommands' command lines (SCRIPTS) and tools that are not the product's commands."""
    tools = {"bench_train.py", "soak.py", "train_curriculum.py", "train_rllib.py"}
    assert {p.name for p in (ROOT / "scripts").glob("*.py")} == set(SCRIPTS.values()) | tools


def test_sweep_subcommand_runs(tmp_path, capsys):
    args = ["--sweep", "comm_range", "--scenario", "one_target", "--episodes", "1", "--workers", "1",
            "--max-cycles", "5", "--out", str(tmp_path), "--quiet"]
    assert cli.main(["sweep", *args]) == 0
    saved = json.loads((tmp_path / "comm_range.json").read_text())
    assert saved["field"] == "comm_range" and saved["episodes"] == 1
    assert cli.main(["sweep", "--sweep", "nope", "--out", str(tmp_path), "--quiet"]) == 1
    assert "auv-hunt sweep: error: --sweep must be one of" in capsys.readouterr().err


def test_calibrate_subcommand_reports_errors(tmp_path, capsys):
    pytest.importorskip("optuna")
    assert cli.main(["calibrate", "--seed", "1000", "--out", str(tmp_path), "--quiet"]) == 1
    assert "auv-hunt calibrate: error: --seed must be >= 100000" in capsys.readouterr().err
