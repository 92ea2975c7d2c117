"""Training checkpoints carry the run identity; --resume refuses another run or a damaged file, naming it."""

from __future__ import annotations

import json
import shutil

import pytest

pytest.importorskip("stable_baselines3")

from baselines.bench import atomic  # noqa: E402
from baselines.learn.sb3 import LearnedPolicy, checkpoint  # noqa: E402
from baselines.learn.sb3.training import train  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


def _kw(tmp_path, **over):
    kw = dict(team="pursuers", scenario="hunt_small", algo="a2c", seed=0, out=str(tmp_path / "run"), n_envs=1,
              eval_every=0, eval_episodes=1, overrides={"max_cycles": 30}, progress=False, timesteps=64,
              save_every=0)
    return kw | over


@pytest.fixture
def trained(tmp_path):
    rec = train(**_kw(tmp_path))
    return tmp_path, rec


@pytest.mark.parametrize("over, named", [
    (dict(algo="ppo"), "algo: 'a2c' -> 'ppo'"),
    (dict(scenario="hunt_corners"), "scenario: 'hunt_small' -> 'hunt_corners'"),
    (dict(seed=3), "seed: 0 -> 3"),
    (dict(overrides={"max_cycles": 31}), "config.max_cycles: 30 -> 31"),
    (dict(team="targets", opponent="chase"), "team: 'pursuers' -> 'targets'"),
])
def test_resume_refuses_another_run_naming_the_field(trained, over, named):
    tmp_path, rec = trained
    before = (tmp_path / "run.json").read_bytes(), (tmp_path / "run.zip").read_bytes()
    with pytest.raises(ValueError, match="trained by another run") as e:
        train(**_kw(tmp_path, timesteps=200, resume=True, trust_model_code=True, **over))
    assert named in str(e.value)
    assert ((tmp_path / "run.json").read_bytes(), (tmp_path / "run.zip").read_bytes()) == before


def test_resume_is_weights_only_unless_trusted(trained):
    """Weights-only by default (issue 24; tests/test_resume_safety.py poisons the file); the full object if trusted."""
    tmp_path, rec = trained
    again = train(**_kw(tmp_path, timesteps=rec["timesteps_done"] + 1, resume=True))
    assert again["timesteps_done"] > rec["timesteps_done"]
    third = train(**_kw(tmp_path, timesteps=again["timesteps_done"] + 1, resume=True, trust_model_code=True))
    assert third["timesteps_done"] > again["timesteps_done"]


def test_truncated_checkpoint_is_named(trained):
    tmp_path, _ = trained
    z = tmp_path / "run.zip"
    z.write_bytes(z.read_bytes()[:3000])
    with pytest.raises(ValueError, match=f"{z} is not a readable checkpoint"):
        train(**_kw(tmp_path, timesteps=200, resume=True, trust_model_code=True))


def test_checkpoint_of_another_model_is_named(trained, tmp_path_factory):
    tmp_path, _ = trained
    other = tmp_path_factory.mktemp("other")
    train(**_kw(other, seed=0, timesteps=128))
    shutil.copy(other / "run.zip", tmp_path / "run.zip")  # a zip the json does not describe
    with pytest.raises(ValueError, match="is not the model run.json describes"):
        train(**_kw(tmp_path, timesteps=400, resume=True, trust_model_code=True))


def test_corrupt_json_is_named(trained):
    tmp_path, _ = trained
    (tmp_path / "run.json").write_text('{"train": "\x01')
    with pytest.raises(ValueError, match="run.json: not readable json"):
        train(**_kw(tmp_path, timesteps=200, resume=True, trust_model_code=True))
    with pytest.raises(ValueError, match="run.json is not a well-formed model: not readable json"):
        LearnedPolicy.load(tmp_path / "run")


def test_checkpoints_every_save_every_steps(tmp_path, monkeypatch):
    saved = []
    real = checkpoint.save_checkpoint

    def spy(model, zip_path, json_path, record):
        saved.append(record["timesteps_done"])
        return real(model, zip_path, json_path, record)

    monkeypatch.setattr(checkpoint, "save_checkpoint", spy)
    train(**_kw(tmp_path, timesteps=640, save_every=128))
    assert saved[:5] == [128, 256, 384, 512, 640]
    meta = json.loads((tmp_path / "run.json").read_text())
    assert meta["policy"]["activation_fn"] == "Tanh" and len(meta["model_sha256"]) == 64
    assert LearnedPolicy.load(tmp_path / "run").team == "pursuers"  # loads safely


def test_full_disk_keeps_the_last_checkpoint(tmp_path, monkeypatch):
    real = atomic.write_bytes
    n = []

    def full(path, data):
        n.append(path)
        if len(n) > 2:
            raise OSError(28, "No space left on device", str(path))
        return real(path, data)

    monkeypatch.setattr(checkpoint, "write_bytes", full)
    with pytest.raises(ValueError, match="cannot write the checkpoint .*run.zip: No space left on device"):
        train(**_kw(tmp_path, timesteps=640, save_every=128))
    meta = json.loads((tmp_path / "run.json").read_text())
    assert meta["timesteps_done"] == 256  # the second checkpoint, intact
    checkpoint.check_resume(tmp_path / "run.zip", tmp_path / "run.json", meta["train"], meta["config"])


def test_unwritable_out_is_one_line_before_training(tmp_path, monkeypatch):
    (tmp_path / "file").write_text("x")
    monkeypatch.setattr("baselines.learn.sb3.training.make_vec_env", lambda *a, **k: pytest.fail("work started"))
    with pytest.raises(ValueError, match=f"--out {tmp_path / 'file' / 'run'}: cannot write there"):
        train(**_kw(tmp_path, out=str(tmp_path / "file" / "run")))
