"""AUVHuntEnv: the PettingZoo parallel environment (glue between world, sensing, rules)."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle, seeding
from pettingzoo import ParallelEnv

from .actions import DISCRETE_HEADINGS, ActionDecoder, action_space, active_actions
from .config import HuntConfig
from .env_doc import ENV_DOC
from .geometry import Sonar, ray_directions
from .layout import Layout, make_layout
from .limits import SensorLimits
from .observation import ObservationLayout, target_observations
from .perception import Perception
from .rewards import PursuerRewards, target_terms
from .rules import due_breakdowns
from .scenarios import make_scenario
from .sensing import ExploredMap, TeamKnowledge
from .state import GlobalState
from .targets import TargetBehaviour
from .world import World

__all__ = ["AUVHuntEnv", "DISCRETE_HEADINGS"]


class AUVHuntEnv(ParallelEnv, EzPickle):
    __doc__ = ENV_DOC  # the API documentation: auv_hunt_env/env_doc.py

    metadata = {
        "name": "auv_hunt_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 20,
        "is_parallelizable": True,
    }

    def __init__(self, scenario: str | HuntConfig = "comparison", render_mode: str | None = None,
                 pursuer_policy: Any = None, **overrides: Any):
        EzPickle.__init__(self, scenario, render_mode, pursuer_policy, **overrides)
        if render_mode not in (None, *self.metadata["render_modes"]):
            modes = [None, *self.metadata["render_modes"]]
            raise ValueError(f"render_mode must be one of {modes}, got {render_mode!r}")
        if isinstance(scenario, HuntConfig):
            cfg = scenario.replace(**overrides)
        else:
            cfg = make_scenario(scenario, **overrides)
        if cfg.learners == "targets":
            if pursuer_policy is None or not all(callable(getattr(pursuer_policy, m, None)) for m in ("reset", "act")):
                raise ValueError(
                    "pursuer_policy: learners='targets' needs a team policy for the pursuers, an object with "
                    f"reset(seed) and act(observations) -> actions (e.g. baselines.make('ipf')), got {pursuer_policy!r}"
                )
        self.config = cfg
        self.render_mode = render_mode
        self.pursuer_policy = pursuer_policy
        self.auv_names = [f"auv_{i}" for i in range(cfg.n_auvs)]
        self.target_names = [f"target_{j}" for j in range(cfg.n_targets)]
        self.pursuers_learn = cfg.learners in ("pursuers", "all")
        self.targets_learn = cfg.learners in ("targets", "all")
        self.possible_agents = (self.auv_names if self.pursuers_learn else []) + (
            self.target_names if self.targets_learn else [])
        self._layouts = {"pursuers": ObservationLayout("pursuers", cfg), "targets": ObservationLayout("targets", cfg)}
        self._obs_space = {t: lay.space() for t, lay in self._layouts.items()}
        self._act_space = action_space(cfg.action_type)
        self._decoder = ActionDecoder(cfg.action_type, max(cfg.n_auvs, cfg.n_targets))
        self._ray_dirs = ray_directions(cfg.n_rays)
        self._index = {n: i for i, n in enumerate(self.auv_names)} | {n: j for j, n in enumerate(self.target_names)}
        self._possible = set(self.possible_agents)
        self._breakdowns_possible = bool(cfg.breakdowns) or cfg.breakdown_rate > 0
        self._rewards = PursuerRewards(cfg)
        self._state = GlobalState(cfg, self._layouts["pursuers"].vel_scale)
        self.state_space = self._state.space
        self.np_random, _ = seeding.np_random(None)
        self.targets = TargetBehaviour(cfg)  # the built-in targets (used unless the targets learn)
        self._renderer = None
        # the episode, built by reset()
        self.layout: Layout | None = None
        self.world: World | None = None
        self.polys = None  # the layout's polygons (geometry.PolygonSet)
        self.sonar: Sonar | None = None
        self.explored: ExploredMap | None = None
        self.knowledge: TeamKnowledge | None = None
        self.limits: SensorLimits | None = None
        self.perception: Perception | None = None
        self.steps = self.n_collisions = self.n_breakdowns = 0
        self.caught_at = np.full(cfg.n_targets, np.nan)
        self.events: list[tuple[float, str, int]] = []  # (time, "found"/"caught"/"breakdown", index)
        self._target_rays = np.zeros((cfg.n_targets, cfg.n_rays))  # the perception's rays of the targets
        self._returns: dict[str, float] = {}
        self.trail: list[np.ndarray] = []  # (A + T, 2) positions per step
        self._set_agents([])

    # spaces ---------------------------------------------------------------
    def _team(self, agent: str) -> str:
        return "pursuers" if agent.startswith("auv_") else "targets"

    def observation_space(self, agent: str) -> spaces.Box:
        """The same Box object on every call (one per team; a dict, not functools.cache,
        so the env can be garbage-collected)."""
        if agent not in self._possible:
            raise ValueError(f"agent {agent!r} is not one of {self.possible_agents}")
        return self._obs_space[self._team(agent)]

    def action_space(self, agent: str) -> spaces.Space:
        """The same space object on every call."""
        if agent not in self._possible:
            raise ValueError(f"agent {agent!r} is not one of {self.possible_agents}")
        return self._act_space

    def observation_layout(self, team: str = "pursuers") -> ObservationLayout:
        """The named parts of a team's observation ('pursuers' or 'targets')."""
        if team not in self._layouts:
            raise ValueError(f"team must be 'pursuers' or 'targets', got {team!r}")
        return self._layouts[team]

    # reset ----------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        """`seed`: None or an integer >= 0 (numpy integers too); `options`: None or {} (no option is known:
        any key raises `ValueError`, except PettingZoo's api_test probe key "options", ignored)."""
        check_reset_args(seed, options)
        if seed is not None:
            self.np_random, _ = seeding.np_random(int(seed))
        cfg = self.config
        rng = self.np_random
        self.layout = make_layout(cfg, rng)
        self.world = World(cfg, self.layout)
        self.polys = self.layout.polys
        self.sonar = Sonar(self._ray_dirs, cfg.sensing_range, self.polys, cfg.area_size)
        self.explored = ExploredMap(cfg, self.layout.circles, self.polys, 0 if cfg.comm_range is None else cfg.n_auvs)
        self.knowledge = TeamKnowledge(cfg.n_auvs, cfg.n_targets, cfg.sensing_range)
        self.targets.reset(rng)
        self.steps = self.n_collisions = self.n_breakdowns = 0
        self.caught_at = np.full(cfg.n_targets, np.nan)
        self.events = []
        self.limits = SensorLimits(cfg)
        self.perception = Perception(cfg, self.sonar, self.explored, self.knowledge, self._layouts["pursuers"],
                                     None if self.targets_learn else self.targets, self.limits)
        self._target_rays = self.perception.rays[cfg.n_auvs:]
        self.limits.draw(rng)
        self.perception.run(self.world, capture=False)
        self.events += [(0.0, "found", int(j)) for j in np.flatnonzero(self.knowledge.found)]
        self._rewards.reset(self.world, self.knowledge)
        self._set_agents(self.possible_agents[:])
        self._returns = dict.fromkeys(self.agents, 0.0)
        if self.pursuer_policy is not None and not self.pursuers_learn:
            self.pursuer_policy.reset(seed=int(rng.integers(2**31)))
        self.trail = [self.world.pos]  # the world replaces its `pos` array every step
        if self._renderer is not None:
            self._renderer.reset()
        obs = self._observations()
        infos = {a: {} for a in self.agents}
        if self.render_mode == "human":
            self.render()
        return obs, infos

    @property
    def hold(self) -> np.ndarray:
        """(T,) consecutive steps each target has been surrounded (the capture rule's count)."""
        return self.perception.hold

    # step -----------------------------------------------------------------
    def step(self, actions: dict):
        """One control step: commands (learners' actions, pursuer policy, built-in targets), physics,
        breakdowns, perception, then each active agent's reward, termination, truncation and info."""
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset()")
        touched = self._move(*self._commands(actions))
        broken_now = self._break_down() if self._breakdowns_possible else None
        new_cells, n_found, n_caught = self._perceive()
        w = self.world
        success = w.n_free_targets == 0
        end_all = success or w.n_working == 0 or (self.config.collision == "fail" and bool(touched))
        timeout = self.steps >= self.config.max_cycles and not end_all
        obs = self._observations()
        if self.pursuers_learn:
            rewards, terms, truncs, infos = self._pursuer_outputs(touched, broken_now, new_cells, n_found, n_caught,
                                                                  end_all, timeout)
        else:
            rewards, terms, truncs, infos = {}, {}, {}, {}
        if self.targets_learn:
            self._add_target_outputs(rewards, terms, truncs, infos, end_all, timeout)
        if end_all or timeout:
            self._end_episode(success, infos)
        elif n_caught or (broken_now is not None and any(broken_now)):
            self._set_agents([a for a in self.agents if not terms[a]])
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def _commands(self, actions: dict) -> tuple[np.ndarray, np.ndarray]:
        """The AUVs' and the targets' desired velocities (m/s) from the learners' `actions`,
        the pursuer policy and the built-in targets."""
        cfg, velocities = self.config, self._decoder.velocities
        if not (type(actions) is dict and actions.keys() == self._agent_set):
            actions = active_actions(actions, self.agents, self.possible_agents)
        if self.targets_learn:  # validated before the pursuer policy runs, so a rejected call changes nothing
            target_cmd = velocities(actions, self._active_targets, cfg.n_targets, cfg.target_speed)
        auv_cmd = (velocities(actions, self._active_auvs, cfg.n_auvs, cfg.auv_speed) if self.pursuers_learn
                   else self._scripted_pursuers())
        if not self.targets_learn:
            p = self.perception
            target_cmd = self.targets.act(self.np_random, p.rel, p.d2, self.world.auv_working, self._target_rays,
                                          self._ray_dirs)
        return auv_cmd, target_cmd

    def _scripted_pursuers(self) -> np.ndarray:
        """Pursuer commands from `pursuer_policy` (working AUVs), or zeros."""
        cfg = self.config
        if self.pursuer_policy is None:
            return np.zeros((cfg.n_auvs, 2))
        working = [(n, i) for i, n in enumerate(self.auv_names) if self.world.auv_working[i]]
        acts = self.pursuer_policy.act({n: self.perception.observations[i] for n, i in working})
        try:
            acts = active_actions(acts, [n for n, _ in working], self.auv_names)
        except ValueError as e:
            raise ValueError(f"pursuer_policy returned bad actions: {e}") from None
        return self._decoder.velocities(acts, working, cfg.n_auvs, cfg.auv_speed)

    def _move(self, auv_cmd: np.ndarray, target_cmd: np.ndarray) -> set[int]:
        """One control step of physics; the AUVs that began touching an obstacle, broken AUV or wall."""
        touched = self.world.step(auv_cmd, target_cmd)
        self.steps += 1
        self.n_collisions += len(touched)
        return touched

    def _break_down(self) -> list[bool]:
        """The AUVs due to break down this step, frozen in place; (A,) flags."""
        w = self.world
        broken_now = due_breakdowns(self.config, w.time, w.auv_working, self.np_random).tolist()
        for i in [i for i, b in enumerate(broken_now) if b]:
            w.break_auv(i)
            self.events.append((w.time, "breakdown", i))
            self.n_breakdowns += 1
        return broken_now

    def _perceive(self) -> tuple[int, int, int]:
        """Sonar, sensing, explored map, capture, observations; records found and caught targets.
        Returns the numbers of newly explored free cells, found and caught targets."""
        w, p = self.world, self.perception
        self.limits.draw(self.np_random)
        new_cells, n_found, n_caught = p.run(w)
        t = w.time
        if n_found:
            self.events += [(t, "found", int(j)) for j in np.flatnonzero(p.new_found)]
        for j in map(int, np.flatnonzero(p.caught)) if n_caught else ():
            w.stop_target(j)
            self.caught_at[j] = t
            self.events.append((t, "caught", j))
        self.trail.append(w.pos)
        return new_cells, n_found, n_caught

    def _pursuer_outputs(self, touched: set[int], broken_now: list[bool] | None, new_cells: int, n_found: int,
                         n_caught: int, end_all: bool, timeout: bool) -> tuple[dict, dict, dict, dict]:
        """The active AUVs' rewards, terminations, truncations and infos."""
        crashed = bool(touched) and self.config.collision == "fail"
        team, own, own_total = self._rewards.terms(self.world, self.knowledge, touched, n_caught, n_found,
                                                   new_cells / self.explored.n_free, crashed, end_all, self.steps)
        team_total = sum(team.values())
        active = self._active_auvs
        rewards = {name: team_total + own_total[i] for name, i in active}
        terms = (dict.fromkeys(rewards, end_all) if broken_now is None
                 else {name: end_all or broken_now[i] for name, i in active})
        truncs = dict.fromkeys(rewards, timeout)
        if own is self._rewards.quiet[0]:  # the same own terms for every AUV: merge them once
            merged = {**team, **own[0]}
            infos = {name: {"reward_terms": merged.copy()} for name in rewards}
        else:
            infos = {name: {"reward_terms": {**team, **own[i]}} for name, i in active}
        returns = self._returns
        for name, r in rewards.items():
            returns[name] += r
        return rewards, terms, truncs, infos

    def _add_target_outputs(self, rewards: dict, terms: dict, truncs: dict, infos: dict, end_all: bool,
                            timeout: bool) -> None:
        """Add the active targets' rewards, terminations, truncations and infos."""
        caught = self.perception.caught
        caught_now = caught.tolist()
        total, cols = target_terms(self.config, self.world.target_free, caught)
        for name, j in self._active_targets:
            rewards[name] = total[j]
            self._returns[name] += total[j]
            terms[name] = end_all or caught_now[j]
            truncs[name] = timeout
            infos[name] = {"reward_terms": {k: c[j] for k, c in cols.items()}}

    def _end_episode(self, success: bool, infos: dict) -> None:
        """Every agent's `infos` gets the episode's `episode` stats; no agent is left."""
        stats = self.episode_stats(success)
        for name in infos:  # "r" (own return) and "l" (steps) as Stable-Baselines3's Monitor reports them
            infos[name]["episode"] = {**stats, "r": self._returns[name], "l": self.steps}
        self._set_agents([])

    def episode_stats(self, success: bool | None = None) -> dict[str, Any]:
        """The episode's metrics so far (SPEC 5)."""
        w = self.world
        if success is None:
            success = not w.target_free.any()
        return {
            "success": bool(success),
            "hunting_time_s": float(np.nanmax(self.caught_at)) if success else float(w.time),
            "steps": int(self.steps),
            "total_path_length_m": float(w.path_length.sum()),
            "collisions": int(self.n_collisions),
            "captures": int((~w.target_free).sum()),
            "breakdowns": int(self.n_breakdowns),
            "coverage": float(self.explored.coverage),
            "pinned_fraction": self.perception.pinned_fraction,
        }

    # observations and rewards ---------------------------------------------------
    def _set_agents(self, agents: list[str]) -> None:
        """The agents still in the episode (and the active AUVs and targets with their indices)."""
        self.agents = agents
        self._agent_set = set(agents)
        self._active_auvs = [(a, self._index[a]) for a in agents if a[0] == "a"]
        self._active_targets = [(a, self._index[a]) for a in agents if a[0] == "t"]

    def _observations(self) -> dict[str, np.ndarray]:
        p = self.perception
        rows = p.observations  # (A, size), broken AUVs too (for their final step)
        out = {n: rows[i] for n, i in self._active_auvs}  # empty unless the pursuers learn
        if self.targets_learn:
            rows = target_observations(self._layouts["targets"], self.config, self.world, self._target_rays, p.rel,
                                       p.d2)
            out.update({n: rows[j] for n, j in self._active_targets})
        return out

    # state and rendering ------------------------------------------------------
    def state(self) -> np.ndarray:
        """Global state in [-1, 1] (see `state.GlobalState`): every AUV, target, moving and
        static obstacle, the coarse explored map and the time."""
        if self.world is None:
            raise RuntimeError("call reset() before state()")
        return self._state.assemble(self.world, self.layout, self.knowledge.found, self.hold, self.explored.coarse)

    def snapshot(self) -> dict[str, Any]:
        """Plain arrays describing the world now (for renderers and figures; see `render.snapshot`)."""
        if self.world is None:
            raise RuntimeError("call reset() before snapshot()")
        from .render import snapshot

        return snapshot(self)

    def render(self):
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self.world is None:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            from .render import Renderer

            self._renderer = Renderer(self.render_mode, self.metadata["render_fps"])
        return self._renderer.draw(self.snapshot())

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


RESET_OPTIONS: tuple[str, ...] = ()  # the env takes no reset options
_API_TEST_PROBE = "options"  # PettingZoo's api_test/parallel_api_test call reset(options={"options": 1}): ignored


def check_reset_args(seed: Any, options: Any) -> None:
    """`ValueError` naming `seed` unless None or an integer >= 0 (numpy integers included), naming `options`
    unless None or a dict of known keys (an unknown key would otherwise be ignored silently)."""
    if seed is not None and (isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral)
                             or seed < 0):
        raise ValueError(f"seed must be None or an integer >= 0, got {seed!r}")
    if options is None:
        return
    if not isinstance(options, dict):
        raise ValueError(f"options must be None or a dict, got {type(options).__name__}")
    unknown = sorted(map(repr, set(options) - {*RESET_OPTIONS, _API_TEST_PROBE}))
    if unknown:
        raise ValueError(f"options: unknown key(s) {', '.join(unknown)}; reset takes "
                         f"{'these: ' + ', '.join(RESET_OPTIONS) if RESET_OPTIONS else 'no options'}")
