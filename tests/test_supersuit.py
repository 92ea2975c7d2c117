"""What docs/rl_libraries.md says about SuperSuit, checked: which wrappers run on the env, which fail, and why.

The failures are SuperSuit 3.11.0 bugs or limits; on another SuperSuit version those checks are skipped (if
one starts to pass, the SuperSuit section of docs/rl_libraries.md needs updating)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

ss = pytest.importorskip("supersuit")

import auv_hunt_env  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore")
SS_3_11 = pytest.mark.skipif(ss.__version__ != "3.11.0", reason="the docs' failure notes are for SuperSuit 3.11.0")
# breakdown: R3 breaks at step 60, R6 at step 80; hunt_corners: no breakdowns. Short episodes, contacts penalised.
SCENARIOS = {"breakdown": dict(max_cycles=100, collision="penalty"), "hunt_corners": dict(max_cycles=100)}


def _env(scenario):
    return auv_hunt_env.parallel_env(scenario, **SCENARIOS[scenario])


def _episodes(env, n=2, seed=0):
    """Run `n` episodes with seeded random actions; returns the episode metrics of each."""
    rng = np.random.default_rng(seed)
    out = []
    for e in range(n):
        env.reset(seed=seed + e)
        ep = None
        while env.agents:
            *_, infos = env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
            ep = next((i["episode"] for i in infos.values() if "episode" in i), ep)
        out.append(ep)
    return out


WORKING = {
    "frame_stack_v1": lambda e: ss.frame_stack_v1(e, 4),
    "frame_stack_v2": lambda e: ss.frame_stack_v2(e, 4),
    "normalize_obs_v0": lambda e: ss.normalize_obs_v0(e),
    "dtype_v0": lambda e: ss.dtype_v0(e, np.float64),
    "clip_reward_v0": lambda e: ss.clip_reward_v0(e),
    "clip_actions_v0": lambda e: ss.clip_actions_v0(e),
    "sticky_actions_v0": lambda e: ss.sticky_actions_v0(e, 0.25),
    "delay_observations_v0": lambda e: ss.delay_observations_v0(e, 2),
    "frame_skip_v0": lambda e: ss.frame_skip_v0(e, 2),
    "agent_indicator_v0": lambda e: ss.agent_indicator_v0(e),
    "observation_lambda_v0": lambda e: ss.observation_lambda_v0(e, lambda obs, space: obs),
    "reward_lambda_v0": lambda e: ss.reward_lambda_v0(e, lambda r: r),
}


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
@pytest.mark.parametrize("name", sorted(WORKING))
def test_per_agent_wrappers_run_through_episodes(name, scenario):
    eps = _episodes(WORKING[name](_env(scenario)))
    assert all(ep is not None for ep in eps)
    if scenario == "breakdown" and name != "frame_skip_v0":
        assert all(ep["breakdowns"] == 2 for ep in eps)


def test_vector_path_without_breakdowns():
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(_env("hunt_corners")), 2, num_cpus=0,
                                 base_class="gymnasium")
    obs, _ = venv.reset(seed=0)
    again, _ = venv.reset(seed=0)
    np.testing.assert_array_equal(obs, again)  # the gymnasium base class seeds through reset(seed=...)
    for _ in range(150):  # past an episode end (100 steps): the vector env resets the copy itself
        venv.step(np.zeros((venv.num_envs, 2), np.float32))
    venv.close()


@SS_3_11
def test_vector_path_refuses_breakdowns():
    venv = ss.pettingzoo_env_to_vec_env_v1(_env("breakdown"))
    venv.reset(seed=0)
    with pytest.raises(AssertionError, match="varying numbers of active agents"):
        for _ in range(100):
            venv.step(np.zeros((venv.num_envs, 2), np.float32))
    from supersuit.vector.markov_vector_wrapper import MarkovVectorEnv

    venv = MarkovVectorEnv(_env("breakdown"), black_death=True)  # the flag alone does not fill in the dead
    venv.reset(seed=0)
    with pytest.raises(AssertionError, match="agent death"):
        for _ in range(100):
            venv.step(np.zeros((venv.num_envs, 2), np.float32))


@SS_3_11
@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_black_death_fails_at_every_episode_end(scenario):
    env = ss.black_death_v3(_env(scenario))
    env.reset(seed=0)
    steps = 0
    with pytest.raises(RuntimeError, match="the episode has ended"):
        while steps < 1000:  # it never clears its agents, so it steps the finished env again
            env.step({a: np.zeros(2, np.float32) for a in env.agents})
            steps += 1
    assert steps == 100  # the step after the episode's last (truncation at 100)


@SS_3_11
def test_sb3_base_class_cannot_seed():
    pytest.importorskip("stable_baselines3")
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(_env("hunt_corners")), 2, num_cpus=0,
                                 base_class="stable_baselines3")
    with pytest.raises(AttributeError, match="seed"):
        venv.seed(0)
    with pytest.raises(AttributeError, match="seed"):
        venv.reset(seed=0)
    from stable_baselines3 import PPO

    with warnings.catch_warnings(), pytest.raises(AttributeError, match="seed"):
        warnings.simplefilter("ignore")
        PPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0, device="cpu")
    venv.close()
