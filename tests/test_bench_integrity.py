"""Results that cannot lie: run identity, one writer per --out, overwrite guard, a self-checking resume log."""

from __future__ import annotations

import errno
import fcntl
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from baselines import identity
from baselines.bench import atomic, log, main, runner

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--scenario", "one_target", "--policies", "random,zero", "--max-cycles", "20", "--quiet", "--workers", "1",
        "--no-figures"]


def _run(out: Path, *extra: str) -> dict:
    main([*TINY, "--out", str(out), *extra])
    return json.loads((out / "results.json").read_text())


def _lines(out: Path) -> list[str]:
    return (out / "partial.jsonl").read_text().splitlines(keepends=True)


# 1. run identity -------------------------------------------------------------------------------------


def test_results_carry_the_run_identity(tmp_path):
    res = _run(tmp_path, "--episodes", "1")
    ident = res["identity"]
    assert ident["scenario"] == "one_target" and ident["config"]["max_cycles"] == 20
    assert ident["code_sha256"] == identity.code_sha256() and len(ident["code_sha256"]) == 64
    assert ident["version"] == identity.project_version()
    assert set(ident["policies"]) == {"random", "zero"}
    head = json.loads(_lines(tmp_path)[0])["header"]
    assert head == ident


def test_resume_refuses_other_code_naming_it(tmp_path, monkeypatch, counting):
    _run(tmp_path, "--episodes", "1")
    counting.clear()
    monkeypatch.setattr(identity, "code_sha256", lambda: "0" * 64)
    with pytest.raises(ValueError, match="code_sha256") as e:
        _run(tmp_path, "--episodes", "1", "--resume")
    assert "--resume" in str(e.value) and counting == []


def test_resume_refuses_another_config_naming_every_field(tmp_path):
    _run(tmp_path, "--episodes", "1")
    with pytest.raises(ValueError) as e:
        _run(tmp_path, "--episodes", "1", "--resume", "--set", "capture_radius=6.0", "--set", "n_rays=8")
    assert "config.capture_radius: 5.0 -> 6.0" in str(e.value) and "config.n_rays: 16 -> 8" in str(e.value)


def test_resume_refuses_other_policies(tmp_path):
    _run(tmp_path, "--episodes", "1")
    with pytest.raises(ValueError, match="policies"):
        main([*TINY, "--policies", "random", "--out", str(tmp_path), "--resume", "--episodes", "1"])


# 2-3. one writer per folder; no silent truncation ------------------------------------------------------


def test_second_writer_stops_at_once(tmp_path, counting):
    tmp_path.mkdir(exist_ok=True)
    with open(tmp_path / ".lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        for extra in ((), ("--resume",)):
            with pytest.raises(ValueError, match="another benchmark run"):
                _run(tmp_path, "--episodes", "1", *extra)
    assert counting == [] and not (tmp_path / "partial.jsonl").exists()
    _run(tmp_path, "--episodes", "1")  # released: runs


def test_concurrent_process_is_refused(tmp_path):
    """A real second process on the same --out while the first runs."""
    args = [sys.executable, str(ROOT / "scripts" / "benchmark.py"), "--scenario", "one_target", "--policies",
            "random", "--max-cycles", "2000", "--episodes", "4", "--workers", "1", "--quiet", "--no-figures",
            "--out", str(tmp_path)]
    first = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        import time

        deadline = time.monotonic() + 120
        while not (tmp_path / "partial.jsonl").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        second = subprocess.run([*args, "--resume"], cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert second.returncode != 0 and "another benchmark run" in second.stderr
        assert len(second.stderr.strip().splitlines()) == 1
    finally:
        first.kill()
        first.wait()


def test_fresh_run_on_results_needs_overwrite(tmp_path, counting):
    first = _run(tmp_path, "--episodes", "1")
    before = (tmp_path / "partial.jsonl").read_bytes()
    with pytest.raises(ValueError, match="--overwrite"):
        _run(tmp_path, "--episodes", "1")
    assert (tmp_path / "partial.jsonl").read_bytes() == before and len(counting) == 2
    again = _run(tmp_path, "--episodes", "1", "--overwrite")
    assert again["timing"]["episodes_run"] == 2 and again["policies"] == first["policies"]
    with pytest.raises(ValueError, match="--overwrite"):
        _run(tmp_path, "--episodes", "1", "--overwrite", "--resume")


# 4. a log that survives tearing -------------------------------------------------------------------------


@pytest.mark.parametrize("content", ["", '{"header": {"scen'])
def test_empty_or_torn_header_is_repaired(tmp_path, content, counting):
    tmp_path.mkdir(exist_ok=True)
    (tmp_path / "partial.jsonl").write_text(content)
    one = _run(tmp_path, "--episodes", "1", "--resume")
    assert one["timing"]["episodes_run"] == 2
    assert "header" in json.loads(_lines(tmp_path)[0])
    two = _run(tmp_path, "--episodes", "2", "--resume")  # resumes again
    assert two["timing"]["episodes_resumed"] == 2 and two["timing"]["episodes_run"] == 2


def test_log_without_episodes_is_not_results(tmp_path):
    tmp_path.mkdir(exist_ok=True)
    (tmp_path / "partial.jsonl").write_text("")
    assert _run(tmp_path, "--episodes", "1")["timing"]["episodes_run"] == 2  # nothing to wipe: no --overwrite


def _edit(out: Path, k: int, fn) -> None:
    """Replace line k of the log by fn(record dict) re-sealed with a valid checksum (a well-formed lie)."""
    lines = _lines(out)
    rec = json.loads(lines[k])
    rec.pop("crc")
    lines[k] = log.seal(fn(rec)) + "\n"
    (out / "partial.jsonl").write_text("".join(lines))


@pytest.mark.parametrize("fn, message", [
    (lambda r: {k: v for k, v in r.items() if k != "success"}, "line 2: missing key 'success'"),
    (lambda r: r | {"path_length_m": float("nan")}, "line 2: path_length_m"),
    (lambda r: r | {"steps": "many"}, "line 2: steps"),
    (lambda r: r | {"policy": "ipf"}, "line 2: policy 'ipf' is not one of this run"),
    (lambda r: r | {"seed": -3}, "line 2: seed"),
    (lambda r: r | {"run": "0123456789abcdef"}, "line 2: recorded by another run"),
])
def test_bad_record_named_before_any_episode(tmp_path, counting, fn, message):
    _run(tmp_path, "--episodes", "1")
    counting.clear()
    if "nan" in repr(fn(dict(path_length_m=0.0))):
        lines = _lines(tmp_path)  # a NaN cannot be sealed: write the raw json a tool would
        rec = json.loads(lines[1])
        rec["path_length_m"] = float("nan")
        lines[1] = json.dumps(rec) + "\n"
        (tmp_path / "partial.jsonl").write_text("".join(lines))
    else:
        _edit(tmp_path, 1, fn)
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        _run(tmp_path, "--episodes", "2", "--resume")
    assert counting == []


def test_duplicate_record_is_refused(tmp_path):
    _run(tmp_path, "--episodes", "1")
    lines = _lines(tmp_path)
    (tmp_path / "partial.jsonl").write_text("".join([*lines, lines[1]]))
    with pytest.raises(ValueError, match="line 4 repeats .* of line 2"):
        _run(tmp_path, "--episodes", "1", "--resume")


def test_edited_line_fails_its_checksum(tmp_path):
    _run(tmp_path, "--episodes", "1")
    lines = _lines(tmp_path)
    lines[1] = lines[1].replace('"success": false', '"success": true')
    (tmp_path / "partial.jsonl").write_text("".join(lines))
    with pytest.raises(ValueError, match="line 2: checksum"):
        _run(tmp_path, "--episodes", "1", "--resume")


def test_torn_last_record_dropped_and_rerun(tmp_path, counting):
    _run(tmp_path, "--episodes", "2")
    lines = _lines(tmp_path)
    (tmp_path / "partial.jsonl").write_text("".join(lines[:-1]) + lines[-1][:25])
    counting.clear()
    res = _run(tmp_path, "--episodes", "2", "--resume")
    assert len(counting) == 1 and res["timing"]["episodes_resumed"] == 3
    assert len(_lines(tmp_path)) == 5 and all(ln.endswith("\n") for ln in _lines(tmp_path))


def test_non_finite_episode_is_refused_when_written(tmp_path, monkeypatch):
    real = runner.episode_record
    monkeypatch.setattr(runner, "episode_record", lambda *a: real(*a) | {"coverage": float("inf")})
    with pytest.raises(ValueError, match="coverage"):
        _run(tmp_path, "--episodes", "1")


# 8. unwritable outputs ---------------------------------------------------------------------------------------


def test_unwritable_out_is_one_line_before_work(tmp_path, counting):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match=f"--out {blocker / 'sub'}: cannot write") as e:
        _run(blocker / "sub", "--episodes", "1")
    assert "\n" not in str(e.value) and counting == []


def test_full_disk_mid_run_names_the_file(tmp_path, monkeypatch):
    real = atomic.append_line
    n = []

    def full(f, obj):
        n.append(1)
        if len(n) > 2:
            raise OSError(errno.ENOSPC, "No space left on device", f.name)
        real(f, obj)

    monkeypatch.setattr(atomic, "append_line", full)
    with pytest.raises(ValueError, match="partial.jsonl: No space left on device.*--resume"):
        _run(tmp_path, "--episodes", "2")
    monkeypatch.setattr(atomic, "append_line", real)
    assert _run(tmp_path, "--episodes", "2", "--resume")["timing"]["episodes_resumed"] == 1


def test_saved_traces_are_json_keyed_by_identity(tmp_path):
    main([*TINY[:-1], "--episodes", "1", "--out", str(tmp_path)])
    files = sorted(p.name for p in (tmp_path / "traces").iterdir())
    assert files == ["random.json", "zero.json"]
    shutil.rmtree(tmp_path / "traces")
