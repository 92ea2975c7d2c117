"""scripts/sweep.py: one config field over a grid, paired seeds, resumable log, json + png."""

import json

import pytest

from baselines.bench import sweep


def test_wilson_interval_brackets_the_rate():
    lo, hi = sweep.wilson(8, 10)
    assert 0.0 < lo < 0.8 < hi < 1.0
    assert sweep.wilson(0, 10)[0] == 0.0 and sweep.wilson(10, 10)[1] == pytest.approx(1.0)


def test_tiny_sweep_writes_its_outputs_and_resumes_without_rerunning(tmp_path):
    argv = ["--sweep", "comm_range", "--scenario", "one_target", "--episodes", "1", "--workers", "1",
            "--max-cycles", "10", "--out", str(tmp_path), "--quiet"]
    first = sweep.main(argv)["comm_range"]
    n_points = len(sweep.SWEEPS["comm_range"].values)
    assert first["episodes_run"] == n_points
    lines = (tmp_path / "comm_range.jsonl").read_text().splitlines()
    assert len(lines) == 1 + n_points  # header + one record per point
    saved = json.loads((tmp_path / "comm_range.json").read_text())
    assert set(saved["points"]["ipf"]) == set(first["points"]["ipf"])
    assert (tmp_path / "comm_range.png").stat().st_size > 0
    again = sweep.main([*argv, "--resume"])["comm_range"]
    assert again["episodes_run"] == 0
    assert again["points"] == first["points"]


def test_unknown_sweep_is_refused(tmp_path):
    with pytest.raises(ValueError, match="--sweep"):
        sweep.main(["--sweep", "nope", "--out", str(tmp_path), "--quiet"])


def test_resume_refuses_a_log_of_other_code(tmp_path):
    argv = ["--sweep", "detection_prob", "--scenario", "one_target", "--episodes", "1", "--workers", "1",
            "--max-cycles", "4", "--out", str(tmp_path), "--quiet"]
    first = sweep.main(argv)["detection_prob"]
    assert first["code_sha256"] and first["version"] and first["episodes_s"] > 0
    log = tmp_path / "detection_prob.jsonl"
    lines = log.read_text().splitlines()
    head = json.loads(lines[0])
    head["header"]["code_sha256"] = "0" * 64
    log.write_text("\n".join([json.dumps(head), *lines[1:]]) + "\n")
    with pytest.raises(ValueError, match="--resume"):
        sweep.main([*argv, "--resume"])


def test_policies_with_parameters_are_swept(tmp_path, monkeypatch):
    noise = sweep.Sweep("position_noise", (0.0, 3.0), ("ipf", "ipf[sighting_filter=False]"))
    monkeypatch.setitem(sweep.SWEEPS, "noise_tiny", noise)
    out = sweep.main(["--sweep", "noise_tiny", "--scenario", "one_target", "--episodes", "1", "--workers", "1",
                      "--max-cycles", "6", "--out", str(tmp_path), "--quiet"])["noise_tiny"]
    assert set(out["points"]) == {"ipf", "ipf[sighting_filter=False]"}
    assert all(q["episodes"] == 1 for p in out["points"].values() for q in p.values())
