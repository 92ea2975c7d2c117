"""PettingZoo wrappers for libraries that need fixed, flat infos (TorchRL's `PettingZooWrapper`).

    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from baselines.learn.torchrl import FlatEpisodeInfos
    env = PettingZooWrapper(FlatEpisodeInfos(auv_hunt_env.parallel_env("breakdown")), use_mask=True,
                            done_on_any=False)
    # the episode metrics: td["next", "auv", "info", "episode_success"] etc. where ("next", "done") is set
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.wrappers import BaseParallelWrapper

__all__ = ["FlatEpisodeInfos", "EPISODE_KEYS"]

EPISODE_KEYS = ("success", "hunting_time_s", "steps", "total_path_length_m", "collisions", "captures",
                "breakdowns", "coverage", "pinned_fraction")


class FlatEpisodeInfos(BaseParallelWrapper):
    """Every agent's infos, at reset and at every step, are the same flat float entries: `episode_done`
    (1.0 on the step the episode ends) and `episode_<key>` for each of `EPISODE_KEYS` (0.0 until then, the
    env's `infos[agent]["episode"]` values on that step). The env's nested infos (`episode`,
    `reward_terms`) are dropped.

    Why: TorchRL's `PettingZooWrapper` builds its info spec from the infos `reset` returns (the env's are
    empty, so every info is dropped later) and can hold only tensors (a nested dict such as `episode` fails
    with "Could not infer dtype of dict"). With this wrapper the metrics arrive as
    `td["next", group, "info", "episode_success"]`, ... on the episode's last step.
    """

    def __init__(self, env: Any):
        super().__init__(env)
        self._neutral = {"episode_done": 0.0, **{f"episode_{k}": 0.0 for k in EPISODE_KEYS}}

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, _ = self.env.reset(seed=seed, options=options)
        return obs, {agent: dict(self._neutral) for agent in obs}

    def step(self, actions: dict):
        obs, rewards, terminations, truncations, infos = self.env.step(actions)
        flat = {}
        for agent in obs:
            episode = infos.get(agent, {}).get("episode")
            if episode is None:
                flat[agent] = dict(self._neutral)
            else:
                flat[agent] = {"episode_done": 1.0, **{f"episode_{k}": float(episode[k]) for k in EPISODE_KEYS}}
        return obs, rewards, terminations, truncations, flat
