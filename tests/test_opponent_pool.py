"""Issue 26: the target side's opponent pool (seeded draws per env copy and reset, the fixed-opponent case,
refused entries, the opponent named in the episode info, `train.py --opponent a,b,c`)."""

from __future__ import annotations

import hashlib
import json
import random

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import auv_hunt_env  # noqa: E402
import baselines  # noqa: E402
from baselines.learn.sb3 import vec_env as vec_mod  # noqa: E402
from baselines.learn.sb3.pool import PoolDraws, opponent_pool  # noqa: E402
from baselines.learn.sb3.vec_env import make_vec_env  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

SCEN = "evade_small"
POOL = ["ipf", "pf", ("pso", 2.0)]


def _resets(seed: int, n: int, pool=POOL, n_envs: int = 2) -> list[list[str]]:
    venv = make_vec_env(SCEN, team="targets", n_envs=n_envs, seed=seed, opponent=pool)
    try:
        out = []
        for _ in range(n):
            venv.reset()
            out.append([c.opponent for c in venv.copies])
        return out
    finally:
        venv.close()


def test_draws_are_seeded_per_copy_and_cover_the_pool():
    """Same seed, same opponents (whatever the global RNGs do); another seed, another sequence; all entries met."""
    first = _resets(7, 12)
    np.random.seed(123)  # noqa: NPY002 - the global RNG must not matter
    random.seed(123)
    np.random.random(5)  # noqa: NPY002
    again = _resets(7, 12)
    assert again == first
    assert {o for row in first for o in row} == {"ipf", "pf", "pso"}
    assert [r[0] for r in first] != [r[1] for r in first]  # each copy has its own stream
    assert _resets(8, 12) != first
    cfg = auv_hunt_env.make_scenario(SCEN, learners="targets")
    d = PoolDraws(opponent_pool(POOL, cfg))
    labels = d.labels
    assert [r[0] for r in first] == [labels[d.draw(7)]] + [labels[d.draw()] for _ in range(11)]


def test_weights_shape_the_draws():
    cfg = auv_hunt_env.make_scenario(SCEN, learners="targets")
    d = PoolDraws(opponent_pool({"ipf": 1.0, "pf": 9.0}, cfg))
    picks = [d.draw(0)] + [d.draw() for _ in range(999)]
    assert 0.85 < np.mean(picks) < 0.95


def _digest(obs_seq) -> str:
    h = hashlib.sha256()
    for o in obs_seq:
        h.update(np.ascontiguousarray(o).tobytes())
    return h.hexdigest()


def _vec_digest(opponent, steps: int = 120) -> str:
    venv = make_vec_env(SCEN, team="targets", n_envs=1, seed=5, opponent=opponent, max_cycles=40)
    rng = np.random.default_rng(0)
    seq = [venv.reset()]
    for _ in range(steps):
        seq.append(venv.step(rng.uniform(-1, 1, (venv.num_envs, 2)).astype(np.float32))[0])
    venv.close()
    return _digest(seq)


def test_one_entry_pool_is_the_fixed_opponent():
    """A one-entry pool (any form) steps exactly as the env with that opponent fixed (resets included)."""
    cfg = auv_hunt_env.make_scenario(SCEN, learners="targets", max_cycles=40)
    env = auv_hunt_env.parallel_env(cfg, pursuer_policy=baselines.make("ipf", config=cfg))
    names = env.possible_agents
    zeros = np.zeros(env.observation_space(names[0]).shape, np.float32)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=5)
    seq = [np.stack([obs[n] for n in names])]
    for _ in range(120):
        act = rng.uniform(-1, 1, (len(names), 2)).astype(np.float32)
        obs, *_ = env.step({n: act[i] for i, n in enumerate(names) if n in env.agents})
        if not env.agents:
            obs, _ = env.reset()
        seq.append(np.stack([obs.get(n, zeros) for n in names]))
    fixed = _digest(seq)
    assert _vec_digest("ipf") == fixed
    assert _vec_digest(["ipf"]) == fixed
    assert _vec_digest({"ipf": 3.0}) == fixed
    assert _vec_digest(baselines.make("ipf", config=cfg)) == fixed


@pytest.mark.parametrize("pool, named", [
    ("ipf,nope", r"pool entry 'nope'.*name must be one of"),
    ([("pf", 0)], r"pool entry 'pf': weight must be a finite number > 0"),
    ([("pf", float("nan"))], r"pool entry 'pf': weight"),
    (["ipf", "ipf"], r"duplicate entries"),
    ("ipf,,pf", r"pool entry ''"),
    ([object()], r"pool entry <object.*neither a policy name nor a team policy"),
    ([], r"at least one"),
    ("ipf[bogus=1]", r"cannot make pool entry 'ipf\[bogus=1\]'"),
])
def test_bad_pool_entry_is_refused_before_any_env(monkeypatch, pool, named):
    def no_env(*a, **k):
        raise AssertionError("an env was built")

    monkeypatch.setattr(vec_mod.auv_hunt_env, "parallel_env", no_env)
    with pytest.raises(ValueError, match=r"^opponent: .*" + named):
        make_vec_env(SCEN, team="targets", n_envs=2, seed=0, opponent=pool)


@pytest.mark.parametrize("vec_cls", [None, "subproc"])
def test_episode_info_names_its_opponent(vec_cls):
    """Each finished episode names the opponent drawn for it (slot "episode" and the copy's "hunt_episode"), the
    same draws in worker processes."""
    venv = make_vec_env(SCEN, team="targets", n_envs=2, seed=3, opponent=POOL, max_cycles=15, vec_cls=vec_cls)
    cfg = venv.config
    want = []
    for c in range(2):
        d = PoolDraws(opponent_pool(POOL, cfg))
        want.append([d.labels[d.draw(3 + c)]] + [d.labels[d.draw()] for _ in range(5)])
    venv.reset()
    got: list[list[str]] = [[], []]
    k = venv.k
    rng = np.random.default_rng(1)
    for _ in range(60):
        _, _, _, infos = venv.step(rng.uniform(-1, 1, (venv.num_envs, 2)).astype(np.float32))
        for c in range(2):
            ep = infos[c * k].get("hunt_episode")
            if ep is not None:
                got[c].append(ep["opponent"])
                slots = [i.get("episode", {}).get("opponent") for i in infos[c * k:(c + 1) * k] if "episode" in i]
                assert set(slots) <= {ep["opponent"]}
    venv.close()
    assert all(len(g) >= 3 for g in got)
    assert got == [w[:len(g)] for w, g in zip(want, got, strict=True)]


def test_train_cli_with_a_pool_records_it(tmp_path):
    from baselines.learn.train import main

    out = tmp_path / "pool_run"
    assert main(["--team", "targets", "--scenario", SCEN, "--algo", "a2c", "--opponent", "ipf,pf", "--timesteps",
                 "64", "--n-envs", "1", "--eval-every", "0", "--eval-episodes", "1", "--set", "max_cycles=15",
                 "--save-every", "0", "--no-progress", "--out", str(out)]) == 0
    rec = json.loads(out.with_suffix(".json").read_text())
    assert rec["train"]["opponent"] == "ipf,pf"
    assert rec["opponent_pool"] == [{"opponent": "ipf", "weight": 1.0}, {"opponent": "pf", "weight": 1.0}]
    assert set(rec["history"][-1]["by_opponent"]) == {"ipf", "pf"}
    with pytest.raises(SystemExit):
        main(["--team", "targets", "--scenario", SCEN, "--opponent", "ipf,nope", "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x.json").exists()


def test_learned_pursuer_model_is_a_pool_entry():
    """NAME:PATH entries (as --policies) load a learned pursuer team; a targets model is refused, named."""
    pool = "ipf,ppo:models/ppo_pursuers_hunt_corners.zip"
    venv = make_vec_env("hunt_corners", team="targets", n_envs=1, seed=0, opponent=pool, max_cycles=10)
    seen = set()
    venv.reset()
    for _ in range(60):
        seen |= {i["hunt_episode"]["opponent"] for i in venv.step(np.zeros((venv.num_envs, 2), np.float32))[3]
                 if "hunt_episode" in i}
    venv.close()
    assert seen == set(venv.opponent_pool.labels) and venv.opponent_pool.labels[1].startswith("ppo:ppo_pursuers")
    with pytest.raises(ValueError, match=r"^opponent: pool entry 'ppo:ppo_targets_comparison@\w+' acts for the target"):
        make_vec_env("comparison", team="targets", n_envs=1, opponent="ipf,ppo:models/ppo_targets_comparison.zip")
