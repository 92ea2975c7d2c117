"""`register_scenario`: a scenario beside the paper's, by name everywhere (make_scenario, parallel_env, the
benchmark) and as its PettingZoo ids; clear errors for bad or taken names and bad factories."""

from __future__ import annotations

import pytest

import auv_hunt_env
from auv_hunt_env import HuntConfig, make_scenario, register_scenario
from auv_hunt_env.scenarios import SCENARIOS, TRAINING_SCENARIOS


@pytest.fixture
def cleanup():
    """Forget the scenarios a test registers (the registries are module-level)."""
    names: list[str] = []
    yield names
    for name in names:
        SCENARIOS.pop(name, None)
        TRAINING_SCENARIOS.pop(name, None)
        auv_hunt_env.REGISTRY_IDS.pop(name, None)


def test_register_a_factory_and_use_it_by_name(cleanup):
    def narrow(**overrides):
        """comparison in an 80 m square"""
        return make_scenario("comparison", area_size=80.0, n_obstacles=(2, 3), **overrides)

    cleanup.append("test_narrow")
    register_scenario("test_narrow", narrow)
    cfg = make_scenario("test_narrow", max_cycles=50)
    assert (cfg.area_size, cfg.max_cycles, cfg.scenario) == (80.0, 50, "test_narrow")
    env = auv_hunt_env.parallel_env("test_narrow", max_cycles=5)
    env.reset(seed=0)
    assert env.config.scenario == "test_narrow" and "test_narrow" in SCENARIOS
    assert auv_hunt_env.REGISTRY_IDS["test_narrow"] == "auv_hunt/test_narrow-v0"
    pettingzoo = pytest.importorskip("pettingzoo")
    if hasattr(pettingzoo, "make"):
        assert pettingzoo.make("parallel", "auv_hunt/test_narrow-v0", max_cycles=7).config.max_cycles == 7
        assert pettingzoo.make("aec", "auv_hunt/test_narrow-v0").unwrapped.config.area_size == 80.0
    with pytest.raises(ValueError, match="capture_count"):
        make_scenario("test_narrow", capture_count=0)  # overrides validated like any HuntConfig


def test_register_a_config_as_a_training_task(cleanup):
    cleanup.append("test_tiny")
    register_scenario("test_tiny", HuntConfig(n_auvs=3, n_targets=1, area_size=40.0, n_obstacles=0, capture_count=3),
                      training=True)
    assert "test_tiny" in TRAINING_SCENARIOS and "test_tiny" not in SCENARIOS
    cfg = make_scenario("test_tiny", n_rays=8)
    assert (cfg.n_auvs, cfg.n_rays, cfg.scenario) == (3, 8, "test_tiny")


@pytest.mark.parametrize("name", ["", "Big", "has-dash", "1st", "with space", None, "a/b"])
def test_bad_names(name):
    with pytest.raises(ValueError, match="scenario name must be lowercase"):
        register_scenario(name, HuntConfig())


@pytest.mark.parametrize("name", ["comparison", "hunt_corners", "cur5_comparison"])
def test_taken_names(name):
    with pytest.raises(ValueError, match=f"scenario '{name}' is already registered"):
        register_scenario(name, HuntConfig())


@pytest.mark.parametrize("factory, match", [
    ("comparison", "factory must be a callable"),
    (lambda **o: {"n_auvs": 4}, "must return a HuntConfig, got dict"),
    (lambda **o: HuntConfig(n_auvs=0), "n_auvs"),
])
def test_bad_factories_are_refused_at_registration(factory, match):
    before = set(SCENARIOS), dict(auv_hunt_env.REGISTRY_IDS)
    with pytest.raises(ValueError, match=f"^scenario 'test_bad': .*{match}"):
        register_scenario("test_bad", factory)
    assert (set(SCENARIOS), auv_hunt_env.REGISTRY_IDS) == before


def test_a_factory_without_overrides_fails_in_one_line(cleanup):
    cleanup.append("test_fixed")
    register_scenario("test_fixed", lambda: HuntConfig())
    assert make_scenario("test_fixed").scenario == "test_fixed"
    with pytest.raises(ValueError, match="^scenario 'test_fixed': .*max_cycles"):
        make_scenario("test_fixed", max_cycles=5)
