"""Smoke and behaviour tests of the Stable-Baselines3 adapter, learned policy and training script."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

torch = pytest.importorskip("torch")
sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO  # noqa: E402

import auv_hunt_env  # noqa: E402
from baselines.learn.sb3 import ChasePolicy, HuntStatsCallback, LearnedPolicy, make_vec_env  # noqa: E402
from baselines.learn.sb3.training import build_config, parse_overrides, train  # noqa: E402

torch.set_num_threads(1)
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

SHORT = dict(max_cycles=40)  # short episodes so a few thousand steps see many ends


def _ppo(venv, seed=0, **kw):
    return PPO("MlpPolicy", venv, n_steps=kw.pop("n_steps", 64), batch_size=kw.pop("batch_size", 64), n_epochs=2,
               seed=seed, device="cpu", **kw)


# adapter -----------------------------------------------------------------------------------------


def test_slots_and_spaces():
    venv = make_vec_env("comparison", n_envs=2, seed=0)
    env = auv_hunt_env.parallel_env("comparison")
    assert venv.num_envs == 2 * 6
    assert venv.observation_space == env.observation_space("auv_0")
    assert venv.action_space == env.action_space("auv_0")
    obs = venv.reset()
    assert obs.shape == (12, env.observation_space("auv_0").shape[0])
    ref, _ = env.reset(seed=1)  # copy 1 is seeded with seed + 1
    np.testing.assert_array_equal(obs[6:], np.stack([ref[f"auv_{i}"] for i in range(6)]))
    venv.close()


def test_bad_arguments():
    with pytest.raises(ValueError, match="opponent"):
        make_vec_env("comparison", team="targets")
    with pytest.raises(ValueError, match="team"):
        make_vec_env("comparison", team="ghosts")
    with pytest.raises(ValueError, match="vec_cls"):
        make_vec_env("comparison", vec_cls="threads")
    with pytest.raises(ValueError, match="n_envs"):
        make_vec_env("comparison", n_envs=0)
    with pytest.raises(ValueError, match="capture_count"):
        make_vec_env("comparison", capture_count=0)
    with pytest.raises(ValueError, match="unknown HuntConfig field"):
        parse_overrides(["speed_of_light=3"])
    with pytest.raises(ValueError, match="FIELD=VALUE"):
        parse_overrides(["collision"])
    assert parse_overrides(["collision=penalty", "n_obstacles=(1, 2)"]) == {"collision": "penalty",
                                                                            "n_obstacles": (1, 2)}
    with pytest.raises(ValueError, match="scenario"):
        build_config("nowhere", "pursuers")
    with pytest.raises(ValueError, match="learners is fixed by --team"):
        build_config("hunt_small", "pursuers", parse_overrides(["learners='all'"]))


def test_masking_under_agent_death():
    """breakdown scenario, AUV 2 breaks at 1 s (step 2); episode truncated at step 6."""
    venv = make_vec_env("breakdown", n_envs=1, seed=3, breakdowns=((2, 1.0),), max_cycles=6)
    k, zeros = 6, np.zeros((6, 2), np.float32)
    obs = venv.reset()
    assert np.abs(obs[2]).sum() > 0
    _, r1, d, inf = venv.step(zeros)
    assert not d.any() and all(i == {} for i in inf)
    obs, r2, d, inf = venv.step(zeros)  # t = 1 s: the breakdown
    assert d.tolist() == [False, False, True, False, False, False]
    assert np.abs(inf[2]["terminal_observation"]).sum() > 0 and inf[2]["TimeLimit.truncated"] is False
    assert inf[2]["episode"]["l"] == 2 and inf[2]["episode"]["r"] == pytest.approx(float(r1[2]) + float(r2[2]))
    assert "episode" not in inf[0] and np.all(obs[2] == 0)
    for _step in (3, 4, 5):
        obs, r, d, inf = venv.step(zeros)
        assert np.all(obs[2] == 0) and r[2] == 0.0 and not d[2] and inf[2] == {"masked": True}
        assert not d.any()
    obs, r, d, inf = venv.step(zeros)  # step 6: truncated for everyone, the copy resets
    assert d.all()
    for i in range(k):
        if i == 2:
            assert inf[i]["masked"] and "episode" not in inf[i] and not inf[i]["TimeLimit.truncated"]
            assert np.all(inf[i]["terminal_observation"] == 0)
        else:
            assert inf[i]["TimeLimit.truncated"] is True and inf[i]["episode"]["l"] == 6
            assert np.abs(inf[i]["terminal_observation"]).sum() > 0
    assert sum("hunt_episode" in i for i in inf) == 1 and inf[0]["hunt_episode"]["breakdowns"] == 1
    assert np.abs(obs[2]).sum() > 0  # the slot is live again in the new episode
    obs, r, d, inf = venv.step(zeros)
    assert not d.any() and inf[2] == {}
    venv.close()


def test_episode_accounting_in_ppo():
    """SB3 counts one episode per slot per env episode (masked stretches are not counted)."""
    venv = make_vec_env("breakdown", n_envs=1, seed=0, breakdowns=((2, 1.0), (4, 2.0)), max_cycles=32)
    cb = HuntStatsCallback()
    model = _ppo(venv, n_steps=64).learn(64, callback=cb)
    assert cb.n_episodes == 2  # two env episodes of 32 steps
    lens = sorted(e["l"] for e in model.ep_info_buffer)
    assert lens == [2, 2, 4, 4] + [32] * 8
    venv.close()


@pytest.mark.parametrize("team,scenario", [("pursuers", "comparison"), ("pursuers", "breakdown"),
                                           ("targets", "comparison")])
def test_ppo_smoke(team, scenario):
    cfg = auv_hunt_env.make_scenario(scenario, **SHORT)
    opp = ChasePolicy(cfg) if team == "targets" else None
    venv = make_vec_env(cfg, team=team, n_envs=2, seed=0, opponent=opp)
    cb = HuntStatsCallback()
    model = _ppo(venv).learn(2048 if team == "pursuers" else 512, callback=cb)
    assert model.num_timesteps >= 512 and cb.n_episodes > 0 and len(model.ep_info_buffer) > 0
    assert all(e["l"] <= 40 for e in model.ep_info_buffer)
    venv.close()


def test_targets_with_registered_ipf():
    baselines = pytest.importorskip("baselines")
    try:
        baselines.make("ipf", config=auv_hunt_env.make_scenario("pso_comparison"))
    except (ImportError, ValueError) as e:  # pragma: no cover - before IPF exists
        pytest.skip(f"ipf unavailable: {e}")
    venv = make_vec_env("pso_comparison", team="targets", n_envs=1, seed=0, opponent="ipf", max_cycles=20)
    venv.reset()
    for _ in range(20):  # the target starts >= 20 m from every AUV: no capture within 10 s
        obs, r, d, inf = venv.step(np.zeros((1, 2), np.float32))
    assert d[0] and inf[0]["episode"]["l"] == 20 and inf[0]["TimeLimit.truncated"] is True
    assert inf[0]["hunt_episode"]["success"] is False and obs.shape == (1, venv.observation_space.shape[0])
    venv.close()


def _curve(seed, vec_cls=None):
    venv = make_vec_env("comparison", n_envs=2, seed=123, vec_cls=vec_cls, **SHORT)
    model = _ppo(venv, seed=seed)
    rewards = []

    from stable_baselines3.common.callbacks import BaseCallback

    class Rec(BaseCallback):
        def _on_rollout_end(self):
            rewards.append([e["r"] for e in self.model.ep_info_buffer])

        def _on_step(self):
            return True

    model.learn(64 * 12 * 3, callback=Rec())
    params = torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach().numpy().copy()
    venv.close()
    return rewards, params


def test_determinism_same_seed():
    r1, p1 = _curve(0)
    r2, p2 = _curve(0)
    assert r1 == r2 and len(r1[-1]) > 0
    np.testing.assert_array_equal(p1, p2)
    r3, p3 = _curve(1)
    assert not np.array_equal(p1, p3)


def test_subprocess_matches_in_process():
    acts = np.random.default_rng(0).uniform(-1, 1, (30, 12, 2)).astype(np.float32)
    out = {}
    for vc in (None, "subproc"):
        venv = make_vec_env("breakdown", n_envs=2, seed=5, vec_cls=vc, breakdowns=((1, 2.0),), max_cycles=12)
        obs = [venv.reset()]
        rews, dones = [], []
        for a in acts:
            o, r, d, _ = venv.step(a)
            obs.append(o)
            rews.append(r)
            dones.append(d)
        assert venv.get_attr("config")[0].max_cycles == 12
        venv.close()
        out[vc] = (np.array(obs), np.array(rews), np.array(dones))
    for x, y in zip(out[None], out["subproc"], strict=True):
        np.testing.assert_array_equal(x, y)
    assert out[None][2].any()


def test_subprocess_ppo_trains():
    venv = make_vec_env("comparison", n_envs=2, seed=0, vec_cls="subproc", **SHORT)
    model = _ppo(venv).learn(768)
    assert model.num_timesteps == 768 and len(model.ep_info_buffer) > 0
    venv.close()


def test_supersuit_tutorial_path():
    """PettingZoo's SB3 tutorial path, as written there: the env's infos[agent]["episode"] carries
    SB3's "r" and "l", so ep_rew_mean / ep_len_mean come from it directly."""
    ss = pytest.importorskip("supersuit")

    env = auv_hunt_env.parallel_env("comparison", **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        venv = ss.pettingzoo_env_to_vec_env_v1(env)
        venv = ss.concat_vec_envs_v1(venv, 2, num_cpus=0, base_class="stable_baselines3")
        model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, device="cpu")  # no seed: SuperSuit
        model.learn(768)  # 3.11's ConcatVecEnv has no seed()
    assert model.num_timesteps >= 768 and len(model.ep_info_buffer) > 0
    assert all(e["l"] <= 40 and np.isfinite(e["r"]) and "success" in e for e in model.ep_info_buffer)
    venv.close()


# learned policy + training --------------------------------------------------------------------------


def test_learned_policy_round_trip(tmp_path):
    venv = make_vec_env("comparison", n_envs=1, seed=0, **SHORT)
    model = _ppo(venv).learn(64)
    from baselines.learn.sb3 import save_model

    save_model(model, tmp_path / "m.zip", venv.config)
    pol = LearnedPolicy.load(tmp_path / "m")
    env = auv_hunt_env.parallel_env("comparison")
    obs, _ = env.reset(seed=4)
    acts = pol.act(obs)
    ref, _ = model.predict(np.stack([obs[a] for a in env.agents]), deterministic=True)
    assert list(acts) == env.agents
    np.testing.assert_array_equal(np.stack([acts[a] for a in env.agents]), ref)
    env.step(acts)
    with pytest.raises(ValueError, match="observations"):
        pol.act({"target_0": np.zeros(5, np.float32)})
    baselines = pytest.importorskip("baselines")
    pol2 = baselines.make("ppo", config=env.config, path=str(tmp_path / "m.zip"))
    np.testing.assert_array_equal(np.stack(list(pol2.act(obs).values())), ref)
    # as the pursuers' policy of a targets env
    tenv = auv_hunt_env.parallel_env("comparison", learners="targets", pursuer_policy=pol, **SHORT)
    tenv.reset(seed=0)
    tenv.step({a: np.zeros(2) for a in tenv.agents})
    venv.close()


def test_train_resume_and_files(tmp_path):
    out = str(tmp_path / "run")
    kw = dict(team="pursuers", scenario="hunt_small", algo="ppo", seed=0, out=out, n_envs=1, eval_episodes=1,
              overrides={"max_cycles": 30}, progress=False)
    rec = train(timesteps=2000, eval_every=0, **kw)
    assert rec["timesteps_done"] == 4096  # one PPO rollout: 1024 steps x 4 slots
    files = {p.name for p in tmp_path.iterdir()}
    assert {"run.zip", "run.json", "run_curve.png"} <= files
    meta = json.loads((tmp_path / "run.json").read_text())
    assert meta["config"]["max_cycles"] == 30 and meta["train"]["algo"] == "ppo"
    first = meta["timesteps_done"]
    rec2 = train(timesteps=first + 1, eval_every=0, resume=True, trust_model_code=True, **kw)
    assert rec2["timesteps_done"] > first and len(rec2["history"]) == 2
    assert [h["timesteps"] for h in rec2["history"]] == [first, rec2["timesteps_done"]]
    LearnedPolicy.load(out)  # the checkpoint still loads
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_evaluate_applies_set_on_top_of_the_models_config(tmp_path, capsys):
    """`train.py --evaluate MODEL --set FIELD=VALUE` evaluates under that field (it was silently ignored), and the
    eval record names it."""
    import shutil
    from pathlib import Path

    from baselines.learn.train import main

    models = Path(__file__).resolve().parents[1] / "models"
    for ext in ("zip", "json"):
        shutil.copy(models / f"ppo_targets_evade_small.{ext}", tmp_path / f"m.{ext}")
    main(["--evaluate", str(tmp_path / "m"), "--against", "ipf", "--eval-episodes", "2", "--set", "max_cycles=6"])
    rec = json.loads((tmp_path / "m_eval.json").read_text())
    assert rec["overrides"] == {"max_cycles": "6"}
    assert all(r["hunting_time_s"] <= 6 * 0.5 for r in rec["results"].values())
    with pytest.raises(SystemExit):
        main(["--evaluate", str(tmp_path / "m"), "--set", "max_cycles=-1"])
    assert "max_cycles" in capsys.readouterr().err
