"""Issue 14: padded observations, shaping rewards, the curriculum, imitation, model fitting, bench --targets."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import auv_hunt_env
import baselines
from auv_hunt_env.rewards import encircle_potential
from baselines.learn.spaces import team_spaces
from baselines.policies.rollout import rollout

# the spaces a model must fit ------------------------------------------------------------------------

@pytest.mark.parametrize("kw", [{}, {"action_type": "discrete"}, {"obs_max_auvs": 8, "obs_max_targets": 3},
                                {"learners": "targets"}])
def test_team_spaces_are_the_envs(kw):
    cfg = auv_hunt_env.make_scenario("two_targets", **kw)
    env = auv_hunt_env.parallel_env(cfg.replace(learners="all"))
    for team, agent in (("pursuers", "auv_0"), ("targets", "target_0")):
        obs, act = team_spaces(cfg, team)
        assert obs == env.observation_space(agent) and act == env.action_space(agent)
        assert obs.dtype == np.float32 and type(act) is type(env.action_space(agent))


# padded observations ----------------------------------------------------------------------------


def test_padded_layout_parts_and_pad():
    cfg = auv_hunt_env.make_scenario("pso_comparison")  # 4 AUVs, 1 target
    pcfg = cfg.replace(obs_max_auvs=6, obs_max_targets=2)
    lay, base = auv_hunt_env.ObservationLayout("pursuers", pcfg), auv_hunt_env.ObservationLayout("pursuers", cfg)
    assert lay.padded and not base.padded and lay.base.size == base.size
    assert lay.parts["targets"][1] == (2, 8) and lay.parts["teammates"][1] == (5, 6)
    assert lay.size == auv_hunt_env.ObservationLayout("pursuers", auv_hunt_env.make_scenario(
        "comparison", obs_max_auvs=6, obs_max_targets=2)).size  # one size from 4 AUVs / 1 target to comparison
    env = auv_hunt_env.parallel_env(pcfg)
    obs, _ = env.reset(seed=0)
    ph = lay.physical(obs["auv_1"])
    assert ph["targets"]["present"].tolist() == [1.0, 0.0]
    assert ph["teammates"]["present"].tolist() == [1, 1, 1, 0, 0]
    assert np.all(lay.decode(obs["auv_1"])["teammates"][3:] == 0)
    assert env.observation_space("auv_0").contains(obs["auv_0"])
    t = auv_hunt_env.ObservationLayout("targets", pcfg)
    assert t.parts["pursuers"][1] == (6, 6)
    batch = np.stack([obs["auv_0"], obs["auv_1"]])
    assert lay.decode(batch)["targets"].shape == (2, 2, 8)


def test_padding_validation():
    with pytest.raises(ValueError, match="obs_max_auvs"):
        auv_hunt_env.make_scenario("comparison", obs_max_auvs=5)
    with pytest.raises(ValueError, match="obs_max_targets"):
        auv_hunt_env.make_scenario("comparison", obs_max_targets=1)


@pytest.mark.parametrize("name", ["ipf", "pso", "chase"])
def test_scripted_controllers_decide_the_same_with_padding(name):
    cfg = auv_hunt_env.make_scenario("comparison", max_cycles=150)
    pcfg = cfg.replace(obs_max_auvs=8, obs_max_targets=3)
    e1, e2 = auv_hunt_env.parallel_env(cfg), auv_hunt_env.parallel_env(pcfg)
    p1, p2 = baselines.make(name, config=cfg), baselines.make(name, config=pcfg)
    o1, _ = e1.reset(seed=5)
    o2, _ = e2.reset(seed=5)
    p1.reset(seed=5)
    p2.reset(seed=5)
    lay = e2.observation_layout()
    while e1.agents:
        a1, a2 = p1.act(o1), p2.act(o2)
        assert a1.keys() == a2.keys() and all(np.array_equal(a1[k], a2[k]) for k in a1)
        assert all(np.array_equal(lay.pad(o1[k]), o2[k]) for k in o1)
        o1, o2 = e1.step(a1)[0], e2.step(a2)[0]


def test_padded_targets_team_observations():
    cfg = auv_hunt_env.make_scenario("comparison", max_cycles=20, learners="targets", obs_max_auvs=8)
    env = auv_hunt_env.parallel_env(cfg, pursuer_policy=baselines.make("ipf", config=cfg))
    obs, _ = env.reset(seed=1)
    assert obs["target_0"].shape == env.observation_space("target_0").shape == (4 + 16 + 8 * 6 + 1,)
    assert env.observation_layout("targets").physical(obs["target_0"])["pursuers"]["present"].tolist() == \
        [1] * 6 + [0] * 2


# rewards ---------------------------------------------------------------------------------------


def test_default_reward_terms_unchanged():
    env = auv_hunt_env.parallel_env("comparison")
    env.reset(seed=0)
    _, _, _, _, infos = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert set(infos["auv_0"]["reward_terms"]) == {"capture", "detection", "explore", "time", "collision", "approach"}


def _crash_env(**over):
    cfg = auv_hunt_env.make_scenario("one_target", auv_starts=((1.2, 12.0), (44.0, 12.0), (54.0, 12.0), (64.0, 12.0)),
                                     max_cycles=100, **over)
    return auv_hunt_env.parallel_env(cfg)


def test_crash_is_charged_the_remaining_time():
    env = _crash_env(reward_crash_remaining=1.0)
    env.reset(seed=0)
    while env.agents:
        _, rew, term, _, infos = env.step({a: np.array([-1.0 if a == "auv_0" else 0.0, 0.0], np.float32)
                                           for a in env.agents})
        steps = env.steps
        if not all(term.values()):
            assert infos["auv_1"]["reward_terms"]["crash"] == 0.0
    assert steps < 100  # ended by the contact
    terms = infos["auv_1"]["reward_terms"]
    assert terms["crash"] == pytest.approx(-0.01 * (100 - steps))
    # crashing now is never better than surviving to the time limit without a capture
    assert terms["crash"] + terms["time"] * 1 <= -0.01 * (100 - steps + 1) + 1e-12


def test_encircle_potential_and_telescoping():
    cfg = auv_hunt_env.make_scenario("one_target", reward_encircle=1.0, shaping_gamma=1.0, max_cycles=60,
                                     sensing_range=170.0)
    env = auv_hunt_env.parallel_env(cfg)
    env.reset(seed=0)
    w = env.world
    phi0 = encircle_potential(cfg, w, env.knowledge)
    assert 0 < phi0 < 1
    total = 0.0
    pol = baselines.make("ipf", config=cfg)
    obs, _ = env.reset(seed=0)
    pol.reset(seed=0)
    while env.agents:
        obs, _, term, trunc, infos = env.step(pol.act(obs))
        total += infos["auv_0"]["reward_terms"]["encircle"]
        last_phi = 0.0 if any(term.values()) else encircle_potential(cfg, env.world, env.knowledge)
    assert total == pytest.approx(last_phi - phi0)  # gamma = 1: the shaping sums to Phi(end) - Phi(start)


def test_encircled_target_scores_high():
    class W:  # a minimal world: a target at the origin-ish, four AUVs around it
        auv_working = np.ones(4, bool)
        target_free = np.ones(1, bool)
        target_pos = np.array([[50.0, 50.0]])
        auv_pos = np.array([[53.0, 50.0], [50.0, 53.0], [47.0, 50.0], [50.0, 47.0]])

    class K:
        found = np.ones(1, bool)

    cfg = auv_hunt_env.HuntConfig(reward_encircle=2.0)
    assert encircle_potential(cfg, W, K) == pytest.approx(2.0)
    W.auv_pos = np.array([[53.0, 50.0], [53.0, 51.0], [53.0, 49.0], [54.0, 50.0]])  # all on one side
    assert encircle_potential(cfg, W, K) < 1.2


# curriculum --------------------------------------------------------------------------------------


def test_curriculum_stages_share_one_observation_size():
    sizes = {auv_hunt_env.parallel_env(s).observation_space("auv_0").shape for s in auv_hunt_env.CURRICULUM}
    assert len(sizes) == 1
    last = auv_hunt_env.make_scenario(auv_hunt_env.CURRICULUM[-1])
    ref = auv_hunt_env.make_scenario("comparison")
    keep = ("obs_max_auvs", "obs_max_targets", "reward_encircle", "reward_crash_remaining", "scenario")
    assert last.replace(**{k: getattr(ref, k) for k in keep[:-1]}) == ref  # the benchmark's task and rules


def test_curriculum_trains_advances_and_resumes(tmp_path):
    from baselines.learn.sb3.curriculum import train_curriculum

    out = str(tmp_path / "cur")
    stages = ("cur1_open50", "cur2_obst70")
    over = dict(stage_timesteps=600, eval_every=400, eval_episodes=1, slots=8, progress=False, net_arch=(16,))
    import baselines.learn.sb3.curriculum as C

    real = C.auv_hunt_env.make_scenario
    C.auv_hunt_env.make_scenario = lambda name, **kw: real(name, max_cycles=30, **kw)
    try:
        rec = train_curriculum(out, stages=stages, timesteps=900, **over)
        assert [h["stage"] for h in rec["history"]][0] == "cur1_open50" and rec["curriculum"]["stage"] == 1
        first = rec["timesteps_done"]
        rec2 = train_curriculum(out, stages=stages, timesteps=1600, resume=True, **over)
    finally:
        C.auv_hunt_env.make_scenario = real
    assert rec2["timesteps_done"] > first and rec2["history"][: len(rec["history"])] == rec["history"]
    assert (tmp_path / "cur_curve.png").exists()
    saved = json.loads((tmp_path / "cur.json").read_text())
    assert saved["config"]["obs_max_auvs"] == 6


# imitation -------------------------------------------------------------------------------------


def test_bc_and_dagger_mlp_and_recurrent():
    from baselines.learn.sb3 import imitation as I

    over = {"max_cycles": 40}
    demos = I.collect("cur1_open50", 2, workers=1, overrides=over)
    assert demos["obs"].shape[1] == 211 and len(demos["act"]) == len(demos["obs"]) and set(demos["episode"]) == {0, 1}
    assert demos["seeds"] == [I.DEMO_SEED, I.DEMO_SEED + 1]
    cfg = auv_hunt_env.make_scenario("cur1_open50")
    for recurrent in (False, True):
        pol = I.new_policy(cfg, recurrent=recurrent, net_arch=(32,), lstm=16)
        h = I.bc_train(pol, demos, epochs=3, batch_size=64, seq_len=8, lr=3e-3,
                       value_targets=I.discounted_returns(demos))
        assert h["train_mse"][-1] < h["train_mse"][0]
        more = I.collect("cur1_open50", 1, seed=I.DEMO_SEED + 7, workers=1, learner=I.policy_state(pol),
                         overrides=over)
        assert len(more["obs"]) == 4 * 40 and more["stats"][0]["steps"] == 40


def test_shadow_teacher_is_fed_the_learner_trajectory():
    """DAgger labels are what IPF does after seeing exactly the learner's observations so far."""
    from baselines.learn.sb3 import imitation as I

    over = {"max_cycles": 25}
    cfg = auv_hunt_env.make_scenario("cur1_open50", **over)
    pol = I.new_policy(cfg, net_arch=(8,))
    d = I.collect(cfg, 1, seed=123, workers=1, learner=I.policy_state(pol))
    ipf = baselines.make("ipf", config=cfg.replace(collision="penalty"))
    ipf.reset(seed=123)
    names = [f"auv_{i}" for i in range(4)]
    for t in range(25):
        rows = np.flatnonzero(d["step"] == t)
        labels = ipf.act({names[d["agent"][r]]: d["obs"][r] for r in rows})
        for r in rows:
            assert np.allclose(labels[names[d["agent"][r]]], d["act"][r])


def test_markov_teacher_is_a_function_of_the_observations():
    """`NAME_markov[...]`: the same observations give the same actions whatever came before; the parameters are
    the policy's (validated by it)."""
    from baselines.learn.sb3 import imitation as I

    cfg = auv_hunt_env.make_scenario("cur1_open50")
    teacher = I.make_teacher(I.MARKOV_IPF, cfg)
    assert isinstance(teacher, I.MarkovTeacher) and teacher.policy.params.ring_staging is False
    env = auv_hunt_env.parallel_env(cfg)
    obs0, _ = env.reset(seed=3)
    teacher.reset(seed=3)
    first = teacher.act(obs0)
    obs = obs0
    for _ in range(30):
        obs, *_ = env.step(teacher.act(obs))
    again = teacher.act(obs0)  # after 30 steps of history
    assert all(np.array_equal(first[a], again[a]) for a in first)
    stateful = I.make_teacher("ipf", cfg)
    assert not isinstance(stateful, I.MarkovTeacher)
    with pytest.raises(ValueError, match="ring_staging"):
        I.make_teacher("ipf_markov[ring_staging=3]", cfg)


def test_bc_shuffled_columns_cannot_be_copied():
    """A label that equals two input columns is learnt from them, unless `shuffle_columns` permutes them across
    each batch (the copycat guard): then the validation error stays near the label variance."""
    import torch

    from baselines.learn.sb3 import imitation as I

    cfg = auv_hunt_env.make_scenario("cur1_open50")
    rng = np.random.default_rng(0)
    n = 4000
    obs = rng.uniform(-1, 1, (n, 211)).astype(np.float32)
    demos = {"obs": obs, "act": obs[:, 2:4].copy(), "episode": np.arange(n) // 100, "agent": np.zeros(n, np.int16),
             "step": np.arange(n) % 100}
    errs = {}
    for shuffle in (None, slice(2, 4)):
        torch.manual_seed(0)
        pol = I.new_policy(cfg, net_arch=(64,))
        errs[shuffle is None] = I.bc_train(pol, demos, epochs=8, batch_size=128, lr=3e-3, val_fraction=0.2,
                                           shuffle_columns=shuffle)["val_mse"][-1]
    variance = float(((demos["act"] - demos["act"].mean(0)) ** 2).sum(1).mean())  # about 2/3
    assert errs[True] < 0.1 * variance and errs[False] > 0.8 * variance


# model fitting, bench --targets ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def padded_model(tmp_path_factory):
    from stable_baselines3 import PPO

    from baselines.identity import config_json
    from baselines.learn.sb3 import make_vec_env

    d = tmp_path_factory.mktemp("m")
    cfg = auv_hunt_env.make_scenario("cur1_open50", max_cycles=20)
    venv = make_vec_env(cfg, n_envs=1)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[8])).learn(32)
    model.save(d / "m.zip")
    from baselines.learn.sb3.safe_load import network_json

    (d / "m.json").write_text(json.dumps({"config": config_json(venv.config), "policy": network_json(model.policy),
                                          "train": {"algo": "ppo", "team": "pursuers"}}))
    return d / "m.zip"


def test_padded_model_runs_on_comparison(padded_model):
    cfg = auv_hunt_env.make_scenario("comparison", max_cycles=10)
    pol = baselines.make("ppo", config=cfg, path=str(padded_model))
    env = auv_hunt_env.parallel_env(cfg)
    st = rollout(env, pol, 0).stats
    assert st["steps"] >= 1
    with pytest.raises(ValueError, match="m.zip.*at most 6 AUVs"):
        baselines.make("ppo", config=cfg.replace(n_auvs=7), path=str(padded_model))
    from baselines.bench.spec import PolicySpec, make_targets

    with pytest.raises(ValueError, match="m.zip acts for the pursuers, not the targets"):
        make_targets(PolicySpec("ppo", str(padded_model)), cfg)


def test_benchmark_targets_option(padded_model, tmp_path):
    from baselines.bench import main, parse_args

    with pytest.raises(ValueError, match="--targets: cannot build target policy.*m.*acts for the pursuers"):
        parse_args(["--policies", "ipf", "--targets", f"ppo:{padded_model}"])
    with pytest.raises(ValueError, match="--policies: cannot build.*hunt_corners.*does not fit"):
        parse_args(["--policies", "ppo:models/ppo_pursuers_hunt_corners.zip"])
    res = main(["--policies", "ipf", "--targets", "random", "--episodes", "1", "--workers", "1", "--max-cycles", "30",
                "--out", str(tmp_path / "b"), "--quiet", "--no-figures"])
    assert res["targets"] == "random"


def test_recurrent_learned_policy_keeps_state_per_agent(tmp_path):
    from sb3_contrib import RecurrentPPO

    from baselines.learn.sb3 import LearnedPolicy, make_vec_env

    venv = make_vec_env("cur1_open50", n_envs=1, max_cycles=20)
    model = RecurrentPPO("MlpLstmPolicy", venv, n_steps=8, batch_size=32, seed=0, device="cpu",
                         policy_kwargs=dict(net_arch=[8], lstm_hidden_size=8, enable_critic_lstm=False)).learn(32)
    from baselines.learn.sb3.checkpoint import save_model

    path = save_model(model, tmp_path / "r", venv.config)
    assert json.loads((tmp_path / "r.json").read_text())["train"]["algo"] == "recurrent_ppo"
    pol = baselines.make("recurrent_ppo", config=auv_hunt_env.make_scenario("comparison"), path=str(path))
    assert pol.adapter is not None  # padded model on the unpadded comparison
    st0 = rollout(auv_hunt_env.parallel_env("comparison", max_cycles=5), pol, 0).stats
    assert st0["steps"] == 5
    pol = LearnedPolicy(model)
    env = auv_hunt_env.parallel_env("cur1_open50", max_cycles=20)
    st = rollout(env, pol, 0).stats
    assert st["steps"] == 20 and set(pol.recurrent.states) == {f"auv_{i}" for i in range(4)}
    pol.reset()
    assert not pol.recurrent.states
    assert math.isfinite(st["total_path_length_m"])


def test_square_symmetries_map_observations_of_the_mirrored_world():
    """The observation of a rotated or mirrored world (no obstacles) is the symmetry applied to the original's:
    exactly for positions, velocities, sonar, targets and teammates; the explored fractions only up to the fine
    grid's discretisation at partly seen cells (the fine cells do not split the coarse ones symmetrically). The
    eight maps form a group (rotation^4 and mirror^2 are the identity)."""
    from baselines.learn.sb3.symmetry import MATRICES, Symmetries

    cfg = auv_hunt_env.make_scenario("cur1_open50")
    assert cfg.n_obstacles == 0
    size, c = cfg.area_size, cfg.area_size / 2
    rng = np.random.default_rng(0)
    auvs, tgt = rng.uniform(5, size - 5, (cfg.n_auvs, 2)), np.array([[c + 3.0, c - 2.0]])

    def observe(a, t, m_act):
        env = auv_hunt_env.parallel_env(cfg.replace(auv_starts=tuple(map(tuple, a)),
                                                    target_starts=tuple(map(tuple, t))))
        obs, _ = env.reset(seed=1)
        obs, *_ = env.step({n: np.array([0.6, -0.3], np.float32) @ m_act.T for n in obs})
        return env.observation_layout("pursuers"), obs

    sym = None
    for g, m in enumerate(MATRICES):
        if g == 0:
            lay, base = observe(auvs, tgt, m.astype(np.float32))
            sym = Symmetries(lay)
        lay, obs = observe((auvs - c) @ m.T + c, (tgt - c) @ m.T + c, m.astype(np.float32))
        cells = lay.parts["explored"][0]
        for n in obs:
            mapped, act = sym.apply(base[n][None], np.array([[0.6, -0.3]]), g)
            exact = np.ones(lay.size, bool)
            exact[cells] = False
            assert np.allclose(mapped[0][exact], obs[n][exact], atol=1e-5)
            seen, want = mapped[0][cells], obs[n][cells]
            assert np.abs(seen - want).mean() < 0.1 and np.mean((seen >= 0.95) == (want >= 0.95)) > 0.9
            assert np.allclose(act[0], np.array([0.6, -0.3]) @ m.T)
    p = sym.obs_maps
    identity = np.eye(lay.size)
    assert np.array_equal(np.linalg.matrix_power(p[1], 4), identity) and np.array_equal(p[4] @ p[4], identity)


def test_thin_keeps_every_nth_step_and_every_step_near_an_obstacle():
    from baselines.learn.sb3 import imitation as I

    n = 12
    obs = np.ones((n, 6), np.float32)
    obs[[4, 7], 3] = 0.1  # sonar columns 2:6 normalised by 20 m: a 2 m hit on steps 4 and 7
    demos = {"obs": obs, "act": np.zeros((n, 2), np.float32), "agent": np.zeros(n, np.int16),
             "step": np.arange(n), "reward": np.zeros(n, np.float32), "done": np.zeros(n, bool),
             "episode": np.zeros(n, np.int32), "stats": [{}], "seeds": [5]}
    out = I.thin(demos, 3, slice(2, 6), 20.0)
    assert out["step"].tolist() == [0, 3, 4, 6, 7, 9] and out["seeds"] == [5]
    assert I.thin(demos, 1, slice(2, 6), 20.0)["step"].tolist() == list(range(n))
    with pytest.raises(ValueError, match="stride must be >= 1"):
        I.thin(demos, 0, slice(2, 6), 20.0)


def test_train_curriculum_refuses_bad_options_before_any_work(tmp_path, capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location("train_curriculum", "scripts/train_curriculum.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = str(tmp_path / "m")
    for argv, msg in ((["--demo-stride", "0"], "--demo-stride must be an integer >= 1, got 0"),
                      (["--features"], "--features: stages: the feature extractor needs one area size, got "
                                       "[50.0, 70.0, 90.0, 120.0] m"),
                      (["--gamma", "1.2"], "--gamma must be a number in (0, 1], got 1.2"),  # issue 25's flags
                      (["--n-steps", "0"], "--n-steps must be an integer >= 1, got 0")):
        with pytest.raises(SystemExit):
            mod.main(["--out", out, *argv])
        assert msg in capsys.readouterr().err
    assert not list(tmp_path.glob("m_*"))  # no demonstrations, no log
