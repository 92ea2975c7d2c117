"""The exported RLlib policy format and `RLlibPolicy` without Ray: loading, fit checks, acting, the benchmark."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import auv_hunt_env  # noqa: E402
import baselines  # noqa: E402
from baselines.bench.atomic import write_json  # noqa: E402
from baselines.identity import config_json  # noqa: E402
from baselines.learn.rllib import training as rllib  # noqa: E402
from baselines.learn.spaces import team_spaces  # noqa: E402

torch.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]


def _export(out, cfg, hidden=8, seed=0):
    """A policy in the exported format, written by hand (what export_policy writes from an RLModule)."""
    obs_space, act_space = team_spaces(cfg)
    n_in = obs_space.shape[0]
    n_out = 4 if cfg.action_type == "continuous" else 9
    layers = [{"type": "linear", "in": n_in, "out": hidden}, {"type": "tanh"},
              {"type": "linear", "in": hidden, "out": n_out}]
    torch.manual_seed(seed)
    net = rllib.build_mlp(layers)
    out.mkdir(parents=True, exist_ok=True)
    torch.save(net.state_dict(), out / "policy.pt")
    output = ({"distribution": "diag_gaussian", "action_dim": 2, "log_std": True} if n_out == 4
              else {"distribution": "categorical", "n": 9})
    write_json(out / "policy.json", {
        "format": rllib.FORMAT, "module_id": rllib.MODULE_ID, "framework": "torch", "weights": "policy.pt",
        "layers": layers, "output": output, "observation_space": rllib.space_to_json(obs_space),
        "action_space": rllib.space_to_json(act_space), "config": config_json(cfg)})
    return out, net


@pytest.fixture
def policy_dir(tmp_path):
    return _export(tmp_path / "run", auv_hunt_env.make_scenario("hunt_corners", max_cycles=50))


def test_acts_like_the_network_and_needs_no_ray(policy_dir):
    out, net = policy_dir
    cfg = auv_hunt_env.make_scenario("hunt_corners", max_cycles=50)
    for path in (out, out / "policy.pt", out / "policy.json", out / "policy"):
        policy = baselines.make("rllib", cfg, path=str(path))
        env = auv_hunt_env.parallel_env(cfg)
        obs, _ = env.reset(seed=0)
        acts = policy.act(obs)
        with torch.no_grad():
            ref = net(torch.as_tensor(np.stack([obs[a] for a in obs])))[:, :2].clamp(-1, 1).numpy()
        np.testing.assert_allclose(np.stack([acts[a] for a in obs]), ref, atol=1e-6)
        assert all(a.dtype == np.float32 and a.shape == (2,) for a in acts.values())
    assert policy.act({}) == {}
    code = (f"import sys, baselines; p = baselines.make('rllib', 'hunt_corners', path={str(out)!r}); "
            "import auv_hunt_env; e = auv_hunt_env.parallel_env('hunt_corners'); o, _ = e.reset(seed=0); "
            "p.act(o); assert 'ray' not in sys.modules, 'ray was imported'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_same_seed_same_episode(policy_dir):
    out, _ = policy_dir
    cfg = auv_hunt_env.make_scenario("hunt_corners", max_cycles=50)
    env = auv_hunt_env.parallel_env(cfg)
    det = [baselines.run_episode(env, rllib.RLlibPolicy(cfg, path=out), seed=3) for _ in range(2)]
    assert det[0] == det[1]
    sampled = [baselines.run_episode(env, rllib.RLlibPolicy(cfg, path=out, deterministic=False), seed=s)
               for s in (3, 3, 4)]
    assert sampled[0] == sampled[1] and sampled[0] != sampled[2]


def test_categorical_policy(tmp_path):
    cfg = auv_hunt_env.make_scenario("hunt_corners", action_type="discrete", max_cycles=20)
    out, _ = _export(tmp_path / "d", cfg)
    env = auv_hunt_env.parallel_env(cfg)
    policy = rllib.RLlibPolicy(cfg, path=out)
    obs, _ = env.reset(seed=0)
    acts = policy.act(obs)
    assert all(isinstance(a, int) and 0 <= a < 9 for a in acts.values())
    assert baselines.run_episode(env, policy, seed=0)["steps"] == 20


def test_refuses_files_that_do_not_fit(policy_dir, tmp_path):
    out, _ = policy_dir
    with pytest.raises(ValueError, match=r"policy\.json does not fit config 'comparison': its observation_space"):
        rllib.RLlibPolicy("comparison", path=out)
    with pytest.raises(ValueError, match="action_space"):
        rllib.RLlibPolicy(auv_hunt_env.make_scenario("hunt_corners", action_type="discrete"), path=out)
    with pytest.raises(ValueError, match="path:.*missing"):
        rllib.RLlibPolicy("hunt_corners", path=tmp_path / "nothing")
    with pytest.raises(ValueError, match="path: rllib policy needs"):
        baselines.make("rllib", "hunt_corners")
    meta = json.loads((out / "policy.json").read_text())
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "policy.pt").write_bytes((out / "policy.pt").read_bytes())
    write_json(bad / "policy.json", {**meta, "format": "something-else"})
    with pytest.raises(ValueError, match="format"):
        rllib.RLlibPolicy("hunt_corners", path=bad)
    write_json(bad / "policy.json", {**meta, "layers": [{"type": "linear", "in": 68, "out": 3}]})
    with pytest.raises(ValueError, match=r"policy\.pt does not hold the weights"):
        rllib.RLlibPolicy("hunt_corners", path=bad)
    write_json(bad / "policy.json", meta)
    torch.save({"0.weight": object()}, bad / "policy.pt")  # needs unpickling: refused by weights_only
    with pytest.raises(ValueError, match=r"policy\.pt"):
        rllib.RLlibPolicy("hunt_corners", path=bad)
    (bad / "policy.pt").write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match=r"policy\.pt"):
        rllib.RLlibPolicy("hunt_corners", path=bad)
    with pytest.raises(ValueError, match="deterministic"):
        rllib.RLlibPolicy("hunt_corners", path=out, deterministic="yes")


def test_benchmark_runs_an_rllib_policy(policy_dir, tmp_path):
    from baselines.bench import main

    out, _ = policy_dir
    main(["--scenario", "hunt_corners", "--policies", f"ipf,rllib:{out}", "--episodes", "2", "--workers", "1",
          "--max-cycles", "50", "--out", str(tmp_path / "bench"), "--quiet", "--no-figures"])
    res = json.loads((tmp_path / "bench" / "results.json").read_text())
    assert "rllib" in json.dumps(res)
