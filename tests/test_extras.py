"""The core install works without the extras; a missing extra gives a one-line message naming the pip install.

Each test runs a fresh interpreter in which the extras' modules cannot be imported (a `sys.meta_path` finder
raising ModuleNotFoundError for them, as if they were not installed)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKED = ("scipy", "matplotlib", "tqdm", "pygame", "stable_baselines3", "torch", "tensorboard", "PIL")

BLOCKER = f"""
import sys

BLOCKED = {BLOCKED!r}


class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None


sys.meta_path.insert(0, Blocker())
"""


def _run(code: str, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SDL_VIDEODRIVER": "dummy"}
    return subprocess.run([sys.executable, "-c", BLOCKER + textwrap.dedent(code), *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600)


def _ok(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_env_and_ipf_run_on_core_only():
    out = _ok(_run("""
        import auv_hunt_env, baselines

        env = auv_hunt_env.parallel_env("one_target", max_cycles=60)
        policy = baselines.make("ipf", config=env.config)
        obs, _ = env.reset(seed=0)
        policy.reset(seed=0)
        while env.agents:
            obs, *_ = env.step(policy.act(obs))
        aec = auv_hunt_env.env("one_target", max_cycles=5)
        aec.reset(seed=0)
        for agent in aec.agent_iter():
            aec.step(None if any(aec.last()[2:4]) else aec.action_space(agent).sample())
        for name in ("pf", "pso", "random", "chase"):
            baselines.make(name, config=env.config)
        import baselines.bench  # importable; the extras are needed only to run it

        print(env.steps, sorted(m for m in sys.modules if m.partition(".")[0] in BLOCKED))
    """))
    assert out.split() == ["60", "[]"]


@pytest.mark.parametrize("code,extra", [
    ("env = auv_hunt_env.parallel_env('one_target', render_mode='rgb_array'); env.reset(seed=0); env.render()",
     "render"),
    ("import baselines.bench; baselines.bench.main(['--episodes', '1', '--policies', 'random', '--quiet',"
     " '--out', sys.argv[1]])", "bench"),
    ("import baselines.bench.figures", "bench"),
    ("import baselines.bench.stats as s; s.wilcoxon_table({'a': [], 'b': []}, 'a')", "bench"),
    ("import baselines.learn.sb3", "train"),
    ("import baselines; baselines.make('ppo', path='models/x.zip')", "train"),
])
def test_missing_extra_message(code, extra, tmp_path):
    proc = _run(f"""
        import auv_hunt_env
        from auv_hunt_env.extras import MissingExtraError
        try:
            {code}
        except MissingExtraError as e:
            print(e)
        else:
            print("no error")
    """, str(tmp_path / "out"))
    line = _ok(proc).strip()
    assert "\n" not in line and line.endswith(f'pip install "auv-hunt-env[{extra}]"'), line
    assert " needs " in line, line
    assert not (tmp_path / "out" / "partial.jsonl").exists(), "the benchmark ran episodes before failing"


@pytest.mark.parametrize("script,args,extra", [
    ("scripts/benchmark.py", ["--episodes", "1", "--quiet"], "bench"),
    ("scripts/render_episode.py", ["--scenario", "one_target", "--max-cycles", "5"], "bench"),
    ("scripts/train.py", ["--team", "pursuers", "--timesteps", "10"], "train"),
])
def test_scripts_print_one_line(script, args, extra, tmp_path):
    out = tmp_path / ("out.png" if "render" in script else "out")
    argv = [*args, "--out", str(out)]
    proc = _run(f"""
        import runpy
        sys.argv = [{script!r}, *{argv!r}]
        runpy.run_path({script!r}, run_name="__main__")
    """)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].endswith(f'pip install "auv-hunt-env[{extra}]"'), proc.stderr


def test_require_names_the_extra():
    from auv_hunt_env.extras import MissingExtraError, require

    assert require("math", "arithmetic").sqrt(4.0) == 2.0
    with pytest.raises(MissingExtraError, match=r'^rendering needs pygame-ce: pip install "auv-hunt-env\[render\]"$'):
        _require_blocked("pygame", "rendering")
    with pytest.raises(ImportError):  # a MissingExtraError is an ImportError
        require("no_such_module_xyz", "testing")


def _require_blocked(module: str, purpose: str):
    from auv_hunt_env.extras import require

    saved = sys.modules.get(module)
    sys.modules[module] = None  # import of a None entry raises ModuleNotFoundError
    try:
        return require(module, purpose)
    finally:
        if saved is None:
            del sys.modules[module]
        else:
            sys.modules[module] = saved


def test_demo_runs_on_core_only(tmp_path):
    """`python -m auv_hunt_env` (random actions, `baselines` not imported) and `auv-hunt demo` (IPF) play their
    episode without the extras and say what the frame would need."""
    out = _ok(_run(f"""
        import runpy
        sys.argv = ["auv_hunt_env", "--out", {str(tmp_path / "demo.png")!r}]
        try:
            runpy.run_module("auv_hunt_env", run_name="__main__")
        except SystemExit as e:
            assert e.code == 0, e.code
        print("baselines imported:", any(m.partition(".")[0] == "baselines" for m in sys.modules))
    """))
    assert "policy random" in out and 'pip install "auv-hunt-env[render]"' in out, out
    assert "baselines imported: False" in out, out
    out = _ok(_run(f"""
        from baselines.cli import main
        sys.exit(main(["demo", "--out", {str(tmp_path / "demo.png")!r}]))
    """))
    assert "policy ipf" in out and 'pip install "auv-hunt-env[render]"' in out, out
    assert not (tmp_path / "demo.png").exists()


@pytest.mark.parametrize("argv,extra", [(["benchmark", "--episodes", "1", "--quiet"], "bench"),
                                        (["train", "--team", "pursuers", "--timesteps", "10"], "train")])
def test_cli_prints_one_line(argv, extra, tmp_path):
    proc = _run(f"""
        from baselines.cli import main
        sys.exit(main({[*argv, "--out", str(tmp_path / "out")]!r}))
    """)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1 and lines[0].endswith(f'pip install "auv-hunt-env[{extra}]"'), \
        proc.stderr
