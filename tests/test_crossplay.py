"""Issue 26: `benchmark.py --targets A,B,...` (one paired run per target policy, crossplay.json / crossplay.md,
resume, refusals before any work)."""

from __future__ import annotations

import json

import pytest

from baselines.bench import main, parse_args
from baselines.bench.crossplay import crossplay_table, folder_name, format_crossplay
from baselines.bench.stats import summarize

SHORT = ["--episodes", "2", "--max-cycles", "50", "--no-figures", "--workers", "1", "--quiet", "--policies", "ipf,pf"]


def _episodes(path) -> dict:
    res = json.loads(path.read_text())
    return {p: v["episodes"] for p, v in res["policies"].items()}


def test_crossplay_runs_each_target_policy_over_the_same_seeds(tmp_path):
    out = tmp_path / "cp"
    table = main([*SHORT, "--targets", "builtin,random", "--out", str(out)])
    assert (out / "crossplay.md").is_file() and json.loads((out / "crossplay.json").read_text()) == table
    assert table["targets"] == ["builtin", "random"] and table["pursuers"] == ["ipf", "pf"]
    assert table["reference"] == "builtin" and table["runs"]["random"]["folder"] == "targets-random"
    for p in ("ipf", "pf"):
        ref, other = table["cells"][p]["builtin"], table["cells"][p]["random"]
        assert ref["seeds"] == other["seeds"] == [0, 1] and "vs_reference" not in ref
        assert other["vs_reference"]["n_pairs"] == 2
        assert set(other) >= {"success_rate", "success_ci95", "hunting_time_s_all", "pinned_fraction"}
    md = (out / "crossplay.md").read_text()
    assert "| pursuers | builtin | random |" in md and md.count("\n| ") == 3
    # each column is the run a single --targets would give (the built-in one: no --targets at all)
    main([*SHORT, "--out", str(tmp_path / "plain")])
    main([*SHORT, "--targets", "random", "--out", str(tmp_path / "alone")])
    assert _episodes(out / "targets-builtin" / "results.json") == _episodes(tmp_path / "plain" / "results.json")
    assert _episodes(out / "targets-random" / "results.json") == _episodes(tmp_path / "alone" / "results.json")
    assert json.loads((out / "targets-random" / "results.json").read_text())["targets"] == "random"


def test_crossplay_resumes_each_run_and_refuses_a_fresh_one(tmp_path):
    out = tmp_path / "cp"
    first = main([*SHORT, "--targets", "builtin,random", "--out", str(out)])
    log = out / "targets-random" / "partial.jsonl"
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:-1]))  # an interrupted run: its last episode not logged
    again = main([*SHORT, "--targets", "builtin,random", "--out", str(out), "--resume"])
    assert again["cells"] == first["cells"]
    timing = {t: json.loads((out / folder_name(t) / "results.json").read_text())["timing"] for t in first["targets"]}
    assert timing["builtin"]["episodes_run"] == 0 and timing["random"]["episodes_run"] == 1
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    with pytest.raises(ValueError, match=r"targets-builtin already holds a run .*--resume"):
        main([*SHORT, "--targets", "builtin,random", "--out", str(out)])
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == before
    with pytest.raises(ValueError, match=r"targets-builtin/partial.jsonl was recorded by another run.*policies\.pf"):
        main([*SHORT[:-1], "ipf", "--targets", "builtin,random", "--out", str(out), "--resume"])


@pytest.mark.parametrize("targets, named", [
    ("builtin,nope", r"--targets: cannot build target policy 'nope'"),
    ("builtin,builtin", r"--targets has duplicate entries"),
    ("builtin,", r"--targets: empty entry"),
])
def test_bad_targets_list_is_refused_before_any_work(tmp_path, targets, named):
    with pytest.raises(ValueError, match=named):
        parse_args([*SHORT, "--targets", targets, "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()


def test_one_targets_entry_is_the_single_run():
    assert parse_args(["--targets", "builtin"]).targets is None
    assert parse_args(["--targets", "builtin"]).crossplay is None
    one = parse_args(["--targets", "random"])
    assert one.targets.label == "random" and one.crossplay is None
    assert [t and t.label for t in parse_args(["--targets", "random,builtin"]).crossplay] == ["random", None]


def _results(times_by_seed: dict[int, float], t_max: float = 100.0) -> dict:
    recs = [{"seed": s, "success": t < t_max, "path_length_m": 1.0, "hunting_time_s": t, "steps": 1,
             "collisions": 0, "captures": 1, "pinned_fraction": 0.25} for s, t in times_by_seed.items()]
    return {"scenario": "comparison", "capture_rule": "surround", "episodes": len(recs), "seed": 0,
            "policies": {"ipf": summarize(recs, t_max, ci=True)}, "identity": {}}


def test_crossplay_cell_tests_the_hunting_time_against_the_first_column(tmp_path):
    fast = _results({s: 10.0 + s for s in range(8)})
    slow = _results({s: 60.0 + 2 * s for s in range(8)})
    same = _results({s: 10.0 + s for s in range(8)})
    folders = {t: tmp_path / folder_name(t) for t in ("builtin", "slow", "same")}
    table = crossplay_table({"builtin": fast, "slow": slow, "same": same}, folders)
    v = table["cells"]["ipf"]["slow"]["vs_reference"]
    assert v["n_pairs"] == 8 and v["p"] < 0.05 and v["significant"] and v["mean_diff_s"] < 0
    assert table["cells"]["ipf"]["same"]["vs_reference"]["p"] is None
    assert table["cells"]["ipf"]["builtin"]["pinned_fraction"] == 0.25
    md = format_crossplay(table)
    assert "*" in md.splitlines()[-1] and "p=n/a" in md
    assert folder_name("ppo:models/x@ab12") == "targets-ppo_models_x@ab12"
