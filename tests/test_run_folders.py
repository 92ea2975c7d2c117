"""Run folders a hostile or careless user cannot turn: no link inside --out followed, no other run's results
replaced, no header taken for torn, no file of a replaced run left, no second writer interleaving (issue 24)."""

from __future__ import annotations

import errno
import fcntl
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from baselines.bench import atomic, log, main, runner

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--scenario", "one_target", "--policies", "random,zero", "--max-cycles", "20", "--quiet", "--workers", "1",
        "--no-figures", "--episodes", "1"]


def _run(out: Path, *extra: str) -> dict:
    main([*TINY, "--out", str(out), *extra])
    return json.loads((out / "results.json").read_text())


# 4. symbolic links inside --out ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", [".lock", "partial.jsonl", "results.json"])
@pytest.mark.parametrize("resume", [False, True])
def test_a_linked_file_inside_out_is_refused_and_left_alone(tmp_path, counting, name, resume):
    outside = tmp_path / "outside.txt"
    outside.write_text("precious\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / name).symlink_to(outside)
    with pytest.raises(ValueError, match=f"{out / name} is a symbolic link"):
        _run(out, *(["--resume"] if resume else []))
    assert outside.read_text() == "precious\n" and counting == []


def test_a_linked_traces_folder_gets_nothing(tmp_path, counting):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "traces").symlink_to(outside, target_is_directory=True)
    with pytest.raises(ValueError, match="traces is a symbolic link"):
        _run(out)
    assert list(outside.iterdir()) == [] and counting == []


def test_a_link_made_during_the_run_is_not_written_through(tmp_path, monkeypatch):
    """traces/ swapped for a link after the folder was claimed: the trace is refused, not written outside."""
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    out = tmp_path / "out"
    real = runner.execute

    def execute(*a, **kw):
        (out / "traces").symlink_to(outside, target_is_directory=True)
        return real(*a, **kw)

    monkeypatch.setattr(runner, "execute", execute)
    with pytest.raises(ValueError, match="traces is a symbolic link"):
        _run(out)
    assert list(outside.iterdir()) == []


def test_the_lock_is_not_created_through_a_dangling_link(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".lock").symlink_to(tmp_path / "created-outside")
    with pytest.raises(ValueError, match="is a symbolic link"):
        _run(out)
    assert not (tmp_path / "created-outside").exists()


# 5. --resume with results.json and no log ------------------------------------------------------------------


def test_resume_without_a_log_reads_the_identity_of_results_json(tmp_path, counting):
    first = _run(tmp_path)
    (tmp_path / "partial.jsonl").unlink()
    before = (tmp_path / "results.json").read_bytes()
    counting.clear()
    with pytest.raises(ValueError, match=r"results.json was recorded by another run; differences \(results.json "
                                         r"-> this run\): config.capture_radius: 5.0 -> 6.0"):
        _run(tmp_path, "--resume", "--set", "capture_radius=6.0")
    assert (tmp_path / "results.json").read_bytes() == before and counting == []
    again = _run(tmp_path, "--resume")  # the same run: rerun, the same results
    assert again["policies"] == first["policies"]


def test_resume_refuses_results_json_without_an_identity(tmp_path, counting):
    tmp_path.mkdir(exist_ok=True)
    (tmp_path / "results.json").write_text('{"policies": {}}')
    with pytest.raises(ValueError, match="results without a readable run identity"):
        _run(tmp_path, "--resume")
    assert (tmp_path / "results.json").read_text() == '{"policies": {}}' and counting == []


# 6. a header that is not an identity ---------------------------------------------------------------------


@pytest.mark.parametrize("header", [None, [1, 2], "x"])
def test_a_non_object_header_is_an_error_naming_the_line(tmp_path, counting, header):
    _run(tmp_path)
    lines = (tmp_path / "partial.jsonl").read_text().splitlines(keepends=True)
    (tmp_path / "partial.jsonl").write_text(log.seal({"header": header}) + "\n" + "".join(lines[1:]))
    counting.clear()
    with pytest.raises(ValueError, match="partial.jsonl line 1: the header must be the run identity"):
        _run(tmp_path, "--resume")
    assert counting == [] and len((tmp_path / "partial.jsonl").read_text().splitlines()) == 3  # records kept


# 8. --overwrite removes every file the benchmark writes -------------------------------------------------


def test_overwrite_removes_the_ablation_files_of_the_replaced_run(tmp_path):
    _run(tmp_path)
    for name in ("ablation.md", "ablation.png", "metrics.png", "success_per_batch.png", "trajectories.png"):
        (tmp_path / name).write_text("old")
    (tmp_path / "traces" / "old.json").write_text("{}")
    _run(tmp_path, "--overwrite")
    left = {p.name for p in tmp_path.iterdir()}
    assert left == {".lock", "partial.jsonl", "results.json", "table.md", "traces"}
    assert {p.name for p in (tmp_path / "traces").iterdir()} == {"random.json", "zero.json"}


# 9. the log is opened for append; a removed lock stops the run --------------------------------------------


def test_the_log_is_appended_to_whoever_else_appends(tmp_path):
    from baselines.bench.spec import BenchmarkSpec

    spec = BenchmarkSpec(out=tmp_path)
    ident = {"scenario": "x"}
    with log.open_log(spec, ident, fresh=True) as f:
        assert fcntl.fcntl(f.fileno(), fcntl.F_GETFL) & os.O_APPEND
        with open(tmp_path / "partial.jsonl", "a") as other:  # a second writer, once the lock is gone
            other.write('{"other": "writer"}\n')
        atomic.append_line(f, '{"first": "writer"}')
    lines = (tmp_path / "partial.jsonl").read_text().splitlines()
    assert lines[1:] == ['{"other": "writer"}', '{"first": "writer"}']
    with log.open_log(spec, ident, fresh=False) as f:
        assert fcntl.fcntl(f.fileno(), fcntl.F_GETFL) & os.O_APPEND


def test_a_lock_removed_mid_run_stops_the_run(tmp_path, monkeypatch):
    real = runner.run_job

    def run_job(job):
        (tmp_path / ".lock").unlink(missing_ok=True)  # by hand, while the run holds it
        return real(job)

    monkeypatch.setattr(runner, "run_job", run_job)
    with pytest.raises(ValueError, match=r"\.lock was removed or replaced during the run"):
        _run(tmp_path)
    assert len((tmp_path / "partial.jsonl").read_text().splitlines()) == 1  # the header only


# 7. --set values nested too deeply -------------------------------------------------------------------------


@pytest.mark.parametrize("extra, named", [
    (["--set", "dt=" + "-" * 30_000 + "1"], "--set dt: value '-----"),
    (["--set", "dt=" + "-" * 3_000 + "1"], "--set dt: value '-----"),
    (["--policies", "ipf[w_district=" + "-" * 30_000 + "1]"], "--policies entry 'ipf[w_district=---"),
])
def test_a_value_nested_too_deeply_is_one_line(tmp_path, extra, named):
    with pytest.raises(ValueError, match="nested too deeply") as e:
        main([*TINY, *extra, "--out", str(tmp_path)])
    assert str(e.value).startswith(named) and len(str(e.value)) < 200


def test_a_value_nested_too_deeply_exits_with_one_line_not_a_traceback(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "benchmark.py"), "--set", "dt=" + "-" * 30_000 + "1",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and "nested too deeply" in r.stderr


# 10. the remedy fits the error -----------------------------------------------------------------------------


@pytest.mark.parametrize("code, hint", [(errno.ENOSPC, "free space"), (errno.EACCES, "make the folder writable"),
                                        (errno.EROFS, "make the folder writable")])
def test_the_hint_fits_the_error(tmp_path, monkeypatch, code, hint):
    real = atomic.append_line
    n = []

    def failing(f, obj):
        n.append(1)
        if len(n) > 2:
            raise OSError(code, os.strerror(code), f.name)
        real(f, obj)

    monkeypatch.setattr(atomic, "append_line", failing)
    with pytest.raises(ValueError, match=f"partial.jsonl: {os.strerror(code)}") as e:
        _run(tmp_path)
    assert hint in str(e.value) and (code == errno.ENOSPC) == ("free space" in str(e.value))
