"""The first-run workloads (a new process, an empty numba cache): what `speed.cold_start` times and
`compile_profile` profiles."""

from __future__ import annotations

__all__ = ["COLD", "COLD_TEXT"]

# the first run after installing: a new process, an empty numba cache
COLD = {
    "env": """
import auv_hunt_env
env = auv_hunt_env.parallel_env()
env.reset(seed=0)
for agent in env.possible_agents:
    env.action_space(agent).seed(0)
for _ in range(100):
    if not env.agents:
        env.reset()
    env.step({a: env.action_space(a).sample() for a in env.agents})
""",
    "ipf": """
import auv_hunt_env, baselines
env = auv_hunt_env.parallel_env("one_target", max_cycles=400)
policy = baselines.make("ipf", config=env.config)
obs, _ = env.reset(seed=0)
policy.reset(seed=0)
while env.agents:
    obs, *_ = env.step(policy.act(obs))
""",
    "ipf_comparison": """
import auv_hunt_env, baselines
env = auv_hunt_env.parallel_env("comparison")
policy = baselines.make("ipf", config=env.config)
obs, _ = env.reset(seed=0)
policy.reset(seed=0)
while env.agents:
    obs, *_ = env.step(policy.act(obs))
""",
}
COLD_TEXT = {"env": "import, parallel_env(), reset(), 100 random steps",
             "ipf": "first IPF episode, one_target, 400 steps",
             "ipf_comparison": "first IPF episode, comparison, seed 0"}
