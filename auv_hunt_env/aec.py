"""AUVHuntAEC: the native AEC version of the environment (`auv_hunt_env.env()`).

The agents act in turn; when the last agent of a cycle has acted, the world takes one step (one
`AUVHuntEnv.step` with every action of the cycle). It behaves exactly like PettingZoo's
`OrderEnforcingWrapper(parallel_to_aec_wrapper(AUVHuntEnv(...)))` (same agent order, observations, rewards,
cumulative rewards, terminations, truncations, infos, dead steps; tests/test_aec.py compares them turn by
turn), without that pair's per-turn cost: no wrapper attribute forwarding, no copies of the five dicts
per cycle (the parallel env returns fresh ones every step), an index instead of an `AgentSelector`.
"""

from __future__ import annotations

from typing import Any

from gymnasium.utils import EzPickle
from pettingzoo import AECEnv
from pettingzoo.utils.env_logger import EnvLogger

from .config import HuntConfig
from .env import AUVHuntEnv

__all__ = ["AUVHuntAEC"]

# the AEC API's per-episode attributes: missing before reset() (as under PettingZoo's OrderEnforcingWrapper),
# never forwarded to the parallel env
_AEC_ATTRS = frozenset({"agents", "rewards", "terminations", "truncations", "infos", "agent_selection",
                        "num_agents"})


class AUVHuntAEC(AECEnv, EzPickle):
    """Multi-AUV cooperative target hunting, agent by agent (PettingZoo AEC API).

    Same arguments, spaces, observations, rewards and episode ends as `AUVHuntEnv` (its docstring): the world
    steps once per cycle, after the last agent of the cycle has acted; `last()` gives each agent the reward of
    the last world step. Attributes of the parallel env that the AEC API does not define (`config`,
    `observation_layout`, `world`, `episode_stats`, `snapshot`, `events`, ...) are those of `self.parallel_env`.
    """

    metadata = {**AUVHuntEnv.metadata, "is_parallelizable": True}

    def __init__(self, scenario: str | HuntConfig = "comparison", render_mode: str | None = None,
                 pursuer_policy: Any = None, **overrides: Any):
        EzPickle.__init__(self, scenario, render_mode, pursuer_policy, **overrides)
        par = AUVHuntEnv(scenario, render_mode=render_mode, pursuer_policy=pursuer_policy, **overrides)
        self.parallel_env = par
        self.render_mode = par.render_mode
        self.possible_agents = par.possible_agents
        self.state_space = par.state_space
        self._act_spaces = {a: par.action_space(a) for a in par.possible_agents}
        self._obs_spaces = {a: par.observation_space(a) for a in par.possible_agents}

    def __getattr__(self, name: str) -> Any:
        """The parallel env's attributes (config, observation_layout, world, ...); called only for names this
        object does not have."""
        if name.startswith("_") or name in _AEC_ATTRS or name == "parallel_env":
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}"
                                 + (" (call reset() first)" if name in _AEC_ATTRS else ""))
        return getattr(self.parallel_env, name)

    # spaces ---------------------------------------------------------------
    def observation_space(self, agent: str):
        try:
            return self._obs_spaces[agent]
        except KeyError:
            raise ValueError(f"agent {agent!r} is not one of {self.possible_agents}") from None

    def action_space(self, agent: str):
        try:
            return self._act_spaces[agent]
        except KeyError:
            raise ValueError(f"agent {agent!r} is not one of {self.possible_agents}") from None

    # episode --------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        self._observations, self.infos = self.parallel_env.reset(seed=seed, options=options)
        agents = self.parallel_env.agents[:]
        self.agents = agents
        self._actions: dict[str, Any] = dict.fromkeys(agents)
        self._order = agents[:]  # this cycle's agents
        self._k = 0  # index of agent_selection in _order
        self._last = len(agents) - 1
        self.agent_selection = agents[0]
        self._skip_agent_selection = None
        self.terminations = dict.fromkeys(agents, False)
        self.truncations = dict.fromkeys(agents, False)
        self.rewards = dict.fromkeys(agents, 0)
        self._cumulative_rewards = dict.fromkeys(agents, 0)

    def step(self, action: Any) -> None:
        try:
            agents = self.agents
        except AttributeError:
            EnvLogger.error_step_before_reset()
        if not agents:
            EnvLogger.warn_step_after_terminated_truncated()
            return
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            del self._actions[agent]
            self._was_dead_step(action)
            return
        self._actions[agent] = action
        k = self._k
        if k != self._last:
            if k == 0:
                rewards = self.rewards
                for a in rewards:
                    rewards[a] = 0
            k += 1
            self._k = k
            self.agent_selection = self._order[k]
            return
        # the cycle is complete: one world step
        par = self.parallel_env
        obs, rewards, terms, truncs, infos = par.step(self._actions)  # fresh dicts every step: kept, not copied
        self._observations = obs
        self.terminations = terms
        self.truncations = truncs
        self.infos = infos
        self.rewards = rewards
        self._cumulative_rewards = rewards.copy()
        live = par.agents
        if len(live) == len(obs):  # nobody left the episode
            self.agents = live[:]
        else:  # the agents done this step stay listed until their dead step (order of parallel_to_aec)
            kept = set(live)
            self.agents = live + sorted((a for a in obs if a not in kept), key=str)
        if live:
            self._order = live
            self._last = len(live) - 1
            self._k = 0
            self.agent_selection = live[0]
        if len(live) != len(obs):
            self._deads_step_first()

    def last(self, observe: bool = True):
        agent = self.agent_selection
        return (self._observations[agent] if observe else None, self._cumulative_rewards[agent],
                self.terminations[agent], self.truncations[agent], self.infos[agent])

    def observe(self, agent: str):
        try:
            obs = self._observations
        except AttributeError:
            EnvLogger.error_observe_before_reset()
        if agent not in self._obs_spaces:
            raise ValueError(f"agent {agent!r} is not one of {self.possible_agents}")
        return obs[agent]

    def agent_iter(self, max_iter: int = 2**63):
        if not hasattr(self, "agents"):
            EnvLogger.error_agent_iter_before_reset()
        return super().agent_iter(max_iter)

    def state(self):
        if not hasattr(self, "agents"):
            EnvLogger.error_state_before_reset()
        return self.parallel_env.state()

    def render(self):
        if not hasattr(self, "agents"):
            EnvLogger.error_render_before_reset()
        return self.parallel_env.render()

    def close(self) -> None:
        self.parallel_env.close()

    def __str__(self) -> str:
        return self.metadata["name"]
