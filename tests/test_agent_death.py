"""Actions for agents that are already done are ignored; other extra names raise."""

import numpy as np
import pytest

import auv_hunt_env


def _broken_env():
    env = auv_hunt_env.parallel_env("breakdown", breakdowns=((2, 0.5),), collision="penalty")
    obs, _ = env.reset(seed=0)
    obs, _, term, _, _ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert term["auv_2"] and "auv_2" not in env.agents and "auv_2" in obs
    return env, obs


def test_action_for_a_broken_auv_is_ignored():
    env, obs = _broken_env()
    replay, _ = _broken_env()
    acts = {a: np.full(2, 0.5, np.float32) for a in obs}  # includes auv_2, done last step
    out = env.step(acts)[0]
    ref = replay.step({a: acts[a] for a in replay.agents})[0]
    assert "auv_2" not in out and out.keys() == ref.keys()
    assert all(np.array_equal(out[a], ref[a]) for a in out)
    assert np.array_equal(env.world.pos, replay.world.pos)


def test_action_for_a_name_that_is_no_agent_raises():
    env, _ = _broken_env()
    with pytest.raises(ValueError, match="auv_99"):
        env.step({**{a: np.zeros(2) for a in env.agents}, "auv_99": np.zeros(2)})
