"""The egocentric feature extractor (`baselines.learn.sb3.features`): geometry against the decoded observation, and
its safe loading."""

from __future__ import annotations

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import auv_hunt_env  # noqa: E402
import baselines  # noqa: E402
from auv_hunt_env import ObservationLayout  # noqa: E402
from baselines.learn.sb3.features import HuntFeatures, layout_kwargs, policy_kwargs  # noqa: E402


@pytest.fixture(scope="module")
def scene():
    """Observations of `cur5_comparison` after 500 IPF steps (targets found, part of the map explored)."""
    cfg = auv_hunt_env.make_scenario("cur5_comparison")
    env = auv_hunt_env.parallel_env(cfg)
    obs, _ = env.reset(seed=4)
    pol = baselines.make("ipf", config=cfg)
    pol.reset(seed=4)
    for _ in range(500):
        obs, *_ = env.step(pol.act(obs))
    x = np.stack([obs[a] for a in env.agents])
    f = HuntFeatures(env.observation_space("auv_0"), **layout_kwargs(cfg))
    return cfg, x, f, f(torch.as_tensor(x)).numpy()


def _offsets(f: HuntFeatures) -> dict[str, int]:
    """Start of each feature group in the output (the order of `forward`)."""
    own = 5 + 2 * f.n_rays + 7
    return {"targets": own, "mates": own + 17 * f.n_t, "map": own + 17 * f.n_t + f.n_m * (10 + 3 * f.n_t)}


def test_features_match_the_geometry(scene):
    cfg, x, f, y = scene
    phys = ObservationLayout("pursuers", cfg).physical(x)
    o = _offsets(f)
    assert y.shape == (len(x), f.features_dim) and np.isfinite(y).all()
    tg, mates = phys["targets"], phys["teammates"]
    active = (tg["found"] > 0.5) & (tg["caught"] < 0.5) & (tg["present"] > 0.5)
    assert active.any(), "the scene should have a free target in sight"
    for i in range(len(x)):
        for j in range(f.n_t):
            row = y[i, o["targets"] + 17 * j: o["targets"] + 17 * (j + 1)]
            assert row[2] == float(active[i, j])
            if not active[i, j]:
                assert np.all(row[2:] == 0)
                continue
            off = np.array([tg["dx"][i, j], tg["dy"][i, j]])
            d = np.linalg.norm(off)
            assert np.allclose(row[6:8], np.clip(off / 30, -1, 1), atol=1e-5)
            assert np.allclose(row[8:10], off / (d + 1e-6), atol=1e-5)
            assert row[10] == pytest.approx(min(d / 60, 1), abs=1e-5)
            # teammates nearer to the target than this AUV (a soft count with a 1 m transition)
            real = (mates["working"][i] > 0.5) & (mates["present"][i] > 0.5)
            md = np.hypot(off[0] - mates["dx"][i], off[1] - mates["dy"][i])
            soft = np.sum(real / (1 + np.exp(-(d - md))))
            assert row[11] == pytest.approx(soft / 4, abs=1e-4)
        # teammates come nearest first, with their distance
        real = (mates["working"][i] > 0.5) & (mates["present"][i] > 0.5)
        dist = np.sort(np.hypot(mates["dx"][i], mates["dy"][i])[real])
        width = 10 + 3 * f.n_t
        got = y[i, o["mates"] + 7: o["mates"] + 7 + width * len(dist): width] * 60
        assert np.allclose(got, np.minimum(dist, 60), atol=1e-3)
        assert np.all(y[i, o["mates"] + width * len(dist): o["map"]] == 0)  # padding and absent rows


def test_sonar_features(scene):
    """Closeness per ray, the repulsion vectors and the nearest hit, from the rays in metres."""
    cfg, x, f, y = scene
    ray_m = ObservationLayout("pursuers", cfg).physical(x)["sonar"]
    n = cfg.n_rays
    dirs = np.stack([np.cos(2 * np.pi * np.arange(n) / n), np.sin(2 * np.pi * np.arange(n) / n)], 1)
    got = y[:, 5 + n: 5 + 2 * n + 7]
    assert np.allclose(got[:, :n], np.exp(-ray_m / 2), atol=1e-5)
    assert np.allclose(got[:, n:n + 2], -np.exp(-ray_m / 2) @ dirs, atol=1e-4)
    assert np.allclose(got[:, n + 2:n + 4], -np.exp(-ray_m / 5) @ dirs, atol=1e-4)
    assert np.allclose(got[:, n + 4], np.exp(-ray_m.min(1)), atol=1e-5)
    assert np.allclose(got[:, n + 5:], dirs[ray_m.argmin(1)], atol=1e-6)


def test_nearest_unexplored_cell(scene):
    """The map group's nearest unexplored cell (explored < 75 %) is the brute-force nearest cell centre."""
    cfg, x, f, y = scene
    phys = ObservationLayout("pursuers", cfg).physical(x)
    k, cell = cfg.map_cells, cfg.area_size / cfg.map_cells
    iy, ix = np.divmod(np.arange(k * k), k)
    centres = np.stack([ix + 0.5, iy + 0.5], 1) * cell
    start = _offsets(f)["map"] + 1 + 3 * 4  # after the coverage and the three scales of the whole map
    for i in range(len(x)):
        open_cells = (1 - phys["explored"][i].ravel()) > 0.25
        rel = centres[open_cells] - phys["position"][i]
        near = rel[np.argmin(np.linalg.norm(rel, axis=1))]
        assert np.allclose(y[i, start:start + 2], near / np.linalg.norm(near), atol=1e-4)
        assert y[i, start + 2] == pytest.approx(np.linalg.norm(near) / cfg.area_size, abs=1e-5)


def test_wrong_observation_size_is_refused():
    cfg = auv_hunt_env.make_scenario("comparison")
    env = auv_hunt_env.parallel_env(cfg)
    with pytest.raises(ValueError, match="observation_space: HuntFeatures.*expects 211 floats"):
        HuntFeatures(env.observation_space("auv_0"), **layout_kwargs(auv_hunt_env.make_scenario("cur5_comparison")))


def test_new_policy_builds_the_extractor_for_a_scenario_name():
    from baselines.learn.sb3 import imitation as I

    cfg = auv_hunt_env.make_scenario("cur5_comparison")
    policy = I.new_policy("cur5_comparison", net_arch=(8,), features=True)
    assert isinstance(policy.features_extractor, HuntFeatures)
    assert policy.features_extractor.json_kwargs() == layout_kwargs(cfg)


def test_feature_policy_loads_safely_and_acts_the_same(tmp_path):
    """A model with the extractor round-trips through the weights-only loader; a json naming an unknown
    extractor or odd kwargs is refused by field."""
    from stable_baselines3 import PPO

    from baselines.identity import config_json
    from baselines.learn.sb3 import LearnedPolicy, make_vec_env
    from baselines.learn.sb3.safe_load import network_json

    cfg = auv_hunt_env.make_scenario("cur5_comparison", max_cycles=20)
    venv = make_vec_env(cfg, n_envs=1)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0, device="cpu",
                policy_kwargs=dict(net_arch=[8], **policy_kwargs(cfg))).learn(32)
    model.save(tmp_path / "m.zip")
    meta = {"config": config_json(venv.config), "policy": network_json(model.policy),
            "train": {"algo": "ppo", "team": "pursuers"}}
    assert meta["policy"]["features_extractor"] == {"name": "hunt_features", "kwargs": layout_kwargs(cfg)}
    (tmp_path / "m.json").write_text(json.dumps(meta))
    safe = LearnedPolicy.load(tmp_path / "m.zip")
    obs = venv.reset()
    assert np.array_equal(safe.model.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    for block, field in (({"name": "os.system", "kwargs": {}}, "features_extractor must be"),
                         ({"name": "hunt_features", "kwargs": {**meta["policy"]["features_extractor"]["kwargs"],
                                                               "n_rays": "16"}}, "kwargs.n_rays must be a int")):
        bad = json.loads(json.dumps(meta))
        bad["policy"]["features_extractor"] = block
        (tmp_path / "m.json").write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=field):
            LearnedPolicy.load(tmp_path / "m.zip")


def test_a_model_pickled_before_the_move_loads_fully():
    """models/ppo_pursuers_comparison.zip pickled `baselines.sb3.features.HuntFeatures` (the package's old path):
    the trusted full load still finds it, and acts as the safe load does."""
    from baselines.learn.sb3 import LearnedPolicy

    path = "models/ppo_pursuers_comparison.zip"
    env = auv_hunt_env.parallel_env("comparison")
    full = LearnedPolicy.load(path, trust_model_code=True, config=env.config)
    safe = LearnedPolicy.load(path, config=env.config)
    assert type(full.model.policy.features_extractor) is HuntFeatures
    obs, _ = env.reset(seed=0)
    a, b = full.act(obs), safe.act(obs)
    np.testing.assert_array_equal(np.stack([a[k] for k in sorted(a)]), np.stack([b[k] for k in sorted(b)]))
