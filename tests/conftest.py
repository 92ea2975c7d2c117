"""Shared test helpers: headless SDL, a deterministic pursuer policy, seeded rollouts, benchmark job counting."""

from __future__ import annotations

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"  # before anything imports pygame
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import auv_hunt_env  # noqa: E402

SCENARIO_NAMES = sorted(auv_hunt_env.SCENARIOS)
ACTION_TYPES = ("continuous", "discrete")
LEARNERS = ("pursuers", "targets", "all")


class SeededPursuers:
    """Deterministic team policy for `learners="targets"`: seeded random actions
    (or one fixed action) for exactly the observation keys it is given."""

    def __init__(self, action_type: str = "continuous", fixed: Any = None):
        self.action_type = action_type
        self.fixed = fixed
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, Any]:
        out = {}
        for name in sorted(observations):
            if self.fixed is not None:
                out[name] = self.fixed
            elif self.action_type == "discrete":
                out[name] = int(self.rng.integers(9))
            else:
                out[name] = self.rng.uniform(-1, 1, 2).astype(np.float32)
        return out


def env_kwargs(scenario: str, action_type: str = "continuous", learners: str = "pursuers",
               **overrides: Any) -> dict[str, Any]:
    """Keyword arguments for `auv_hunt_env.parallel_env` / `env` (policy added when needed)."""
    kw = dict(scenario=scenario, action_type=action_type, learners=learners, **overrides)
    if learners == "targets":
        kw.setdefault("pursuer_policy", SeededPursuers(action_type))
    return kw


def make_parallel(scenario: str, action_type: str = "continuous", learners: str = "pursuers", **overrides: Any):
    return auv_hunt_env.parallel_env(**env_kwargs(scenario, action_type, learners, **overrides))


def seeded_actions(env, rng: np.random.Generator) -> dict[str, Any]:
    """One action per live agent, drawn from `rng` in agent order."""
    if env.config.action_type == "discrete":
        return {a: int(rng.integers(9)) for a in env.agents}
    return {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}


def rollout(env, seed: int, steps: int, action_seed: int = 0) -> list[tuple]:
    """Reset with `seed` and step with seeded actions; records every output and the state."""
    rng = np.random.default_rng(action_seed)
    obs, infos = env.reset(seed=seed)
    record = [(obs, infos, env.state())]
    for _ in range(steps):
        if not env.agents:
            break
        out = env.step(seeded_actions(env, rng))
        record.append((*out, env.state()))
    return record


def first_diff(a: Any, b: Any, path: str = "") -> str | None:
    """Where two nested records (dicts/lists/tuples/arrays/scalars) first differ, or None
    when they are bit-identical (same types, shapes, dtypes and values)."""
    if isinstance(a, dict):
        if not isinstance(b, dict) or a.keys() != b.keys():
            return f"{path}: keys {list(a)} != {list(b) if isinstance(b, dict) else b!r}"
        return next((d for k in a if (d := first_diff(a[k], b[k], f"{path}[{k!r}]")) is not None), None)
    if isinstance(a, (list, tuple)):
        if not isinstance(b, (list, tuple)) or len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b) if isinstance(b, (list, tuple)) else b!r}"
        pairs = enumerate(zip(a, b, strict=True))
        return next((d for k, (x, y) in pairs if (d := first_diff(x, y, f"{path}[{k}]")) is not None), None)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.dtype != y.dtype or x.shape != y.shape:
            return f"{path}: dtype/shape {x.dtype}{x.shape} != {y.dtype}{y.shape}"
        if not np.array_equal(x, y):
            k = tuple(int(i) for i in np.argwhere(x != y)[0]) if x.ndim else ()
            return f"{path}{list(k)}: {x[k]!r} != {y[k]!r}"
        return None
    if type(a) is not type(b) or not (a == b or (a != a and b != b)):
        return f"{path}: {a!r} != {b!r}"
    return None


def same(a: Any, b: Any) -> bool:
    """Bit-identical nested records (see `first_diff`)."""
    return first_diff(a, b) is None


@pytest.fixture
def policy_cls():
    return SeededPursuers


@pytest.fixture
def counting(monkeypatch):
    """The (policy label, seed) of every benchmark episode job run in this process (`runner.run_job`)."""
    from baselines.bench import runner

    calls = []
    real = runner.run_job

    def run(job):
        calls.append((job[0].label, job[1]))
        return real(job)

    monkeypatch.setattr(runner, "run_job", run)
    return calls
