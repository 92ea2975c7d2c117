"""Model files that cannot attack: learned policies load from weights + json, nothing unpickled."""

from __future__ import annotations

import base64
import json
import os
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

import auv_hunt_env  # noqa: E402
import baselines  # noqa: E402
from baselines.bench import main  # noqa: E402
from baselines.learn.sb3 import ChasePolicy, LearnedPolicy  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
PURSUERS = MODELS / "ppo_pursuers_hunt_corners.zip"
TARGETS = MODELS / "ppo_targets_evade_small.zip"


class _Payload:
    """Unpickling this runs a shell command (what a hostile model file can hold)."""

    def __init__(self, cmd: str):
        self.cmd = cmd

    def __reduce__(self):
        return os.system, (self.cmd,)


def _evil_copy(src: Path, dst: Path, marker: Path, entry: str = "data") -> Path:
    """`src` with `policy_class` (entry "data") or the whole `policy.pth` replaced by a pickled os.system call."""
    payload = pickle.dumps(_Payload(f"echo PWNED > {marker}"))
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            raw = zin.read(item.filename)
            if item.filename == entry == "data":
                data = json.loads(raw)
                data["policy_class"][":serialized:"] = base64.b64encode(payload).decode()
                data["lr_schedule"][":serialized:"] = base64.b64encode(payload).decode()
                raw = json.dumps(data).encode()
            elif item.filename == entry:
                raw = payload
            zout.writestr(item, raw)
    shutil.copy(src.with_suffix(".json"), dst.with_suffix(".json"))
    return dst


def _observations(zip_path: Path, n: int = 6) -> list[dict]:
    meta = json.loads(zip_path.with_suffix(".json").read_text())
    team = meta["train"]["team"]
    cfg = auv_hunt_env.make_scenario(meta["train"]["scenario"])
    kw = {"learners": team} | ({"pursuer_policy": ChasePolicy(cfg)} if team == "targets" else {})
    env = auv_hunt_env.parallel_env(cfg, **kw)
    out = []
    rng = np.random.default_rng(0)
    for seed in range(n):
        obs, _ = env.reset(seed=seed)
        out.append(obs)
        for _ in range(5):
            obs, *_ = env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
        out.append(obs)
    return out


@pytest.mark.parametrize("path", [PURSUERS, TARGETS], ids=["pursuers", "targets"])
def test_shipped_models_load_safely_with_the_same_actions(path):
    safe = LearnedPolicy.load(path)
    full = LearnedPolicy.load(path, trust_model_code=True)
    assert not hasattr(safe.model, "learn")  # the policy module, not an SB3 algorithm object
    for obs in _observations(path):
        a, b = safe.act(obs), full.act(obs)
        assert list(a) == list(b)
        np.testing.assert_array_equal(np.stack(list(a.values())), np.stack(list(b.values())))


def test_malicious_zip_runs_no_code(tmp_path):
    marker = tmp_path / "PWNED"
    evil = _evil_copy(PURSUERS, tmp_path / "evil.zip", marker)
    pol = baselines.make("ppo", config="hunt_corners", path=str(evil))
    obs = _observations(PURSUERS, 1)[0]
    ref = LearnedPolicy.load(PURSUERS).act(obs)
    np.testing.assert_array_equal(np.stack(list(pol.act(obs).values())), np.stack(list(ref.values())))
    out = tmp_path / "bench"
    main(["--scenario", "hunt_corners", "--policies", f"ppo:{evil}", "--episodes", "1", "--max-cycles", "5",
          "--workers", "1", "--quiet", "--no-figures", "--out", str(out)])
    assert not marker.exists()


def test_trusting_the_file_is_the_old_full_load(tmp_path):
    """--trust-model-code is what its name says: the hostile file's code runs (documented risk)."""
    marker = tmp_path / "PWNED"
    evil = _evil_copy(PURSUERS, tmp_path / "evil.zip", marker)
    with pytest.raises(Exception):  # noqa: B017,PT011 - os.system's return value is no policy class
        baselines.make("ppo", config="hunt_corners", path=str(evil), trust_model_code=True)
    assert marker.exists()


def test_malicious_weights_are_refused_naming_the_file(tmp_path):
    marker = tmp_path / "PWNED"
    evil = _evil_copy(PURSUERS, tmp_path / "evil.zip", marker, entry="policy.pth")
    with pytest.raises(ValueError, match=f"{evil}.*policy.pth is not a plain state dict"):
        baselines.make("ppo", config="hunt_corners", path=str(evil))
    assert not marker.exists()


def _junk(tmp_path: Path, kind: str) -> Path:
    p = tmp_path / "m.zip"
    if kind == "text":
        p.write_text("not a zip")
    elif kind == "truncated":
        p.write_bytes(PURSUERS.read_bytes()[:5000])
    elif kind == "no_pth":
        with zipfile.ZipFile(p, "w") as z:
            z.writestr("data", "{}")
    elif kind == "other_net":
        shutil.copy(PURSUERS, p)
        meta = json.loads(PURSUERS.with_suffix(".json").read_text())
        meta["policy"] = {"net_arch": [32], "activation_fn": "Tanh"}
        p.with_suffix(".json").write_text(json.dumps(meta))
        return p
    elif kind == "bad_json":
        shutil.copy(PURSUERS, p)
        p.with_suffix(".json").write_text('{"config": {"n_auvs": "\x01')
        return p
    elif kind == "no_json":
        shutil.copy(PURSUERS, p)
        return p
    shutil.copy(PURSUERS.with_suffix(".json"), p.with_suffix(".json"))
    return p


@pytest.mark.parametrize("kind, message", [
    ("text", "not a readable zip"), ("truncated", "not a readable zip"), ("no_pth", "no policy.pth"),
    ("other_net", "do not fit the ppo network"), ("bad_json", "not readable json"), ("no_json", "no m.json beside"),
])
def test_not_a_model_is_a_clear_error_naming_it(tmp_path, kind, message):
    p = _junk(tmp_path, kind)
    with pytest.raises(ValueError, match=message) as e:
        baselines.make("ppo", config="hunt_corners", path=str(p))
    assert "m.zip" in str(e.value) or "m.json" in str(e.value)
    with pytest.raises(ValueError, match=message):
        main(["--scenario", "hunt_corners", "--policies", f"ppo:{p}", "--out", str(tmp_path / "o"), "--quiet"])


def test_model_that_does_not_fit_is_refused_when_policies_are_parsed(tmp_path):
    out = tmp_path / "never"
    with pytest.raises(ValueError, match=r"--policies: cannot build policy 'ppo:ppo_pursuers_hunt_corners@.*"
                                         r"does not fit scenario 'comparison'"):
        main(["--scenario", "comparison", "--policies", f"ipf,ppo:{PURSUERS}", "--episodes", "1", "--quiet",
              "--out", str(out)])
    assert not out.exists()
    with pytest.raises(ValueError, match="acts for the targets"):
        main(["--scenario", "evade_small", "--policies", f"ppo:{TARGETS}", "--quiet", "--out", str(out)])
    assert not out.exists()


def test_resume_with_another_model_file_is_refused(tmp_path):
    """Issue 15, case 1: the same NAME with another model is another policy (label and identity)."""
    from stable_baselines3 import PPO

    from baselines.learn.sb3 import make_vec_env, save_model

    venv = make_vec_env("hunt_corners", n_envs=1, seed=0)
    untrained = tmp_path / "untrained.zip"
    save_model(PPO("MlpPolicy", venv, seed=1, device="cpu"), untrained, venv.config)
    venv.close()
    out = tmp_path / "A"
    base = ["--scenario", "hunt_corners", "--episodes", "1", "--max-cycles", "10", "--workers", "1", "--quiet",
            "--no-figures", "--out", str(out)]
    first = main([*base, "--policies", f"ipf,ppo:{PURSUERS}"])
    assert [k for k in first["policies"]][1].startswith("ppo:ppo_pursuers_hunt_corners@")
    with pytest.raises(ValueError, match="policies.ppo:untrained@") as e:
        main([*base, "--policies", f"ipf,ppo:{untrained}", "--resume"])
    assert "ppo:ppo_pursuers_hunt_corners@" in str(e.value)
