"""Team policies for auv-hunt-env, the benchmark, the learners and the `auv-hunt` command.

    import baselines
    policy = baselines.make("ipf", config=env.config)   # "ipf", "ipf_current", "pf", "pf_greedy", "pso", ...
    obs, _ = env.reset(seed=0); policy.reset(seed=0)
    while env.agents:
        acts = policy.act(obs)
        obs, *_ = env.step({a: acts[a] for a in env.agents})

One room per job (docs/design.md draws the tree): `baselines.policies` (the protocol, the registry, the episode
loop, the scripted controllers), `baselines.bench` (the paper's benchmark), `baselines.learn` (SB3, RLlib,
TorchRL), `baselines.perf` (speed, compile profile, warmup), `baselines.cli` (`auv-hunt`).
This facade re-exports the policy API only; the registry is lazy (`"module:attr"` entries), so importing
`baselines` imports no SB3, torch or benchmark code. `baselines.register(name, factory)` adds a policy.
"""

from __future__ import annotations

from .policies.protocol import TeamPolicy
from .policies.registry import REGISTRY, make, register
from .policies.rollout import Rollout, rollout, run_episode

__all__ = ["make", "register", "REGISTRY", "TeamPolicy", "Rollout", "rollout", "run_episode"]
