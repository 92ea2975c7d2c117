"""Issue 25: training defaults without the crash-early trap, a horizon fitting the episode, whole minibatches."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import auv_hunt_env  # noqa: E402
from baselines.learn import defaults  # noqa: E402
from baselines.learn.sb3.curriculum import _ppo_kwargs  # noqa: E402
from baselines.learn.sb3.training import _algo_kwargs, build_config, train  # noqa: E402


def _trained_cfg(scenario: str):
    cfg = build_config(scenario, "pursuers")
    return cfg.replace(**defaults.crash_overrides(scenario, "pursuers", cfg, None))


@pytest.mark.parametrize("scenario", sorted(auv_hunt_env.SCENARIOS))
def test_a_crash_never_returns_more_than_surviving(scenario):
    cfg = _trained_cfg(scenario)
    assert cfg.reward_crash_remaining == defaults.CRASH_REMAINING == 1.0
    T, rt, rc = cfg.max_cycles, cfg.reward_time, cfg.reward_collision
    gamma, _ = defaults.discount(T)
    for k in range(1, T + 1):
        # the same trajectory up to step k; after it the survivor gains >= 0 (explore, detection)
        crash, survive = k * rt + cfg.reward_crash_remaining * rt * (T - k), T * rt
        assert crash + rc <= survive + 1e-9 and crash <= survive + 1e-9  # the AUV that touched, and a teammate
        assert defaults.crash_margin(cfg, k) == pytest.approx(crash + rc - survive, abs=1e-9)
    for k in range(1, T + 1, 250):  # discounted from step k: the charge falls at once, the survivor's costs later
        assert cfg.reward_crash_remaining * rt * (T - k) <= rt * sum(gamma ** t for t in range(T - k)) + 1e-9
    # today's default (0) is the trap: a crash at step 100 returns 34 more than surviving
    trap = build_config(scenario, "pursuers")
    assert trap.reward_crash_remaining == 0.0
    assert defaults.crash_margin(trap, 100) == pytest.approx(-rt * (T - 100) + rc)
    assert defaults.crash_margin(trap, 100) > 0


def test_crash_charge_in_the_env_is_the_time_it_skips():
    """AUVs driven into the bottom wall: time + crash = max_cycles x reward_time, exactly."""
    cfg = _trained_cfg("one_target")
    env = auv_hunt_env.parallel_env(cfg)
    env.reset(seed=0)
    terms: dict[str, float] = {}
    for _ in range(cfg.max_cycles):
        _, _, term, _, info = env.step({a: np.array([0.0, -1.0], np.float32) for a in env.agents})
        for k, v in info["auv_0"]["reward_terms"].items():
            terms[k] = terms.get(k, 0.0) + v
        if any(term.values()):
            break
    assert terms["crash"] < 0 and env.unwrapped.steps < cfg.max_cycles
    assert terms["time"] + terms["crash"] == pytest.approx(cfg.max_cycles * cfg.reward_time, abs=1e-9)


def test_defaults_only_where_the_trap_is():
    for scenario, team, over in (("hunt_small", "pursuers", None), ("comparison", "targets", None),
                                 ("comparison", "pursuers", {"collision": "penalty"}),
                                 ("comparison", "pursuers", {"reward_crash_remaining": 0.0})):
        cfg = build_config(scenario, team, over)
        assert defaults.crash_overrides(scenario, team, cfg, over) == {}
    cfg = build_config("comparison", "pursuers")
    assert defaults.crash_overrides("comparison", "pursuers", cfg, {}) == {"reward_crash_remaining": 1.0}


def test_the_trap_warns_naming_the_setting():
    cfg = build_config("comparison", "pursuers", {"reward_crash_remaining": 0.0})
    with pytest.warns(UserWarning, match=r"reward_crash_remaining=0.0 with collision='fail' on 'comparison'"):
        assert defaults.warn_crash_trap(cfg, "pursuers", "comparison")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not defaults.warn_crash_trap(cfg.replace(reward_crash_remaining=1.0), "pursuers", "comparison")
        assert not defaults.warn_crash_trap(cfg.replace(collision="penalty"), "pursuers", "comparison")
        assert not defaults.warn_crash_trap(cfg, "targets", "comparison")


def test_discount_fits_the_episode():
    assert defaults.discount(4000) == (0.999, 0.98)
    assert defaults.discount(400) == (0.99, 0.95)  # the training scenarios keep their values
    assert defaults.discount(100) == (0.99, 0.95)
    assert defaults.discount(1000) == (0.996, 0.98)
    for T in (400, 600, 1000, 2000, 4000):
        gamma, lam = defaults.discount(T)
        assert 1 / (1 - gamma) == pytest.approx(T / 4)
        assert 0.95 <= lam <= 0.98
    with pytest.raises(ValueError, match="max_cycles must be an integer >= 1, got 0"):
        defaults.discount(0)


@pytest.mark.parametrize("n_slots", [1, 4, 6, 16, 24, 36, 100])
def test_whole_minibatches(n_slots):
    n = defaults.ppo_n_steps(n_slots)
    assert (n * n_slots) % 512 == 0 and n >= max(64, 4096 // n_slots)
    assert (n - 512 // np.gcd(512, n_slots)) < max(64, 4096 // n_slots)  # the smallest such n
    assert defaults.ppo_n_steps(16) == 256 and defaults.ppo_n_steps(24) == 192


def _warnings_of(fn) -> list[str]:
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        fn()
    return [str(x.message) for x in w]


def test_ppo_on_comparison_builds_without_a_minibatch_warning():
    from stable_baselines3 import PPO

    from baselines.learn.sb3 import make_vec_env

    venv = make_vec_env("comparison", n_envs=4, seed=0)
    try:
        assert venv.num_envs == 24
        for kw in (_algo_kwargs("ppo", 24, 4000), _ppo_kwargs(24, False, 4000), _ppo_kwargs(24, True, 4000)):
            assert kw["gamma"] == 0.999 and kw["gae_lambda"] == 0.98 and kw["n_steps"] == 192
            assert not [m for m in _warnings_of(lambda kw=kw: PPO("MlpPolicy", venv, device="cpu", **kw))
                        if "mini-batch" in m]
        old = dict(n_steps=170, batch_size=512)  # before issue 25: 4080 samples, a truncated minibatch
        assert [m for m in _warnings_of(lambda: PPO("MlpPolicy", venv, device="cpu", **old)) if "mini-batch" in m]
    finally:
        venv.close()


def test_user_hyperparameters_win_and_are_checked():
    kw = _algo_kwargs("ppo", 24, 4000, {"gamma": 0.95, "batch_size": 256})
    assert kw["gamma"] == 0.95 and kw["batch_size"] == 256 and (kw["n_steps"] * 24) % 256 == 0
    for algo in ("sac", "a2c"):  # gamma only: their other settings stay SB3's / as before
        assert _algo_kwargs(algo, 24, 4000)["gamma"] == 0.999 and "gae_lambda" not in _algo_kwargs(algo, 24, 4000)
    assert _algo_kwargs("a2c", 16, 400) == {"n_steps": 16, "gamma": 0.99}  # the training scenarios: as before
    assert _algo_kwargs("ppo", 16, 400) == dict(n_steps=256, batch_size=512, n_epochs=10, gamma=0.99,
                                                gae_lambda=0.95, ent_coef=0.0)
    for hyper, algo, msg in (({"gamma": 1.5}, "ppo", r"--gamma must be a number in \(0, 1\], got 1.5"),
                             ({"n_steps": 0}, "ppo", "--n-steps must be an integer >= 1, got 0"),
                             ({"gae_lambda": 0.9}, "sac", "--gae-lambda: not a setting of sac"),
                             ({"batch_size": 8}, "a2c", "--batch-size: not a setting of a2c")):
        with pytest.raises(ValueError, match=msg):
            defaults.validate_hyper(hyper, algo)


def test_train_records_the_defaults_and_the_flags_win(tmp_path):
    common = dict(n_envs=1, eval_every=0, eval_episodes=1, progress=False, save_every=0)
    small = {"max_cycles": 40}  # a short episode: gamma 0.99
    rec = train("pursuers", "comparison", "ppo", 48, 0, str(tmp_path / "a"), overrides=dict(small),
                hyper={"n_steps": 8, "batch_size": 48}, **common)
    assert rec["config"]["reward_crash_remaining"] == 1.0
    assert rec["train"]["defaults"] == {"reward_crash_remaining": 1.0, "gamma": 0.99, "gae_lambda": 0.95}
    assert rec["train"]["overrides"] == small | {"reward_crash_remaining": 1.0}
    hp = rec["train"]["hyperparameters"]
    assert (hp["n_steps"], hp["batch_size"], hp["gamma"]) == (8, 48, 0.99)
    assert json.loads((tmp_path / "a.json").read_text())["train"]["defaults"] == rec["train"]["defaults"]
    with pytest.warns(UserWarning, match="reward_crash_remaining=0.0 with collision='fail' on 'comparison'"):
        rec = train("pursuers", "comparison", "ppo", 48, 0, str(tmp_path / "b"),
                    overrides=small | {"reward_crash_remaining": 0.0},
                    hyper={"n_steps": 8, "batch_size": 48, "gamma": 0.9}, **common)
    assert rec["config"]["reward_crash_remaining"] == 0.0 and rec["train"]["hyperparameters"]["gamma"] == 0.9
    assert rec["train"]["defaults"] == {"gae_lambda": 0.95}
    # a run made without the term (as every one before issue 25) resumes only with it set back to 0
    with pytest.raises(ValueError, match=r"differences \(checkpoint -> this run\): config.reward_crash_remaining: "
                                         r"0.0 -> 1.0"):
        train("pursuers", "comparison", "ppo", 96, 0, str(tmp_path / "b"), overrides=dict(small), resume=True,
              hyper={"n_steps": 8, "batch_size": 48}, **common)


def test_cli_passes_the_flags(tmp_path, capsys):
    from baselines.learn.train import main

    out = tmp_path / "c"
    assert main(["--team", "pursuers", "--scenario", "comparison", "--timesteps", "48", "--n-envs", "1",
                 "--eval-every", "0", "--eval-episodes", "1", "--save-every", "0", "--no-progress",
                 "--set", "max_cycles=40", "--gamma", "0.97", "--gae-lambda", "0.9", "--n-steps", "8",
                 "--batch-size", "48", "--out", str(out)]) == 0
    hp = json.loads((tmp_path / "c.json").read_text())["train"]["hyperparameters"]
    assert (hp["gamma"], hp["gae_lambda"], hp["n_steps"], hp["batch_size"]) == (0.97, 0.9, 8, 48)
    with pytest.raises(SystemExit):
        main(["--team", "pursuers", "--scenario", "comparison", "--gamma", "0", "--out", str(out)])
    assert "--gamma must be a number in (0, 1], got 0.0" in capsys.readouterr().err


def test_curriculum_uses_one_gamma_also_for_the_shaping(tmp_path, monkeypatch):
    import baselines.learn.sb3.curriculum as C

    real = C.auv_hunt_env.make_scenario
    monkeypatch.setattr(C.auv_hunt_env, "make_scenario", lambda name, **kw: real(name, max_cycles=30, **kw))
    common = dict(timesteps=200, eval_every=200, eval_episodes=1, slots=8, progress=False, net_arch=(16,))
    rec = C.train_curriculum(str(tmp_path / "a"), stages=("cur1_open50",), hyper={"gamma": 0.995}, **common)
    hp = rec["train"]["hyperparameters"]
    assert (hp["gamma"], hp["gae_lambda"], hp["n_steps"], hp["batch_size"]) == (0.995, 0.95, 512, 512)
    assert rec["config"]["shaping_gamma"] == 0.995 and rec["config"]["reward_encircle"] != 0
    assert real("cur1_open50").shaping_gamma == 0.99  # the stage's own value, replaced in the run
    rec = C.train_curriculum(str(tmp_path / "b"), stages=("comparison",), **common)
    assert rec["config"]["reward_crash_remaining"] == 1.0  # a paper scenario as a stage: trap-free
    assert rec["train"]["hyperparameters"]["gamma"] == 0.99  # max_cycles 30 here
