"""Packaging: `python -m auv_hunt_env`, registry ids, LICENSE / CITATION, pins and the version history."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

import auv_hunt_env
from auv_hunt_env.__main__ import main as demo
from baselines import cli

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

ROOT = Path(__file__).resolve().parents[1]


def test_demo_with_ipf_is_deterministic(tmp_path, capsys):
    outs = []
    for k in range(2):
        png = tmp_path / f"f{k}.png"
        assert cli.main(["demo", "--scenario", "one_target", "--seed", "3", "--out", str(png)]) == 0
        text = capsys.readouterr().out
        assert "policy ipf" in text and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        outs.append(json.loads(text[text.index("{"):text.rindex("}") + 1]))
    assert outs[0] == outs[1] and outs[0]["success"] is True


def test_env_demo_plays_random_actions_without_baselines(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "baselines", None)  # `import baselines` would raise ImportError
    outs = []
    for k in range(2):
        assert demo(["--scenario", "hunt_corners", "--seed", "1", "--out", str(tmp_path / f"r{k}.png")]) == 0
        text = capsys.readouterr().out
        assert "policy random" in text
        outs.append(json.loads(text[text.index("{"):text.rindex("}") + 1]))
    assert outs[0] == outs[1]


@pytest.mark.parametrize("argv, field", [(["--scenario", "nope"], "--scenario"), (["--seed", "-1"], "--seed"),
                                         (["--out", "x.jpg"], "--out"), (["--out", "/no/such/dir/x.png"], "--out")])
def test_demo_bad_input(argv, field, capsys):
    with pytest.raises(SystemExit):
        demo(argv)
    assert field in capsys.readouterr().err


def test_registry_ids():
    pettingzoo = pytest.importorskip("pettingzoo")
    if not hasattr(pettingzoo, "make"):
        pytest.skip("PettingZoo without a registry")
    assert set(auv_hunt_env.REGISTRY_IDS) == set(auv_hunt_env.SCENARIOS) | set(auv_hunt_env.TRAINING_SCENARIOS)
    for name, env_id in auv_hunt_env.REGISTRY_IDS.items():
        env = pettingzoo.make("parallel", env_id)
        assert env.config.scenario == name
    env = pettingzoo.make("parallel", "auv_hunt/one_target_v0", max_cycles=7, n_rays=8)  # PettingZoo-style _v0
    assert (env.config.max_cycles, env.config.n_rays) == (7, 8)
    assert pettingzoo.make("aec", "auv_hunt/breakdown-v0").unwrapped.config.scenario == "breakdown"
    assert pettingzoo.make("parallel", auv_hunt_env.REGISTRY_ID).config.scenario == "comparison"
    with pytest.raises(ValueError, match="capture_count"):
        pettingzoo.make("parallel", "auv_hunt/comparison-v0", capture_count=0)


def test_license_citation_and_version_history():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert meta["license"] == "MIT"
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "auv-hunt-env developers" in text
    cff = (ROOT / "CITATION.cff").read_text()
    assert "cff-version: 1.2.0" in cff and "doi: 10.3390/app8060973" in cff
    assert f"version: {meta['version']}" in cff and f'__version__ = "{meta["version"]}"' in (
        ROOT / "auv_hunt_env" / "__init__.py").read_text()
    readme = (ROOT / "README.md").read_text()
    history = readme[readme.index("## Version history"):]
    assert "auv_hunt_v0" in history and meta["version"] in history


def _pins(path: Path) -> dict[str, str]:
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, sep, version = line.partition("==")
            assert sep and re.fullmatch(r"[0-9][0-9A-Za-z.+!-]*", version), f"{path.name}: not an exact pin: {line}"
            out[re.sub(r"[-_.]+", "-", name).lower()] = version
    return out


def _requirements(meta: dict, extras: tuple[str, ...]) -> list[str]:
    """The core dependencies and those of `extras`, with the project's own extras (`auv-hunt-env[a,b]`,
    as `dev` pulls `render`, `bench` and `train`) expanded."""
    reqs, todo, seen = list(meta["dependencies"]), list(extras), set()
    while todo:
        extra = todo.pop()
        if extra in seen:
            continue
        seen.add(extra)
        for req in meta["optional-dependencies"][extra]:
            own = re.fullmatch(r"auv-hunt-env\[([^\]]+)\]", req.replace(" ", ""))
            if own:
                todo += own.group(1).split(",")
            else:
                reqs.append(req)
    return reqs


@pytest.mark.parametrize("constraints, extras", [("constraints.txt", ("render", "bench", "train", "dev", "torchrl")),
                                                 ("constraints-rllib.txt", ("rllib",))])
def test_constraints_pin_every_direct_dependency(constraints, extras):
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = _pins(ROOT / constraints)
    reqs = _requirements(meta, extras)
    assert {"scipy>=1.10", "pygame-ce>=2.4"} <= set(reqs) or constraints != "constraints.txt"
    for req in reqs:
        name = re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9_.-]+", req).group(0)).lower()
        assert name in pins, f"{constraints} does not pin {name} ({req})"
        exact = re.search(r"==\s*([^,;\s]+)", req)
        if exact:
            assert pins[name] == exact.group(1), f"{constraints}: {name}=={pins[name]} but pyproject says {req}"
