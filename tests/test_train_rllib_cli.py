"""scripts/train_rllib.py's command line without Ray: `--set` parses as the benchmark's, `--resume` checks.

`rllib.hunt_config` is replaced by a recorder that stops the script there: after parsing (and the --resume
merge), before any value check or Ray import, so any literal reaches it."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from baselines.bench.spec import parse_overrides
from baselines.learn.rllib import training as rllib

ROOT = Path(__file__).resolve().parents[1]
# unquoted and quoted strings, words that are not literals, None, bools, ints, floats, tuples, lists, nesting
SETS = ["collision=penalty", "current='uniform'", "action_type=true", "comm_range=None", "obs_max_auvs=none",
        "learners=True", "scenario=False", "max_cycles=60", "n_auvs= -3 ", "dt=0.25", "capture_radius=3e0",
        "n_obstacles=[1, 2]", "obstacle_size=(3.0, 8.0)", "breakdowns=[[0, 5.0]]", "target_starts=a=b",
        "auv_starts="]


class _Stop(Exception):
    pass


def _script():
    spec = importlib.util.spec_from_file_location("train_rllib", ROOT / "scripts" / "train_rllib.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def overrides_seen(monkeypatch):
    """The overrides each `main` call hands to `rllib.hunt_config` (which then stops the run)."""
    seen = []

    def hunt_config(env_config):
        seen.append(env_config["overrides"])
        raise _Stop

    monkeypatch.setattr(rllib, "hunt_config", hunt_config)
    return seen


def _set_args(pairs):
    return [x for p in pairs for x in ("--set", p)]


def test_set_parses_like_the_benchmark(tmp_path, overrides_seen):
    with pytest.raises(_Stop):
        _script().main([*_set_args(SETS), "--out", str(tmp_path / "run")])
    assert overrides_seen == [parse_overrides(SETS)]
    assert overrides_seen[0] == {
        "collision": "penalty", "current": "uniform", "action_type": "true", "comm_range": None,
        "obs_max_auvs": "none", "learners": True, "scenario": False, "max_cycles": 60, "n_auvs": -3, "dt": 0.25,
        "capture_radius": 3.0, "n_obstacles": (1, 2), "obstacle_size": (3.0, 8.0), "breakdowns": ((0, 5.0),),
        "target_starts": "a=b", "auv_starts": ""}
    assert [type(v) for v in overrides_seen[0].values()] == [
        str, str, str, type(None), str, bool, bool, int, int, float, float, tuple, tuple, tuple, str, str]


@pytest.mark.parametrize("bad", ["collision", "=3", "warp_drive=1"])
def test_bad_set_exits_before_work(tmp_path, overrides_seen, bad, capsys):
    with pytest.raises(SystemExit) as e:
        _script().main(["--set", bad, "--out", str(tmp_path / "run")])
    assert e.value.code == 2 and "--set" in capsys.readouterr().err
    assert overrides_seen == [] and not (tmp_path / "run").exists()


def test_resume_accepts_the_saved_tuple_override_and_refuses_another(tmp_path, overrides_seen, capsys):
    out = tmp_path / "run"
    out.mkdir()
    run = {"scenario": "hunt_corners", "overrides": {"n_obstacles": [1, 2]}, "seed": 0, "batch_size": 1024,
           "minibatch_size": 256, "epochs": 10, "lr": 3e-4, "hiddens": [64, 64]}
    (out / "run.json").write_text(json.dumps(run))
    for spelling in ("n_obstacles=(1, 2)", "n_obstacles=[1, 2]"):  # run.json holds lists: both are that run
        with pytest.raises(_Stop):
            _script().main(["--set", spelling, "--out", str(out), "--resume"])
    assert overrides_seen == [{"n_obstacles": [1, 2]}] * 2  # the saved run's overrides
    with pytest.raises(SystemExit):
        _script().main(["--set", "n_obstacles=(1, 3)", "--out", str(out), "--resume"])
    assert "was trained with overrides=" in capsys.readouterr().err
