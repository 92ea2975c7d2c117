"""Same seed, same episode, bit for bit: in a fresh process, after pickling or deepcopy, across
interleaved instances, independent of global RNGs, and inside SB3 vector envs (in-process vs subprocess)."""

from __future__ import annotations

import copy
import hashlib
import importlib.util
import json
import os
import pickle
import random
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import auv_hunt_env

ROOT = Path(__file__).resolve().parents[1]
STEPS = 300
CASES = {  # id: parallel_env kwargs (collision="penalty" so episodes outlast the horizon; resets still happen)
    "comparison": dict(scenario="comparison", collision="penalty", current="vortex", breakdown_rate=0.002),
    "dynamic_discrete": dict(scenario="dynamic_obstacle", action_type="discrete", max_cycles=120),
    "all_learn": dict(scenario="two_targets", learners="all", collision="penalty", current="shear",
                      reward_approach=1.0, max_cycles=150),
    "breakdown_fail": dict(scenario="breakdown", current="uniform", current_heading_deg=30.0),
}


class _Digest:
    """Running sha256 over arrays, floats, bools and nested dicts (keys sorted; float bits exact)."""

    def __init__(self):
        self.h = hashlib.sha256()

    def add(self, x) -> None:
        h = self.h
        if isinstance(x, dict):
            h.update(b"{")
            for k in sorted(x, key=str):
                h.update(str(k).encode())
                self.add(x[k])
            h.update(b"}")
        elif isinstance(x, (list, tuple)):
            h.update(b"[")
            for v in x:
                self.add(v)
            h.update(b"]")
        elif isinstance(x, np.ndarray):
            h.update(f"{x.dtype}{x.shape}".encode())
            h.update(np.ascontiguousarray(x).tobytes())
        elif isinstance(x, (bool, np.bool_)):
            h.update(b"T" if x else b"F")
        elif isinstance(x, (float, np.floating)):
            h.update(np.float64(x).tobytes())
        else:
            h.update(repr(x).encode())

    def hexdigest(self) -> str:
        return self.h.hexdigest()


def _actions(env, rng: np.random.Generator) -> dict:
    if env.config.action_type == "discrete":
        return {a: int(rng.integers(9)) for a in env.agents}
    return {a: rng.uniform(-1.2, 1.2, 2) for a in env.agents}


class Episode:
    """A resumable seeded rollout of `steps` env steps (resetting with seed+k when an episode ends),
    digesting every observation, reward, flag, info, the state and the events."""

    def __init__(self, env, seed: int, steps: int = STEPS):
        self.env, self.seed, self.left = env, seed, steps
        self.rng = np.random.default_rng(seed + 1000)
        self.d = _Digest()
        self.resets = 0
        self._reset()

    def _reset(self) -> None:
        obs, infos = self.env.reset(seed=self.seed + self.resets)
        self.resets += 1
        self.d.add((obs, infos, self.env.state()))

    def step(self) -> bool:
        if self.left <= 0:
            return False
        if not self.env.agents:
            self._reset()
        out = self.env.step(_actions(self.env, self.rng))
        self.d.add((*out, self.env.state(), self.env.world.auv_pos, self.env.world.target_pos))
        self.left -= 1
        if self.left == 0:
            self.d.add((self.env.episode_stats(), [list(e) for e in self.env.events]))
        return self.left > 0

    def run(self) -> str:
        while self.step():
            pass
        return self.d.hexdigest()


def make(case: str):
    return auv_hunt_env.parallel_env(**CASES[case])


def digest(case: str, seed: int, steps: int = STEPS) -> str:
    return Episode(make(case), seed, steps).run()


@pytest.fixture(scope="module")
def reference() -> dict[tuple[str, int], str]:
    """In-process digests, computed once per (case, seed)."""
    return {}


def ref(reference, case: str, seed: int) -> str:
    key = (case, seed)
    if key not in reference:
        reference[key] = digest(case, seed)
    return reference[key]


@pytest.mark.parametrize("case", sorted(CASES))
def test_same_seed_same_episode_and_different_seed_differs(reference, case):
    assert digest(case, 11) == ref(reference, case, 11)
    assert digest(case, 12) != ref(reference, case, 11)


@pytest.mark.parametrize("case", sorted(CASES))
def test_reset_with_the_same_seed_replays_in_a_used_env(reference, case):
    env = make(case)
    Episode(env, 99, 57).run()  # leave it mid-episode, rng advanced
    assert Episode(env, 11).run() == ref(reference, case, 11)


_CHILD = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    import test_determinism as t
    print(t.digest({case!r}, {seed}))
""")


@pytest.mark.parametrize("hashseed", ["0", "4242"])
def test_fresh_process_gives_the_same_digest(reference, hashseed):
    """A new interpreter (different PYTHONHASHSEED, so set/dict-of-str order may change) replays every case."""
    cases = sorted(CASES)
    code = "\n".join(_CHILD.format(tests=str(ROOT / "tests"), case=c, seed=11) for c in cases)
    env = {**os.environ, "PYTHONHASHSEED": hashseed}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == [ref(reference, c, 11) for c in cases]


@pytest.mark.parametrize("case", sorted(CASES))
def test_pickle_roundtrip_then_reset_replays(reference, case):
    env = make(case)
    fresh = pickle.loads(pickle.dumps(env))
    assert Episode(fresh, 11).run() == ref(reference, case, 11)
    Episode(env, 5, 40).run()  # mid-episode
    again = pickle.loads(pickle.dumps(env))
    assert again.config == env.config
    assert Episode(again, 11).run() == ref(reference, case, 11)


@pytest.mark.parametrize("case", sorted(CASES))
def test_deepcopy_then_reset_replays_and_leaves_the_original_alone(reference, case):
    env = make(case)
    ep = Episode(env, 11)
    for _ in range(STEPS // 2):
        ep.step()
    clone = copy.deepcopy(env)
    assert Episode(clone, 11).run() == ref(reference, case, 11)
    assert ep.run() == ref(reference, case, 11)  # the original continues undisturbed


def test_interleaved_instances_do_not_share_state(reference):
    """Two cases x two seeds stepped in round-robin equal their separate runs."""
    eps = {(c, s): Episode(make(c), s) for c in ("comparison", "all_learn") for s in (11, 12)}
    live = list(eps)
    while live:
        live = [k for k in live if eps[k].step()]
    for (c, s), ep in eps.items():
        assert ep.d.hexdigest() == ref(reference, c, s), (c, s)


def test_global_rngs_neither_used_nor_consulted(reference):
    """The legacy global numpy RNG and `random` are exactly what this test is about."""
    random.seed(1)
    np.random.seed(1)  # noqa: NPY002
    py_state, np_state = random.getstate(), np.random.get_state()  # noqa: NPY002
    a = digest("comparison", 11)
    assert random.getstate() == py_state
    assert all(np.array_equal(x, y) for x, y in zip(np.random.get_state(), np_state, strict=True))  # noqa: NPY002
    random.seed(2)
    np.random.seed(2)  # noqa: NPY002
    assert a == digest("comparison", 11) == ref(reference, "comparison", 11)


class _Scripted:
    """A deterministic, seeded pursuer team policy (for learners='targets')."""

    def reset(self, seed=None):
        self.rng = np.random.default_rng(seed)

    def act(self, observations):
        return {n: self.rng.uniform(-1, 1, 2) for n in sorted(observations)}


def test_pursuer_policy_is_reseeded_by_reset():
    kw = dict(scenario="pso_comparison", learners="targets", collision="penalty")
    runs = [Episode(auv_hunt_env.parallel_env(**kw, pursuer_policy=_Scripted()), 7).run() for _ in range(2)]
    env = auv_hunt_env.parallel_env(**kw, pursuer_policy=_Scripted())
    Episode(env, 3, 50).run()
    runs.append(Episode(pickle.loads(pickle.dumps(env)), 7).run())
    assert runs[0] == runs[1] == runs[2]


# SB3 vector envs --------------------------------------------------------------------------------

HAVE_ADAPTER = importlib.util.find_spec("baselines.learn.sb3") is not None


def _strip_wall_time(infos: list[dict]) -> list[dict]:
    """Monitor-style episode infos carry wall-clock seconds ("t"); everything else must match."""
    out = []
    for info in infos:
        info = dict(info)
        if isinstance(info.get("episode"), dict):
            info["episode"] = {k: v for k, v in info["episode"].items() if k != "t"}
        out.append(info)
    return out


def _vec_digest(venv, steps: int, seed: int) -> str:
    d = _Digest()
    venv.seed(seed)
    venv.action_space.seed(seed)
    d.add(venv.reset())
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        if isinstance(venv.action_space, gym.spaces.Discrete):
            act = rng.integers(venv.action_space.n, size=venv.num_envs)
        else:
            act = rng.uniform(-1.2, 1.2, (venv.num_envs, *venv.action_space.shape)).astype(np.float32)
        obs, rew, done, infos = venv.step(act)
        # SB3's DummyVecEnv buffers rewards as float32, its SubprocVecEnv stacks float64: compare as float32
        d.add((obs, np.asarray(rew, np.float32), np.asarray(done, bool), _strip_wall_time(infos)))
    venv.close()
    return d.hexdigest()


@pytest.mark.skipif(not HAVE_ADAPTER, reason="baselines.learn.sb3 (make_vec_env) not available")
@pytest.mark.parametrize("kw", [dict(scenario="pso_comparison", max_cycles=60, breakdown_rate=0.01),
                                dict(scenario="one_target", action_type="discrete", collision="penalty",
                                     max_cycles=50)], ids=["continuous", "discrete"])
def test_make_vec_env_dummy_and_subproc_agree(kw):
    from baselines.learn.sb3 import make_vec_env

    digests = [_vec_digest(make_vec_env(n_envs=2, seed=3, vec_cls=v, **kw), 150, 3) for v in ("dummy", "subproc")]
    assert digests[0] == digests[1]


class SingleAUV(gym.Env):
    """auv_0 of a one-AUV team as a Gymnasium env (independent of baselines.learn.sb3)."""

    def __init__(self, **kw):
        self.env = auv_hunt_env.parallel_env("pso_comparison", n_auvs=1, capture_count=1, **kw)
        self.observation_space = self.env.observation_space("auv_0")
        self.action_space = self.env.action_space("auv_0")

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs, infos = self.env.reset(seed=seed)
        return obs["auv_0"], infos["auv_0"]

    def step(self, action):
        obs, rew, term, trunc, info = self.env.step({"auv_0": action})
        return obs["auv_0"], rew["auv_0"], term["auv_0"], trunc["auv_0"], info["auv_0"]


def _single(**kw):
    return lambda: SingleAUV(**kw)


def test_sb3_subproc_and_dummy_vec_env_agree_on_a_gymnasium_wrapper():
    """Subprocess determinism without our adapter: SB3's own SubprocVecEnv (spawn) vs DummyVecEnv."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    kw = dict(max_cycles=40, collision="penalty", current="vortex")
    fns = [_single(**kw), _single(**kw)]
    dummy = _vec_digest(DummyVecEnv(fns), 100, 5)
    sub = _vec_digest(SubprocVecEnv(fns, start_method="spawn"), 100, 5)
    assert dummy == sub
    assert _vec_digest(DummyVecEnv(fns), 100, 6) != dummy


def test_digest_is_sensitive():
    """The digest distinguishes a single flipped float bit (so equal digests mean equal episodes)."""
    a = _Digest()
    a.add({"x": np.array([1.0], np.float32)})
    b = _Digest()
    b.add({"x": np.array([np.nextafter(np.float32(1.0), np.float32(2.0))], np.float32)})
    assert a.hexdigest() != b.hexdigest()
    assert json.dumps(sorted(CASES))  # the cases are plain names (used in the child process)
