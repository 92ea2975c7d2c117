"""Model files that cannot blow up memory or swap under a run (issue 24: 2, 3, 10): the json's network is checked
against the size of the weights before anything is built; the bytes loaded are the bytes hashed; a damaged
file is named with what is wrong."""

from __future__ import annotations

import io
import json
import os
import shutil
import time
import zipfile
from pathlib import Path

import psutil
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

import auv_hunt_env  # noqa: E402
import baselines  # noqa: E402
from baselines.bench import log, main  # noqa: E402
from baselines.bench.spec import make_policy, parse_policies  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PURSUERS = ROOT / "models" / "ppo_pursuers_hunt_corners.zip"
CFG = auv_hunt_env.make_scenario("hunt_corners")


def _copy(tmp_path: Path, name: str = "m") -> Path:
    dst = tmp_path / f"{name}.zip"
    shutil.copy(PURSUERS, dst)
    shutil.copy(PURSUERS.with_suffix(".json"), dst.with_suffix(".json"))
    return dst


def _edit_json(zip_path: Path, fn) -> None:
    p = zip_path.with_suffix(".json")
    p.write_text(json.dumps(fn(json.loads(p.read_text()))))


def _refused(load, match: str) -> tuple[float, float]:
    """(seconds, MB of resident memory gained) of `load()` raising a ValueError matching `match`."""
    proc = psutil.Process()
    rss, t = proc.memory_info().rss, time.perf_counter()
    with pytest.raises(ValueError, match=match):
        load()
    return time.perf_counter() - t, (proc.memory_info().rss - rss) / 1e6


@pytest.fixture(scope="module", autouse=True)
def _warm():
    baselines.make("ppo", config=CFG, path=str(PURSUERS))  # imports and first allocations out of the timings


# 2. the json cannot make the loader allocate what the weights do not hold ----------------------------------


@pytest.mark.parametrize("policy", [
    {"net_arch": {"pi": [4096] * 4, "vf": [4096] * 4}},  # 153 s and 0.93 GB before, then "do not fit"
    {"net_arch": {"pi": [65536] * 8, "vf": [65536] * 8}},  # one 17 GB tensor before: a RuntimeError
    {"net_arch": [65536, 65536]},
])
def test_a_huge_network_in_the_json_is_refused_before_it_is_built(tmp_path, policy):
    m = _copy(tmp_path)
    _edit_json(m, lambda d: d | {"policy": {"activation_fn": "Tanh"} | policy})
    seconds, mb = _refused(lambda: baselines.make("ppo", config=CFG, path=str(m)),
                           f"{m.with_suffix('.json')} is not a well-formed model: its policy block asks for a network "
                           r"of at least [\d,]+ parameters .* but policy.pth in m.zip is [\d,]+ bytes")
    assert seconds < 0.5 and mb < 50


@pytest.mark.parametrize("algo, extra", [("recurrent_ppo", {"lstm_hidden_size": 65536}),
                                         ("sac", {"net_arch": [8192] * 3})])
def test_the_size_check_covers_lstm_and_sac(tmp_path, algo, extra):
    pytest.importorskip("sb3_contrib")
    m = _copy(tmp_path)
    _edit_json(m, lambda d: d | {"train": d["train"] | {"algo": algo},
                                 "policy": {"net_arch": [64], "activation_fn": "Tanh"} | extra})
    seconds, mb = _refused(lambda: baselines.make("sb3", config=CFG, path=str(m)), "the weights cannot fill it")
    assert seconds < 0.5 and mb < 50


def test_too_many_layers_are_refused_naming_the_json(tmp_path):
    m = _copy(tmp_path)
    _edit_json(m, lambda d: d | {"policy": {"net_arch": [1] * 10_000, "activation_fn": "Tanh"}})
    with pytest.raises(ValueError, match=f"{m.with_suffix('.json')}.*at most 64 layer sizes"):
        baselines.make("ppo", config=CFG, path=str(m))


def test_a_features_extractor_that_does_not_fit_names_the_json(tmp_path):
    from baselines.learn.sb3.features import layout_kwargs

    m = _copy(tmp_path)
    huge = layout_kwargs(CFG) | {"map_cells": 65536, "n_rays": 65536}
    _edit_json(m, lambda d: d | {"policy": {"net_arch": [64], "activation_fn": "Tanh",
                                            "features_extractor": {"name": "hunt_features", "kwargs": huge}}})
    seconds, mb = _refused(lambda: baselines.make("ppo", config=CFG, path=str(m)),
                           f"{m.with_suffix('.json')} is not a well-formed model: policy.features_extractor does not "
                           "fit the model's observations")
    assert seconds < 0.5 and mb < 50


def _rllib_export(out: Path, hidden: int) -> Path:
    from baselines.bench.atomic import write_json
    from baselines.identity import config_json
    from baselines.learn.rllib import policy as rllib
    from baselines.learn.spaces import team_spaces

    obs_space, act_space = team_spaces(CFG)
    layers = [{"type": "linear", "in": obs_space.shape[0], "out": hidden}, {"type": "tanh"},
              {"type": "linear", "in": hidden, "out": hidden}, {"type": "tanh"},
              {"type": "linear", "in": hidden, "out": 4}]
    out.mkdir(parents=True, exist_ok=True)
    if hidden <= 64:
        torch.save(rllib.build_mlp(layers).state_dict(), out / "policy.pt")
    else:
        (out / "policy.pt").write_bytes(b"")
    write_json(out / "policy.json", {
        "format": rllib.FORMAT, "layers": layers,
        "output": {"distribution": "diag_gaussian", "action_dim": 2, "log_std": True},
        "observation_space": rllib.space_to_json(obs_space), "action_space": rllib.space_to_json(act_space),
        "config": config_json(CFG)})
    return out


def test_rllib_layers_the_weights_cannot_fill_are_refused_before_building(tmp_path):
    out = _rllib_export(tmp_path / "run", hidden=20_000)  # 2.4 KB json, empty policy.pt: 3.35 GB and 21 s before
    seconds, mb = _refused(lambda: baselines.make("rllib", CFG, path=str(out)),
                           f"{out / 'policy.json'} asks for a network of [\\d,]+ parameters .* but policy.pt is 0 "
                           "bytes")
    assert seconds < 0.5 and mb < 50


def test_rllib_weights_of_other_shapes_are_named_before_building(tmp_path):
    out = _rllib_export(tmp_path / "run", hidden=8)
    meta = json.loads((out / "policy.json").read_text())
    meta["layers"][2]["out"] = meta["layers"][4]["in"] = 9
    (out / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"policy.pt does not hold the weights .*2.weight: \(9, 8\) in the json, "
                                         r"\(8, 8\) in the file"):
        baselines.make("rllib", CFG, path=str(out))


def test_rllib_json_without_output_names_the_file(tmp_path):
    out = _rllib_export(tmp_path / "run", hidden=8)
    meta = json.loads((out / "policy.json").read_text())
    del meta["output"]
    (out / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=f"{out / 'policy.json'} has no valid 'output' block"):  # was a KeyError
        baselines.make("rllib", CFG, path=str(out))


# 10. a damaged file is named with what is wrong -----------------------------------------------------------


def test_a_zip_truncated_to_half_is_called_truncated(tmp_path):
    m = _copy(tmp_path)
    raw = m.read_bytes()
    m.write_bytes(raw[:len(raw) // 2])  # zipfile finds policy.pth's own (inner) directory: "no policy.pth" before
    with pytest.raises(ValueError, match=f"{m} is not a well-formed model: not a readable zip: truncated: it stops "
                                         f"after {len(raw) // 2:,} bytes"):
        baselines.make("ppo", config=CFG, path=str(m))


def test_a_truncated_policy_pth_is_called_damaged(tmp_path):
    m = _copy(tmp_path)
    with zipfile.ZipFile(PURSUERS) as zin, zipfile.ZipFile(m, "w") as zout:
        for item in zin.infolist():
            raw = zin.read(item.filename)
            zout.writestr(item, raw[:len(raw) // 2] if item.filename == "policy.pth" else raw)
    with pytest.raises(ValueError, match=f"{m}: policy.pth is damaged: truncated"):  # "negative seek value" before
        baselines.make("ppo", config=CFG, path=str(m))


# 3. the bytes loaded are the bytes hashed ------------------------------------------------------------------


def _untrained(tmp_path: Path) -> Path:
    from stable_baselines3 import PPO

    from baselines.learn.sb3 import make_vec_env, save_model

    venv = make_vec_env("hunt_corners", n_envs=1, seed=0)
    path = save_model(PPO("MlpPolicy", venv, seed=1, device="cpu"), tmp_path / "b" / "B", venv.config)
    venv.close()
    return path


def _replace_with(model: Path, other: Path) -> None:
    """`model` and its json replaced by `other`'s the way train.py writes a checkpoint (atomic renames)."""
    for src, dst in ((other, model), (other.with_suffix(".json"), model.with_suffix(".json"))):
        tmp = dst.with_name(dst.name + ".tmp")
        shutil.copy(src, tmp)
        os.replace(tmp, dst)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_model_replaced_after_policies_are_parsed_is_refused(tmp_path, monkeypatch, workers):
    m = _copy(tmp_path, "M")
    other = _untrained(tmp_path)
    real = log.open_log

    def open_log(*a, **kw):  # once partial.jsonl appears, B takes A's place
        f = real(*a, **kw)
        _replace_with(m, other)
        return f

    monkeypatch.setattr(log, "open_log", open_log)
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=f"{m} changed after it was hashed .*refused: the results would be credited "
                                         "to the other file"):
        main(["--scenario", "hunt_corners", "--policies", f"ppo:{m}", "--episodes", "2", "--max-cycles", "5",
              "--workers", workers, "--quiet", "--no-figures", "--out", str(out)])
    assert len((out / "partial.jsonl").read_text().splitlines()) == 1  # no episode credited to A


def test_the_pin_covers_the_json_and_rllib_files(tmp_path):
    m = _copy(tmp_path)
    spec = parse_policies(f"ppo:{m}")[0]
    assert spec.label.startswith("ppo:m@") and spec.pin == {
        "model": spec.sha256, "json": spec.json_sha256} and len(spec.json_sha256) == 64
    _edit_json(m, lambda d: d | {"timesteps_done": 1})  # only the json changes
    with pytest.raises(ValueError, match=f"{m.with_suffix('.json')} changed after it was hashed"):
        make_policy(spec, CFG)
    out = _rllib_export(tmp_path / "run", hidden=8)
    spec = parse_policies(f"rllib:{out}")[0]
    make_policy(spec, CFG)
    buf = io.BytesIO()
    torch.save({k: v + 1 for k, v in torch.load(out / "policy.pt", weights_only=True).items()}, buf)
    (out / "policy.pt").write_bytes(buf.getvalue())
    with pytest.raises(ValueError, match=f"{out / 'policy.pt'} changed after it was hashed"):
        make_policy(spec, CFG)


def test_a_trusted_model_is_loaded_from_the_bytes_hashed(tmp_path):
    m = _copy(tmp_path)
    spec = parse_policies(f"ppo:{m}")[0]
    _replace_with(m, _untrained(tmp_path))
    import dataclasses

    with pytest.raises(ValueError, match="changed after it was hashed"):
        make_policy(dataclasses.replace(spec, trust_model_code=True), CFG)
