"""The benchmark (scripts/benchmark.py -> baselines.bench) and the episode figures."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import wilcoxon

import auv_hunt_env
import baselines
from baselines.bench import EPISODE_KEYS, atomic, batch_success, main, report, runner, summarize, wilcoxon_table
from baselines.bench.spec import PolicySpec, ZeroPolicy

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--scenario", "one_target", "--policies", "random,zero", "--max-cycles", "30", "--quiet"]


def _run(tmp: Path, *extra: str) -> dict:
    main([*TINY, "--out", str(tmp), *extra])
    return json.loads((tmp / "results.json").read_text())


def _strip(results: dict) -> dict:
    """The parts of results.json that must not depend on how the run was executed."""
    return {k: v for k, v in results.items() if k != "timing"}


def test_schema_pairing_and_files(tmp_path):
    res = _run(tmp_path, "--episodes", "2", "--workers", "1", "--seed", "5")
    assert {"scenario", "episodes", "seed", "policies"} <= set(res)
    assert (res["scenario"], res["episodes"], res["seed"]) == ("one_target", 2, 5)
    assert list(res["policies"]) == ["random", "zero"]
    for entry in res["policies"].values():
        assert set(entry) >= {"success_rate", "path_length_m", "hunting_time_s", "n_success", "episodes"}
        for key in ("path_length_m", "hunting_time_s"):  # successes: mean, std, bootstrap interval; all episodes
            assert set(entry[key]) == {"mean", "std", "ci95"} and set(entry["all_episodes"][key]) == {"mean", "std",
                                                                                                       "ci95"}
        assert [e["seed"] for e in entry["episodes"]] == [5, 6]  # paired: the same seeds for every policy
        for e in entry["episodes"]:
            assert tuple(e) == EPISODE_KEYS
            assert e["steps"] == 30 and e["hunting_time_s"] == pytest.approx(15.0)  # timeout at max_cycles
        assert entry["n_success"] == 0 and entry["success_rate"] == 0.0
        assert entry["path_length_m"] == {"mean": None, "std": None, "ci95": None}
        assert entry["all_episodes"]["hunting_time_s"]["mean"] == pytest.approx(15.0)  # every one at T_max
    assert all(e["path_length_m"] == 0.0 for e in res["policies"]["zero"]["episodes"])
    assert all(e["path_length_m"] > 0.0 for e in res["policies"]["random"]["episodes"])
    timing = res["timing"]["per_policy"]
    assert set(timing) == {"random", "zero"} and all(t["env_us_per_step"] > 0 for t in timing.values())
    for name in ("metrics.png", "success_per_batch.png", "trajectories.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (tmp_path / "table.md").read_text()
    assert "| random |" in table and "| zero |" in table
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]  # atomic writes left no temp files
    lines = atomic.read_jsonl(tmp_path / "partial.jsonl")
    assert "header" in lines[0] and len(lines) == 1 + 4


def test_pool_matches_in_process_and_is_deterministic(tmp_path):
    one = _run(tmp_path / "w1", "--episodes", "2", "--workers", "1", "--no-figures")
    two = _run(tmp_path / "w2", "--episodes", "2", "--workers", "2", "--no-figures")
    assert _strip(one) == _strip(two)
    assert two["timing"]["workers"] == 2


def test_batches_split_seeds(tmp_path):
    res = _run(tmp_path, "--episodes", "2", "--batches", "2", "--workers", "1", "--no-figures")
    assert res["episodes"] == 4
    assert [e["seed"] for e in res["policies"]["zero"]["episodes"]] == [0, 1, 2, 3]
    assert res["batches"]["count"] == 2 and res["batches"]["size"] == 2
    assert res["batches"]["success_rate"]["zero"] == [0.0, 0.0]


def test_resume_skips_finished_episodes(tmp_path, counting):
    _run(tmp_path, "--episodes", "2", "--workers", "1", "--no-figures")
    counting.clear()
    again = _run(tmp_path, "--episodes", "2", "--workers", "1", "--no-figures", "--resume")
    assert counting == []
    more = _run(tmp_path, "--episodes", "3", "--workers", "1", "--no-figures", "--resume")
    assert sorted(counting) == [("random", 2), ("zero", 2)]
    assert more["policies"]["zero"]["episodes"][:2] == again["policies"]["zero"]["episodes"]
    assert more["timing"]["episodes_resumed"] == 4 and more["timing"]["episodes_run"] == 2


def test_resume_with_figures_reuses_the_saved_figure_episode(tmp_path, monkeypatch):
    _run(tmp_path, "--episodes", "1", "--workers", "1")
    assert sorted(os.listdir(tmp_path / "traces")) == ["random.json", "zero.json"]
    (tmp_path / "trajectories.png").unlink()
    calls = []
    monkeypatch.setattr(runner, "run_job", lambda job: calls.append(job))
    _run(tmp_path, "--episodes", "1", "--workers", "1", "--resume")
    assert calls == [] and (tmp_path / "trajectories.png").stat().st_size > 0


def test_resume_ignores_torn_last_line(tmp_path):
    first = _run(tmp_path, "--episodes", "2", "--workers", "1", "--no-figures")
    path = tmp_path / "partial.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][: len(lines[-1]) // 2])  # killed mid-write
    again = _run(tmp_path, "--episodes", "2", "--workers", "1", "--no-figures", "--resume")
    assert _strip(again) == _strip(first)
    assert len(atomic.read_jsonl(path)) == 1 + 4


def test_killed_run_resumes_to_same_results(tmp_path):
    args = ["--scenario", "one_target", "--policies", "random", "--max-cycles", "300", "--episodes", "8",
            "--workers", "1", "--quiet", "--no-figures"]
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "benchmark.py"), *args, "--out", str(killed)],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while len(atomic.read_jsonl(killed / "partial.jsonl")) < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, "benchmark ended before it could be killed"
            time.sleep(0.05)
        assert proc.poll() is None, "benchmark finished before the kill"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    recorded = len(atomic.read_jsonl(killed / "partial.jsonl")) - 1
    assert 2 <= recorded < 8 and not (killed / "results.json").exists()
    resumed = main([*args, "--out", str(killed), "--resume"])
    assert resumed["timing"]["episodes_resumed"] == recorded
    full = main([*args, "--out", str(tmp_path / "full")])
    assert _strip(json.loads((killed / "results.json").read_text())) == _strip(
        json.loads((tmp_path / "full" / "results.json").read_text()))
    assert _strip(resumed) == _strip(full)


def test_resume_refuses_other_settings(tmp_path):
    _run(tmp_path, "--episodes", "1", "--workers", "1", "--no-figures")
    with pytest.raises(ValueError, match="--resume"):
        main([*TINY[:-3], "--max-cycles", "31", "--quiet", "--episodes", "1", "--workers", "1", "--no-figures",
              "--out", str(tmp_path), "--resume"])


@pytest.mark.parametrize("extra, option", [
    (["--policies", "nosuchpolicy"], "--policies"),
    (["--policies", "random,random"], "--policies"),
    (["--policies", ","], "--policies"),
    (["--scenario", "nosuch"], "--scenario"),
    (["--episodes", "0"], "--episodes"),
    (["--batches", "0"], "--batches"),
    (["--workers", "0"], "--workers"),
    (["--seed", "-1"], "--seed"),
    (["--max-cycles", "0"], "--max-cycles"),
    (["--set", "no_such_field=3"], "no_such_field"),
    (["--set", "capture_radius"], "--set"),
    (["--address", "auto"], "--address needs --backend ray"),
])
def test_bad_arguments_raise_before_work(tmp_path, extra, option):
    out = tmp_path / "never"
    with pytest.raises(ValueError, match=option):
        main([*TINY, "--episodes", "1", "--out", str(out), *extra])
    assert not out.exists()


def test_ray_backend_without_ray_names_the_install(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a))
    out = tmp_path / "never"
    with pytest.raises(ValueError, match=r'--backend ray needs Ray.*pip install "auv-hunt-env\[ray\]"'):
        main([*TINY, "--episodes", "1", "--out", str(out), "--backend", "ray"])
    assert not out.exists()
    with pytest.raises(ValueError, match="--backend must be one of"):
        runner.get_backend("nosuch")


def _rec(seed, success, path, t):
    return {"seed": seed, "success": success, "path_length_m": path, "hunting_time_s": t, "steps": int(t * 2),
            "collisions": 0, "captures": int(success), "pinned_fraction": 0.0, "act_us": 1.0, "env_us": 2.0}


def test_summary_statistics_exact():
    recs = [_rec(2, True, 30.0, 300.0), _rec(0, True, 10.0, 100.0), _rec(1, True, 20.0, 200.0),
            _rec(3, False, 99.0, 2000.0)]
    s = summarize(recs)
    assert s["success_rate"] == 0.75 and s["n_success"] == 3
    assert s["path_length_m"] == {"mean": 20.0, "std": 10.0}  # sample std (ddof=1)
    assert s["hunting_time_s"] == {"mean": 200.0, "std": 100.0}
    assert [e["seed"] for e in s["episodes"]] == [0, 1, 2, 3]
    assert summarize([_rec(0, True, 5.0, 7.0)])["path_length_m"] == {"mean": 5.0, "std": 0.0}


def test_wilcoxon_pairs_only_common_successes():
    ipf = [_rec(s, s != 5, 100.0 + s, 500.0 + 3 * s) for s in range(8)]
    pf = [_rec(s, s != 6, 120.0 + 2 * s, 600.0 + s) for s in range(8)]
    w = wilcoxon_table({"ipf": ipf, "pf": pf}, "ipf")
    assert w["reference"] == "ipf"
    both = [s for s in range(8) if s not in (5, 6)]
    entry = w["vs"]["pf"]
    assert entry["n_pairs"] == len(both)
    d_path = [(100.0 + s) - (120.0 + 2 * s) for s in both]
    d_time = [(500.0 + 3 * s) - (600.0 + s) for s in both]
    assert entry["path_length_m"]["p"] == pytest.approx(wilcoxon(d_path).pvalue)
    assert entry["hunting_time_s"]["p"] == pytest.approx(wilcoxon(d_time).pvalue)
    assert entry["path_length_m"]["median_diff"] == pytest.approx(float(np.median(d_path)))
    same = wilcoxon_table({"ipf": ipf, "copy": ipf}, "ipf")["vs"]["copy"]
    assert same["path_length_m"]["p"] is None  # all differences zero: no test


def test_batch_success_exact():
    recs = [_rec(10 + k, k in (0, 1, 3), 1.0, 1.0) for k in range(6)]
    assert batch_success(recs, seed=10, episodes=3, batches=2) == pytest.approx([2 / 3, 1 / 3])


def test_table_has_paper_numbers_and_ratios():
    recs = {"ipf": [_rec(s, True, 850.0 + s, 680.0 + s) for s in range(3)],
            "pf": [_rec(s, True, 1000.0 + s, 800.0 + s) for s in range(3)]}
    pol = {k: summarize(v) for k, v in recs.items()}
    results = {"scenario": "comparison", "episodes": 3, "seed": 0, "policies": pol,
               "wilcoxon": wilcoxon_table(recs, "ipf"), "ratios": report.ratios(pol)}
    table = report.format_table(results)
    assert "845.3 ± 52.1" in table and "807.6 ± 57.3" in table
    assert results["ratios"]["path_length_m"] == pytest.approx(851.0 / 1001.0)
    assert f"{851.0 / 1001.0:.3f} | {845.3 / 992.7:.3f}" in table
    other = report.format_table({**results, "scenario": "pso_comparison"})
    assert "845.3" not in other and "80-100% per batch" not in other  # Table 1 belongs to `comparison` only
    assert "mostly 100% per batch" in other


def test_table_names_the_capture_rule_and_shows_pinned_fraction_with_learned_targets():
    recs = {"ipf": [_rec(s, True, 850.0, 680.0) | {"pinned_fraction": 0.25 * s} for s in range(3)]}
    pol = {k: summarize(v) for k, v in recs.items()}
    assert pol["ipf"]["pinned_fraction"] == pytest.approx(0.25)
    assert [e["pinned_fraction"] for e in pol["ipf"]["episodes"]] == [0.0, 0.25, 0.5]
    results = {"scenario": "comparison", "capture_rule": "surround", "episodes": 3, "seed": 0, "policies": pol,
               "wilcoxon": wilcoxon_table(recs, "ipf")}
    builtin = report.format_table({**results, "targets": "built-in"})
    assert "capture rule `surround`" in builtin and "pinned" not in builtin
    learned = report.format_table({**results, "targets": "ppo:m@12345678"})
    header, rule, row = learned.splitlines()[2:5]
    assert "| pinned fraction |" in header and "| 0.250 |" in row
    assert header.count("|") == rule.count("|") == row.count("|")


def test_atomic_write_replaces_whole_file(tmp_path):
    p = tmp_path / "sub" / "x.json"
    atomic.write_json(p, {"a": 1})
    atomic.write_json(p, {"b": 2})
    assert json.loads(p.read_text()) == {"b": 2}
    assert os.listdir(p.parent) == ["x.json"]
    with pytest.raises(ValueError):
        atomic.write_json(p, {"nan": float("nan")})  # NaN is not JSON: refused, old file intact
    assert json.loads(p.read_text()) == {"b": 2} and os.listdir(p.parent) == ["x.json"]


def test_render_episode_stages_and_gif(tmp_path):
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import render_episode
    finally:
        sys.path.pop(0)
    png, gif = tmp_path / "ep.png", tmp_path / "ep.gif"
    ep = render_episode.main(["--scenario", "breakdown", "--policy", "random", "--seed", "1", "--max-cycles", "100",
                              "--out", str(png), "--gif", str(gif), "--every", "25", "--size", "96"])
    # initial, R3 breaks down (30 s), R6 breaks down (40 s), final
    assert [c for c, _ in ep["stages"]] == ["initial state", "R3 breaks down", "R6 breaks down",
                                            "final trajectories (not caught)"]
    assert [s["time"] for _, s in ep["stages"]] == pytest.approx([0.0, 30.0, 40.0, 50.0])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == len(ep["frames"]) == 5 and max(im.size) <= 96
    with pytest.raises(ValueError, match="--scenario"):
        render_episode.main(["--scenario", "nosuch", "--out", str(png)])


def test_figure_titles_upper_case_only_the_policy_name():
    from baselines.bench.render import shown_label
    from baselines.bench.spec import PolicySpec

    assert shown_label(PolicySpec("ipf", label="ipf[sonar_memory=False]")) == "IPF[sonar_memory=False]"
    assert shown_label(PolicySpec("ppo", label="ppo:ppo_pursuers_comparison@1a2b3c4d")) == \
        "PPO:ppo_pursuers_comparison@1a2b3c4d"


def test_episodes_are_paired_same_layout_and_starts():
    runner.init_worker("comparison", {"max_cycles": 3})
    a = runner.run_job((PolicySpec("random", None, "random"), 7, True))
    b = runner.run_job((PolicySpec("zero", None, "zero"), 7, True))
    c = runner.run_job((PolicySpec("zero", None, "zero"), 8, True))
    sa, sb, sc = a["snapshot"], b["snapshot"], c["snapshot"]
    np.testing.assert_array_equal(sa["trails"][0], sb["trails"][0])  # same starts for both policies
    np.testing.assert_array_equal(sa["circles"], sb["circles"])
    assert len(sa["polygons"]) == len(sb["polygons"])
    assert all(np.array_equal(p, q) for p, q in zip(sa["polygons"], sb["polygons"], strict=True))
    assert not np.array_equal(sa["trails"][0], sc["trails"][0])  # another seed, another deployment
    assert a["record"]["seed"] == 7 and a["record"]["steps"] == 3


@pytest.mark.parametrize("scenario, name", [("breakdown", "ipf"), ("one_target", "pso")])
def test_worker_episode_is_baselines_run_episode(scenario, name):
    """The benchmark's worker and `baselines.run_episode` play the same episode (one loop: `baselines.rollout`)."""
    over = {"max_cycles": 120}
    runner.init_worker(scenario, over)
    rec = runner.run_job((PolicySpec(name, None, name), 3, False))["record"]
    env = auv_hunt_env.parallel_env(scenario, **over)
    st = baselines.run_episode(env, baselines.make(name, config=env.config), seed=3)
    assert rec["policy"] == name and rec["seed"] == 3
    assert {k: rec[k] for k in ("success", "hunting_time_s", "steps", "collisions", "captures", "breakdowns",
                                "coverage")} == {k: st[k] for k in ("success", "hunting_time_s", "steps",
                                                                    "collisions", "captures", "breakdowns",
                                                                    "coverage")}
    assert rec["path_length_m"] == st["total_path_length_m"]
    assert rec["act_us"] > 0 and rec["env_us"] > 0


def test_rollout_drops_agents_that_broke_down():
    """Policies never see an AUV again after it broke down (the old benchmark loops trimmed the same way)."""
    seen = []

    class Spy(ZeroPolicy):
        def act(self, observations):
            seen.append(sorted(observations))
            return super().act(observations)

    env = auv_hunt_env.parallel_env("breakdown", max_cycles=70)  # R3 breaks down at 30 s = step 60
    ro = baselines.rollout(env, Spy(), seed=0)
    assert ro.steps == len(seen) == 70 and ro.stats["breakdowns"] == 1
    assert "auv_2" in seen[60 - 1] and seen[60] == seen[-1] == [f"auv_{i}" for i in (0, 1, 3, 4, 5)]
