"""Resuming training runs no code from a checkpoint unless trusted, and never another run's checkpoint (issue 24: 1).

Every payload is `os.system("echo ... > MARKER")` in each pickled (`:serialized:`) entry of the zip's `data`;
the trusted load creates the marker, so the payloads are live."""

from __future__ import annotations

import base64
import hashlib
import importlib.util
import json
import os
import pickle
import shutil
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

import baselines.learn.sb3.curriculum as C  # noqa: E402
from baselines.learn.sb3.training import train  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")
ROOT = Path(__file__).resolve().parents[1]
STAGES = ("cur1_open50", "cur2_obst70")
OVER = dict(stage_timesteps=600, eval_every=400, eval_episodes=1, slots=8, progress=False, net_arch=(16,))


class _Payload:
    def __init__(self, cmd: str):
        self.cmd = cmd

    def __reduce__(self):
        return os.system, (self.cmd,)


def _poison(zip_path: Path, marker: Path, describe: bool = True) -> int:
    """Every `:serialized:` entry of `data` replaced by the payload (the json's model_sha256 updated, as an
    attacker who writes both files would); returns how many entries carry it."""
    payload = base64.b64encode(pickle.dumps(_Payload(f"echo PWNED >> {marker}"))).decode()
    src = zip_path.read_bytes()
    n = 0
    with zipfile.ZipFile(zip_path.with_suffix(".src"), "w") as zout:
        zin = zipfile.ZipFile(zip_path)
        for item in zin.infolist():
            raw = zin.read(item.filename)
            if item.filename == "data":
                data = json.loads(raw)
                for v in data.values():
                    if isinstance(v, dict) and ":serialized:" in v:
                        v[":serialized:"], n = payload, n + 1
                raw = json.dumps(data).encode()
            zout.writestr(item, raw)
    os.replace(zip_path.with_suffix(".src"), zip_path)
    assert zip_path.read_bytes() != src
    if describe:
        js = zip_path.with_suffix(".json")
        meta = json.loads(js.read_text())
        meta["model_sha256"] = hashlib.sha256(zip_path.read_bytes()).hexdigest()
        js.write_text(json.dumps(meta))
    return n


@pytest.fixture
def short(monkeypatch):
    real = C.auv_hunt_env.make_scenario
    monkeypatch.setattr(C.auv_hunt_env, "make_scenario", lambda name, **kw: real(name, max_cycles=30, **kw))


@pytest.fixture
def curriculum_run(tmp_path, short):
    out = tmp_path / "cur"
    rec = C.train_curriculum(str(out), stages=STAGES, timesteps=500, **OVER)
    return out, rec


# the curriculum ---------------------------------------------------------------------------------------------


def test_curriculum_resumes_a_poisoned_checkpoint_from_its_weights_only(curriculum_run, tmp_path):
    out, rec = curriculum_run
    marker = tmp_path / "MARKER"
    assert _poison(out.with_suffix(".zip"), marker) >= 8
    again = C.train_curriculum(str(out), stages=STAGES, timesteps=1300, resume=True, **OVER)
    assert not marker.exists()
    assert again["timesteps_done"] > rec["timesteps_done"] and again["history"][:len(rec["history"])] == \
        rec["history"]


def test_trusting_the_checkpoint_runs_its_code(curriculum_run, tmp_path):
    out, _ = curriculum_run
    marker = tmp_path / "MARKER"
    _poison(out.with_suffix(".zip"), marker)
    with pytest.raises(ValueError):  # os.system's return value is no policy class
        C.train_curriculum(str(out), stages=STAGES, timesteps=1300, resume=True, trust_model_code=True, **OVER)
    assert marker.exists()


@pytest.mark.parametrize("over, named", [
    (dict(seed=1), "seed: 0 -> 1"),
    (dict(net_arch=(32,)), "net_arch: [16] -> [32]"),
    (dict(stages=("cur1_open50", "cur3_two90")), "stages: [\"cur1_open50\", \"cur2_obst70\"] -> "),
])
def test_curriculum_refuses_another_runs_checkpoint_naming_it(curriculum_run, over, named):
    out, _ = curriculum_run
    before = out.with_suffix(".zip").read_bytes(), out.with_suffix(".json").read_bytes()
    with pytest.raises(ValueError, match="was trained by another run") as e:
        C.train_curriculum(str(out), **({"stages": STAGES, "timesteps": 1300, "resume": True} | OVER | over))
    assert named in str(e.value)
    assert (out.with_suffix(".zip").read_bytes(), out.with_suffix(".json").read_bytes()) == before


def test_curriculum_refuses_a_zip_its_json_does_not_describe(curriculum_run, tmp_path):
    out, _ = curriculum_run
    _poison(out.with_suffix(".zip"), tmp_path / "MARKER", describe=False)
    with pytest.raises(ValueError, match="is not the model cur.json describes"):
        C.train_curriculum(str(out), stages=STAGES, timesteps=1300, resume=True, **OVER)


def _script():
    spec = importlib.util.spec_from_file_location("train_curriculum", ROOT / "scripts" / "train_curriculum.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("with_json", [False, True])
def test_the_script_with_a_crafted_zip_runs_no_code(tmp_path, capsys, with_json):
    """The issue's command: a crafted zip copied to OUT.zip (alone, or with a shipped model's json)."""
    marker = tmp_path / "MARKER"
    out = tmp_path / "OUT"
    shutil.copy(ROOT / "models" / "ppo_pursuers_hunt_corners.zip", out.with_suffix(".zip"))
    if with_json:
        shutil.copy(ROOT / "models" / "ppo_pursuers_hunt_corners.json", out.with_suffix(".json"))
    _poison(out.with_suffix(".zip"), marker, describe=with_json)
    with pytest.raises(SystemExit):
        _script().main(["--out", str(out), "--no-imitation", "--timesteps", "100", "--no-progress"])
    err = capsys.readouterr().err
    assert ("was trained by another run" if with_json else "has no OUT.json, which names the run") in err
    assert not marker.exists()


# train.py ------------------------------------------------------------------------------------------------------


def _kw(tmp_path, **over):
    kw = dict(team="pursuers", scenario="hunt_small", algo="a2c", seed=0, out=str(tmp_path / "run"), n_envs=1,
              eval_every=0, eval_episodes=1, overrides={"max_cycles": 30}, progress=False, timesteps=64,
              save_every=0)
    return kw | over


@pytest.mark.parametrize("algo", ["a2c", "sac"])
def test_train_resumes_a_poisoned_checkpoint_from_its_weights_only(tmp_path, algo):
    rec = train(**_kw(tmp_path, algo=algo))
    marker = tmp_path / "MARKER"
    _poison(tmp_path / "run.zip", marker)
    again = train(**_kw(tmp_path, algo=algo, timesteps=rec["timesteps_done"] + 64, resume=True))
    assert not marker.exists() and again["timesteps_done"] > rec["timesteps_done"]
    _poison(tmp_path / "run.zip", marker)  # the resumed run wrote a clean checkpoint: poisoned again
    with pytest.raises(ValueError):
        train(**_kw(tmp_path, algo=algo, timesteps=again["timesteps_done"] + 64, resume=True,
                    trust_model_code=True))
    assert marker.exists()


def test_a_weights_only_resume_continues_the_optimizer_and_counters(tmp_path):
    from baselines.learn.sb3.policy import load_model

    rec = train(**_kw(tmp_path, timesteps=128))
    before = load_model(tmp_path / "run", trust_model_code=True)
    from baselines.learn.sb3 import resume
    from baselines.learn.sb3.policy import _algo_class
    from baselines.learn.sb3.vec_env import make_vec_env

    venv = make_vec_env("hunt_small", n_envs=1, seed=0)
    fresh = _algo_class("a2c")("MlpPolicy", venv, seed=5, device="cpu", n_steps=16)
    resume.load_weights(fresh, (tmp_path / "run.zip").read_bytes(), tmp_path / "run.zip")
    venv.close()
    assert fresh.num_timesteps == before.num_timesteps == rec["timesteps_done"]
    assert fresh._n_updates == before._n_updates > 0
    for (k, a), (_, b) in zip(fresh.policy.state_dict().items(), before.policy.state_dict().items()):
        assert (a == b).all(), k
    assert str(fresh.policy.optimizer.state_dict()) == str(before.policy.optimizer.state_dict())
