"""Ray RLlib path: a tiny scripts/train_rllib.py run -> checkpoint -> resume -> export -> team policy -> episode.

Runs only where ray is importable (the `[rllib]` extra, CI's second venv)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

ray = pytest.importorskip("ray")
torch = pytest.importorskip("torch")

import auv_hunt_env  # noqa: E402
import baselines  # noqa: E402
from baselines.learn.rllib import training as rllib  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")
ROOT = Path(__file__).resolve().parents[1]
TINY = ["--scenario", "hunt_corners", "--batch-size", "200", "--minibatch-size", "100", "--epochs", "1",
        "--set", "max_cycles=60", "--hiddens", "16,16", "--num-cpus", "1", "--no-progress"]


def _script():
    spec = importlib.util.spec_from_file_location("train_rllib", ROOT / "scripts" / "train_rllib.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("rllib") / "run"
    script = _script()
    assert script.main([*TINY, "--iterations", "1", "--out", str(out)]) == 0
    first = json.loads((out / "checkpoint" / "history.json").read_text())
    assert len(first) == 1
    with pytest.raises(SystemExit):  # the checkpoint's state is pickled: restoring it runs code, so opt in
        script.main([*TINY, "--iterations", "2", "--out", str(out), "--resume"])
    assert script.main([*TINY, "--iterations", "2", "--out", str(out), "--resume", "--trust-model-code"]) == 0
    return out


def test_checkpoint_resume_and_metrics(run_dir):
    hist = json.loads((run_dir / "progress.json").read_text())["history"]
    assert [h["iteration"] for h in hist] == [1, 2]
    assert [h["env_steps_lifetime"] for h in hist] == [200, 400]  # resumed, not restarted
    for h in hist:  # 60-step episodes: several end in each iteration, and their metrics reach the results
        assert h["episodes"] >= 3 and h["success_rate"] is not None
        assert h["hunting_time_s_mean"] is not None and h["agent_steps"] == 4 * 200
    assert (run_dir / "checkpoint" / "rllib_checkpoint.json").exists()
    assert not list(run_dir.glob(".checkpoint*"))  # the temp dir was renamed, the old one removed
    assert (run_dir / "curve.png").stat().st_size > 0


def test_resume_refuses_other_settings(run_dir):
    with pytest.raises(SystemExit):
        _script().main([*TINY[2:], "--scenario", "hunt_small", "--iterations", "3", "--out", str(run_dir),
                        "--resume", "--trust-model-code"])


def test_resume_without_trust_is_refused_naming_the_checkpoint(run_dir, capsys):
    with pytest.raises(SystemExit):
        _script().main([*TINY, "--iterations", "3", "--out", str(run_dir), "--resume"])
    err = capsys.readouterr().err
    assert f"--resume restores {run_dir / 'checkpoint'}" in err and "--trust-model-code" in err


def test_the_readme_commands_run_as_written_from_another_directory(tmp_path):
    """The docs' train, resume and benchmark lines (docs/rl_libraries.md; relative --out runs/...), from a temporary
    working directory: Ray's save_to_path took the relative path for a URI ("URI has empty scheme") before."""
    import os
    import shlex
    import subprocess
    import sys

    (tmp_path / "scripts").symlink_to(ROOT / "scripts", target_is_directory=True)
    lines = [ln for ln in (ROOT / "docs" / "rl_libraries.md").read_text().splitlines()
             if "scripts/train_rllib.py --scenario hunt_corners" in ln or "rllib:runs/rllib_hunt_corners" in ln]
    assert len(lines) == 3
    short = {0: [*TINY, "--iterations", "1"], 1: [*TINY, "--iterations", "2"],
             2: ["--episodes", "1", "--max-cycles", "60", "--workers", "1", "--quiet", "--no-figures"]}
    for k, line in enumerate(lines):
        argv = shlex.split(line, comments=True)[1:]
        r = subprocess.run([sys.executable, *argv, *short[k]], cwd=tmp_path, capture_output=True, text=True,
                           timeout=900, env=os.environ | {"PYTHONWARNINGS": "ignore"})
        assert r.returncode == 0, r.stderr[-3000:]
    hist = json.loads((tmp_path / "runs" / "rllib_hunt_corners" / "progress.json").read_text())["history"]
    assert [h["iteration"] for h in hist] == [1, 2]
    res = json.loads((tmp_path / "results" / "results.json").read_text())
    assert any(k.startswith("rllib:rllib_hunt_corners@") for k in res["policies"])


def test_export_is_plain_torch_and_matches_the_module(run_dir):
    meta = json.loads((run_dir / "policy.json").read_text())
    assert meta["format"] == rllib.FORMAT and meta["iterations"] == 2
    assert [x["type"] for x in meta["layers"]] == ["linear", "tanh", "linear", "tanh", "linear"]
    state = torch.load(run_dir / "policy.pt", weights_only=True)
    assert all(isinstance(v, torch.Tensor) for v in state.values())
    # the exported network acts as the checkpoint's RLModule does (deterministic: the Gaussian mean)
    from ray.rllib.core.rl_module.rl_module import RLModule

    path = run_dir / "checkpoint" / "learner_group" / "learner" / "rl_module" / rllib.MODULE_ID
    module = RLModule.from_checkpoint(path)
    cfg = auv_hunt_env.make_scenario("hunt_corners", max_cycles=60)
    policy = rllib.RLlibPolicy(cfg, path=run_dir)
    env = auv_hunt_env.parallel_env(cfg)
    obs, _ = env.reset(seed=3)
    names = list(obs)
    with torch.no_grad():
        out = module.forward_inference({"obs": torch.as_tensor(np.stack([obs[n] for n in names]))})
    mean = out["action_dist_inputs"][:, :2].clamp(-1, 1).numpy()
    acts = policy.act(obs)
    np.testing.assert_allclose(np.stack([acts[n] for n in names]), mean, atol=1e-6)


def test_team_policy_runs_an_episode_deterministically(run_dir):
    cfg = auv_hunt_env.make_scenario("hunt_corners", max_cycles=60)
    env = auv_hunt_env.parallel_env(cfg)
    eps = [baselines.run_episode(env, baselines.make("rllib", cfg, path=str(run_dir)), seed=5) for _ in range(2)]
    assert eps[0]["steps"] == 60 and eps[0] == eps[1]


def test_bad_arguments(tmp_path):
    script = _script()
    for argv in (["--iterations", "0"], ["--set", "warp_drive=1"], ["--set", "capture_count=0"],
                 ["--batch-size", "4"], ["--hiddens", "a,b"]):
        with pytest.raises(SystemExit):
            script.main([*argv, "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()  # refused before any work
    with pytest.raises(ValueError, match="env_runners"):
        rllib.ppo_config("hunt_corners", env_runners=-1)
    with pytest.raises(ValueError, match="learners"):
        rllib.hunt_config({"scenario": "hunt_corners", "overrides": {"learners": "targets"}})
    with pytest.raises(ValueError, match="agent_id"):
        rllib.policy_mapping_fn("target_0")
