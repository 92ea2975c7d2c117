"""The benchmark's parameterised `--policies`, the ablation, the all-episode statistics and the calibration."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from scipy.stats import bootstrap, wilcoxon

import auv_hunt_env
import baselines
from baselines.bench import ablation, main, report, summarize, wilcoxon_table
from baselines.bench.spec import PolicySpec, make_policy, parse_policies, policy_label
from baselines.bench.stats import bootstrap_ci

TINY = ["--scenario", "one_target", "--max-cycles", "20", "--episodes", "2", "--workers", "1", "--quiet",
        "--no-figures"]


# --policies NAME[key=value;...] -------------------------------------------------------------------

def test_parse_policies_with_params_and_labels():
    specs = parse_policies("ipf[w_dispersion=0; ring_staging=false],pf, pso[particles=5],ppo:models/x.zip")
    assert [s.label for s in specs] == ["ipf[ring_staging=False;w_dispersion=0]", "pf", "pso[particles=5]",
                                        "ppo:models/x.zip"]  # no such file: no hash in the label
    assert specs[0].params == (("ring_staging", False), ("w_dispersion", 0)) and specs[0].path is None
    assert specs[3] == PolicySpec("ppo", "models/x.zip", "ppo:models/x.zip")
    same = parse_policies("ipf[w_dispersion=0;ring_staging=False]")[0]
    assert same.label == specs[0].label  # a function of name + sorted params
    assert policy_label("ipf", {"b": "x", "a": (1, 2)}) == "ipf[a=(1, 2);b=x]"
    assert parse_policies("ppo[deterministic=True]:m.zip")[0].label == "ppo[deterministic=True]:m.zip"
    pol = make_policy(specs[0], auv_hunt_env.make_scenario("comparison"))
    assert pol.params.w_dispersion == 0 and pol.params.ring_staging is False


@pytest.mark.parametrize("text", ["ipf[w_dispersion=0", "ipf[w_dispersion]", "ipf[=1]", "ipf[a=1;a=2]",
                                  "ipf]x", "ipf[a=1]junk", "[a=1]", "ipf[a=[1]]"])
def test_malformed_policy_entries_raise(text):
    with pytest.raises(ValueError, match="--policies"):
        parse_policies(text)


@pytest.mark.parametrize("entry, field", [("ipf[bogus=1]", "bogus"), ("ipf[w_dispersion=abc]", "w_dispersion"),
                                          ("ipf[w_district=-1]", "w_district"), ("pf[w_homodromous=1]",
                                                                                  "w_homodromous"),
                                          ("pso[ring_staging=2]", "ring_staging")])
def test_bad_params_raise_before_any_episode(tmp_path, entry, field):
    out = tmp_path / "never"
    with pytest.raises(ValueError, match=rf"--policies: cannot build policy '{re.escape(entry)}'.*{field}"):
        main([*TINY, "--policies", f"pf,{entry}", "--out", str(out)])
    assert not out.exists()


def test_labels_keep_params_and_params_reach_the_policy(tmp_path):
    main([*TINY, "--policies", "ipf,ipf[w_district=0;w_dispersion=0]", "--out", str(tmp_path)])
    res = json.loads((tmp_path / "results.json").read_text())
    assert list(res["policies"]) == ["ipf", "ipf[w_dispersion=0;w_district=0]"]
    logged = {json.loads(line).get("policy") for line in (tmp_path / "partial.jsonl").read_text().splitlines()[1:]}
    assert logged == set(res["policies"])
    m = res["policies"]["ipf[w_dispersion=0;w_district=0]"]["metrics"]
    assert m["push_dispersion"] == 0.0 and m["push_district"] == 0.0 and m["explore_steps"] > 0
    assert res["policies"]["ipf"]["metrics"]["push_district"] > 0.0


# the ablation -----------------------------------------------------------------------------------------

def test_ablation_spec():
    specs = parse_policies(ablation.POLICIES)
    labels = [s.label for s in specs]
    assert labels[0] == "ipf" and "pf" in labels and len(set(labels)) == len(labels)
    for d in ("w_dispersion", "w_homodromous", "w_district"):
        assert f"ipf[{d}=0]" in labels
    for rule in ablation.RULES:
        assert f"ipf[{rule}=False]" in labels
    cfg = auv_hunt_env.make_scenario("comparison")
    for s in specs:  # every variant builds, and its switches are fields of its params
        pol = make_policy(s, cfg)
        for k, v in s.params:
            assert getattr(pol.params, k) == v
    every = [s for s in specs if len(s.params) == len(ablation.RULES)]
    assert [s.name for s in every] == ["ipf", "pf"]
    # every rule of the ring and field params has a switch in the ablation (the current-aware IPF and the
    # sighting filter are extensions beyond the paper's setting, compared in the current and noise sweeps)
    params = baselines.make("ipf", cfg).params
    bools = [f for f in params.__dataclass_fields__ if isinstance(getattr(params, f), bool)]
    extensions = {"current_compensation", "current_search", "compensate_explorers", "search_drift", "search_pull",
                  "sighting_filter"}
    assert sorted(set(bools) - extensions) == sorted(ablation.RULES)


def test_ablation_run_writes_table_and_figure(tmp_path):
    with pytest.raises(ValueError, match="--ablation"):
        main(["--ablation", "--policies", "ipf", "--out", str(tmp_path / "x"), "--quiet"])
    res = main(["--ablation", "--max-cycles", "8", "--episodes", "2", "--workers", "1", "--quiet",
                "--out", str(tmp_path)])
    rows = res["ablation"]
    assert [r["label"] for r in rows] == [s.label for s in parse_policies(ablation.POLICIES)]
    assert rows[0]["time_diff_vs_ipf_s"] is None and rows[1]["time_diff_vs_ipf_s"] == 0.0  # all time out
    assert rows[0]["hunting_time_s_all"]["mean"] == pytest.approx(4.0)  # failures count at T_max = 8 x 0.5 s
    text = (tmp_path / "ablation.md").read_text()
    assert "| `ipf[w_dispersion=0]` | dispersion degree |" in text and "all rules off" in text
    assert (tmp_path / "ablation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "results.json").read_text())["ablation"] == rows


# statistics over all episodes ---------------------------------------------------------------------------

def _rec(seed, success, path, t):
    return {"seed": seed, "success": success, "path_length_m": path, "hunting_time_s": t, "steps": 10,
            "collisions": 0, "captures": int(success), "pinned_fraction": 0.0}


def test_bootstrap_ci_on_known_data():
    x = np.random.default_rng(3).normal(10.0, 2.0, 200)
    ci = bootstrap_ci(x)
    want = bootstrap((x,), np.mean, n_resamples=9999, method="BCa", rng=np.random.default_rng(0)).confidence_interval
    assert ci == pytest.approx([want.low, want.high])
    assert ci[0] < x.mean() < ci[1] and ci[1] - ci[0] == pytest.approx(2 * 1.96 * 2.0 / np.sqrt(200), rel=0.15)
    assert bootstrap_ci(x) == ci  # seeded
    assert bootstrap_ci(np.full(5, 7.0)) == [7.0, 7.0] and bootstrap_ci(np.array([1.0])) is None


def test_all_episode_means_count_failures_at_t_max():
    recs = [_rec(0, True, 100.0, 300.0), _rec(1, False, 50.0, 40.0), _rec(2, True, 200.0, 500.0),
            _rec(3, False, 400.0, 2000.0)]
    s = summarize(recs, t_max=2000.0, ci=True)
    assert s["hunting_time_s"]["mean"] == 400.0  # successes only, as before
    a = s["all_episodes"]
    assert a["hunting_time_s"]["mean"] == (300.0 + 2000.0 + 500.0 + 2000.0) / 4  # the collision counts at T_max
    assert a["path_length_m"]["mean"] == 750.0 / 4  # path at the episode's end
    assert a["n"] == 4 and a["t_max_s"] == 2000.0
    lo, hi = a["hunting_time_s"]["ci95"]
    assert lo < a["hunting_time_s"]["mean"] < hi and s["success_ci95"][0] <= 0.5 <= s["success_ci95"][1]
    other = [_rec(0, True, 90.0, 250.0), _rec(1, True, 60.0, 700.0), _rec(2, True, 150.0, 450.0),
             _rec(3, True, 300.0, 900.0)]
    w = wilcoxon_table({"a": recs, "b": other}, "a", t_max=2000.0, all_episodes=True)["vs"]["b"]
    assert w["n_pairs"] == 2 and w["all_episodes"]["n_pairs"] == 4
    d = [300.0 - 250.0, 2000.0 - 700.0, 500.0 - 450.0, 2000.0 - 900.0]
    assert w["all_episodes"]["hunting_time_s"]["p"] == pytest.approx(wilcoxon(d).pvalue)
    assert w["all_episodes"]["hunting_time_s"]["mean_diff"] == pytest.approx(np.mean(d))


def test_table_reports_both_means_and_ratios():
    recs = {"ipf": [_rec(s, s != 2, 850.0 + s, 680.0 + s) for s in range(4)],
            "pf": [_rec(s, True, 1000.0 + s, 800.0 + s) for s in range(4)]}
    pol = {k: summarize(v, 2000.0, ci=True) for k, v in recs.items()}
    results = {"scenario": "comparison", "episodes": 4, "seed": 0, "policies": pol,
               "wilcoxon": wilcoxon_table(recs, "ipf", 2000.0, True), "ratios": report.ratios(pol),
               "ratios_all_episodes": report.ratios(pol, all_episodes=True)}
    all_ipf = (680.0 + 681.0 + 2000.0 + 683.0) / 4
    assert results["ratios_all_episodes"]["hunting_time_s"] == pytest.approx(all_ipf / 801.5)
    table = report.format_table(results)
    assert "T_max = 2000 s" in table and f"| {all_ipf:.1f} [" in table
    assert f"| IPF/PF hunting time, all episodes | {all_ipf / 801.5:.3f} | 0.844 |" in table
    assert f"| IPF/PF path length, successful episodes | {(851.0 + 850.0 + 853.0) / 3 / 1001.5:.3f} | 0.852 |" in table


# calibration --------------------------------------------------------------------------------------------

def test_calibration_is_resumable_and_never_uses_reported_seeds(tmp_path):
    pytest.importorskip("optuna")
    from baselines.bench import calibrate

    with pytest.raises(ValueError, match="--seed must be >= 100000"):
        calibrate.main(["--seed", "1000", "--out", str(tmp_path / "x"), "--quiet"])
    base = ["--recheck", "1", "--recheck-episodes", "1", "--workers", "1", "--quiet", "--out", str(tmp_path)]
    first = calibrate.main(["--trials", "2", "--episodes", "1", *base])
    assert first["trials_done"] == 2 and first["seeds"] == [100000, 100000]
    assert first["recheck"]["seeds"] == [100001, 100001] and "pf" in first["recheck"]
    again = calibrate.main(["--trials", "3", "--episodes", "1", *base])  # resumes: one more trial only
    assert again["trials_done"] == 3
    rows = json.loads((tmp_path / "calibration.json").read_text())["trials"]
    assert [r["trial"] for r in rows] == [0, 1, 2] and rows[0]["w_dispersion"] == calibrate.SPACE["w_dispersion"][0]
    assert (tmp_path / "trials.csv").read_text().count("\n") == 4
    assert set(again["chosen"]) == set(calibrate.SPACE)
    with pytest.raises(ValueError, match="study.journal was run with"):
        calibrate.main(["--trials", "3", "--episodes", "2", *base])


def test_calibration_runs_on_a_named_backend(tmp_path):
    pytest.importorskip("optuna")
    from baselines.bench import calibrate

    with pytest.raises(ValueError, match="--address is for --backend ray"):
        calibrate.main(["--address", "127.0.0.1:6379", "--out", str(tmp_path / "x"), "--quiet"])
    res = calibrate.main(["--trials", "1", "--episodes", "1", "--recheck", "1", "--recheck-episodes", "1",
                          "--workers", "1", "--backend", "local", "--quiet", "--out", str(tmp_path)])
    assert res["trials_done"] == 1


def test_calibration_trials_play_their_own_weights():
    """Each trial's weights reach the policy: strong degrees push more than the defaults on the same seed
    (the spec once carried them in its `sha256` field, so every trial played the default IPF)."""
    from baselines.bench.calibrate import evaluate

    strong = {"w_dispersion": 0.9, "w_homodromous": 2.5, "w_district": 8.0, "dispersion_window": 30}
    default, pushed = (evaluate("ipf", p, [100000], 1) for p in ({}, strong))
    assert pushed["push_dispersion"] > 10 * default["push_dispersion"]
    assert pushed != default
