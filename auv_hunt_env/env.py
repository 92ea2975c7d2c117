"""AUVHuntEnv: the PettingZoo parallel environment (glue between world, sensing, rules)."""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle, seeding
from pettingzoo import ParallelEnv

from .config import HuntConfig
from .geometry import Sonar
from .layout import Layout, make_layout
from .observation import ObservationLayout
from .perception import Perception
from .rules import due_breakdowns, pursuer_own_terms, pursuer_team_terms, target_reward_terms
from .scenarios import make_scenario
from .sensing import ExploredMap, TeamKnowledge, ray_directions
from .targets import TargetBehaviour
from .world import World

__all__ = ["AUVHuntEnv", "DISCRETE_HEADINGS"]

# Discrete(9): 8 headings 45 degrees apart counter-clockwise from +x, then stop.
DISCRETE_HEADINGS = np.vstack(
    [np.stack([np.cos(np.arange(8) * math.pi / 4), np.sin(np.arange(8) * math.pi / 4)], axis=1), [[0.0, 0.0]]]
)


_NUMERIC = frozenset(np.dtype(c) for c in "bBhHiIlLqQefdg")  # the integer and float dtypes


def _plain(a: Any) -> bool:
    """A list or tuple of two real numbers (not bools), convertible without surprises."""
    return isinstance(a, (list, tuple)) and len(a) == 2 and all(
        isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))
        and (not isinstance(x, int) or abs(x) < 2**63) for x in a)


def _continuous_action(name: str, a: Any) -> np.ndarray:
    """`a` as a real array of shape (2,); `ValueError` naming agent `name` otherwise."""
    if type(a) is np.ndarray and a.dtype.kind in "iuf" and a.shape == (2,):
        return a
    arr = np.asarray(a) if _plain(a) else None
    if arr is None or arr.dtype.kind not in "iuf":
        raise ValueError(f"action for {name} must be 2 real numbers, got {a!r}")
    return arr


def _stacked(values: list) -> np.ndarray | None:
    """(N, 2) float64 stack of `values` if every one is a real numpy array of shape (2,), else None."""
    if set(map(type, values)) != {np.ndarray} or not {a.dtype for a in values} <= _NUMERIC:
        return None
    try:
        flat = np.array(values, np.float64)
    except ValueError:  # shapes differ
        return None
    return flat if flat.shape == (len(values), 2) else None


@numba.njit(cache=True, nogil=True)
def _clip_scale(flat: np.ndarray, speed: float, out: np.ndarray, rows: np.ndarray) -> int:
    """Clip each action (x, y) of `flat` (N, 2) to [-1, 1], scale it to at most
    unit length, then to m/s, into `out[rows[k]]`; the first action holding NaN, or -1."""
    for k in range(rows.shape[0]):
        x, y = flat[k, 0], flat[k, 1]
        if math.isnan(x) or math.isnan(y):
            return k
        x, y = min(max(x, -1.0), 1.0), min(max(y, -1.0), 1.0)
        norm = max(math.sqrt(x * x + y * y), 1.0)
        out[rows[k], 0], out[rows[k], 1] = x / norm * speed, y / norm * speed
    return -1


class AUVHuntEnv(ParallelEnv, EzPickle):
    """Multi-AUV cooperative target hunting in a 2-D surface-water area (pymunk).

    A team of AUVs searches a walled square area with obstacles for evading
    targets and must surround each one with at least `capture_count` working
    AUVs. Reproduces the setting of "Multi-AUV Cooperative Target Hunting Based
    on Improved Potential Field in a Surface-Water Environment", Applied Sciences 8(6) 973
    (2018); see docs/spec.md for the precise reading.

    ## Agents
    `learners="pursuers"` (default): agents `auv_0..auv_{n-1}`, targets run the
    built-in behaviour (random walk, flee once an AUV is sensed).
    `learners="targets"`: agents `target_0..`, the pursuers are driven by
    `pursuer_policy` (an object with `reset(seed)` and `act(observations) ->
    actions`, fed the pursuers' observations). `learners="all"`: both teams.

    ## Action Space
    `action_type="continuous"`: `Box(-1, 1, (2,), float32)`, the desired
    velocity as a fraction of the team's max speed. Each component is clipped to
    [-1, 1] (infinities included) and a vector longer than 1 is scaled to unit
    length. NaN, a wrong shape, a missing active agent or a name that is not
    an agent raise `ValueError`; actions for agents already done (broken AUVs,
    caught targets) are ignored, so `env.step(policy.act(observations))` works.
    `action_type="discrete"`: `Discrete(9)`, headings 0, 45, ..., 315 degrees
    counter-clockwise from +x at full speed, and 8 = stop.
    The body reaches the demanded velocity within `accel_time` (default one
    control step); the ocean current is added on top.

    ## Observation Space
    One flat float32 `Box`, identical in layout for every agent of a team;
    `env.unwrapped.observation_layout(team)` names its parts (`decode`,
    `physical`). Pursuers: own position and velocity, `n_rays` sonar distances,
    per target (found, caught, relative position, velocity, age of the
    information; zeros until found), per teammate (working, relative position,
    velocity), the coarse explored map (fraction explored per cell), time.
    Targets: own position and velocity, sonar, per AUV (sensed, relative
    position, velocity; zeros unless within `target_sensing_range`), time.
    With a finite `comm_range`, each AUV's targets and explored map are what its
    communication group knows, and teammates outside the group read as zeros.

    ## Rewards
    Pursuers (each agent): team terms `capture` (`reward_capture` per target
    caught), `detection` (per target first found), `explore` (times the newly
    explored fraction of the area), `time` (every step); own terms `collision`
    (per obstacle or wall contact) and `approach` (per metre closer to the
    nearest known free target, default weight 0). Targets: `survival` per step
    free, `caught` once. `infos[agent]["reward_terms"]` names every term.

    ## Starting State
    Obstacles (fixed by the scenario or drawn per seed: circles and convex
    polygons, `obstacle_gap` apart), then AUVs and targets uniformly in free
    space (or at the scenario's positions), every target at least
    `sensing_range + start_clearance` from every AUV. All bodies at rest.

    ## Episode End
    Terminated for all: every target caught (success); an AUV touched an
    obstacle, broken AUV or wall with `collision="fail"`; no working AUV left.
    A broken AUV is terminated alone (PettingZoo agent death) and stays as an
    obstacle; so is a caught target when targets are agents. Truncated for all
    after `max_cycles` steps. At the end every agent's `infos` holds
    `episode`: success, hunting_time_s, steps, total_path_length_m,
    collisions, captures, breakdowns, coverage, and the agent's return `r`
    and length `l` as Stable-Baselines3's Monitor reports them.

    ## Arguments
    `scenario`: a name of `auv_hunt_env.SCENARIOS` or a `HuntConfig`;
    `render_mode`: None, "rgb_array" or "human"; `pursuer_policy`: team policy
    for the pursuers when they are not learners; `**overrides`: any
    `HuntConfig` field (validated, `ValueError` naming the field).
    """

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
        self.agents: list[str] = []
        self._layouts = {"pursuers": ObservationLayout("pursuers", cfg), "targets": ObservationLayout("targets", cfg)}
        self._obs_space = {t: lay.space() for t, lay in self._layouts.items()}
        if cfg.action_type == "continuous":
            self._act_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        else:
            self._act_space = spaces.Discrete(len(DISCRETE_HEADINGS))
        self._ray_dirs = ray_directions(cfg.n_rays)
        self._index = {n: i for i, n in enumerate(self.auv_names)} | {n: j for j, n in enumerate(self.target_names)}
        self._possible = set(self.possible_agents)
        self._breakdowns_possible = bool(cfg.breakdowns) or cfg.breakdown_rate > 0
        self._all_rows = np.arange(max(cfg.n_auvs, cfg.n_targets))
        self._no_contacts = [0.0] * cfg.n_auvs  # also the approach gains when unweighted
        quiet = pursuer_own_terms(cfg, self._no_contacts, self._no_contacts)
        self._quiet_terms = quiet, [sum(t.values()) for t in quiet]  # most steps: no contact, approach unweighted
        self.state_space = self._make_state_space()
        self.np_random, _ = seeding.np_random(None)
        self.world: World | None = None
        self._renderer = None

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
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
        cfg = self.config
        rng = self.np_random
        self.layout: Layout = make_layout(cfg, rng)
        self.world = World(cfg, self.layout)
        self.polys = self.layout.polys
        self.sonar = Sonar(self._ray_dirs, cfg.sensing_range, self.polys, cfg.area_size)
        self.explored = ExploredMap(cfg, self.layout.circles, self.polys, 0 if cfg.comm_range is None else cfg.n_auvs)
        self.knowledge = TeamKnowledge(cfg.n_auvs, cfg.n_targets, cfg.sensing_range)
        self.targets = TargetBehaviour(cfg)
        self.targets.reset(rng)
        self.steps = 0
        self.n_collisions = 0
        self.n_breakdowns = 0
        self.caught_at = np.full(cfg.n_targets, np.nan)
        self.events: list[tuple[float, str, int]] = []  # (time, "found"/"caught"/"breakdown", index)
        self.perception = Perception(cfg, self.sonar, self.explored, self.knowledge, self._layouts["pursuers"],
                                     None if self.targets_learn else self.targets)
        self._target_rays = self.perception.rays[cfg.n_auvs:]
        self.perception.run(self.world, capture=False)
        self.events += [(0.0, "found", int(j)) for j in np.flatnonzero(self.knowledge.found)]
        self._near_target = self._nearest_known_target_distance()
        self._set_agents(self.possible_agents[:])
        self._returns = dict.fromkeys(self.agents, 0.0)
        if self.pursuer_policy is not None and not self.pursuers_learn:
            self.pursuer_policy.reset(seed=int(rng.integers(2**31)))
        self._trail = [self.world.pos]  # (A + T, 2) per step; the world replaces its `pos` array every step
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
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset()")
        cfg, w, p = self.config, self.world, self.perception
        if not (type(actions) is dict and actions.keys() == self._agent_set):
            actions = self._active_actions(actions, self.agents, self.possible_agents)
        if self.targets_learn:  # validated before the pursuer policy runs, so a rejected call changes nothing
            target_cmd = self._commands(actions, self._active_targets, cfg.n_targets, cfg.target_speed)
        auv_cmd = (self._commands(actions, self._active_auvs, cfg.n_auvs, cfg.auv_speed) if self.pursuers_learn
                   else self._scripted_pursuers())
        if not self.targets_learn:
            target_cmd = self.targets.act(self.np_random, p.rel, p.d2, w.auv_working, self._target_rays,
                                          self._ray_dirs)
        contacts_set = w.step(auv_cmd, target_cmd)
        self.steps += 1
        t = w.time
        contacts = self._no_contacts
        if contacts_set:
            contacts = [1.0 if i in contacts_set else 0.0 for i in range(cfg.n_auvs)]
            self.n_collisions += len(contacts_set)
        broken_now = None
        if self._breakdowns_possible:
            broken_now = due_breakdowns(cfg, t, w.auv_working, self.np_random).tolist()
            for i in [i for i, b in enumerate(broken_now) if b]:
                w.break_auv(i)
                self.events.append((t, "breakdown", i))
                self.n_breakdowns += 1
        new_cells, n_found, n_caught = p.run(w)  # sonar, sensing, explored map, capture, observations
        if n_found:
            self.events += [(t, "found", int(j)) for j in np.flatnonzero(p.new_found)]
        for j in map(int, np.flatnonzero(p.caught)) if n_caught else ():
            w.stop_target(j)
            self.caught_at[j] = t
            self.events.append((t, "caught", j))
        self._trail.append(w.pos)

        success = w.n_free_targets == 0
        failed = (cfg.collision == "fail" and bool(contacts_set)) or w.n_working == 0
        end_all = success or failed
        timeout = self.steps >= cfg.max_cycles and not end_all

        rewards, terms, truncs, infos = {}, {}, {}, {}
        obs = self._observations()
        if self.pursuers_learn:
            team = pursuer_team_terms(cfg, n_caught, n_found, new_cells / self.explored.n_free)
            own, own_total = self._own_terms(contacts, self._approach())
            team_total = sum(team.values())
            active = self._active_auvs
            rewards = {name: team_total + own_total[i] for name, i in active}
            terms = (dict.fromkeys(rewards, end_all) if broken_now is None
                     else {name: end_all or broken_now[i] for name, i in active})
            truncs = dict.fromkeys(rewards, timeout)
            if own is self._quiet_terms[0]:  # the same own terms for every AUV: merge them once
                merged = {**team, **own[0]}
                infos = {name: {"reward_terms": merged.copy()} for name in rewards}
            else:
                infos = {name: {"reward_terms": {**team, **own[i]}} for name, i in active}
            returns = self._returns
            for name, r in rewards.items():
                returns[name] += r
        if self.targets_learn:
            caught_now = p.caught.tolist()
            parts = target_reward_terms(cfg, w.target_free.astype(float), p.caught.astype(float))
            cols = {k: v.tolist() for k, v in parts.items()}
            total = sum(parts.values()).tolist()
            for name, j in self._active_targets:
                rewards[name] = total[j]
                self._returns[name] += total[j]
                terms[name] = end_all or caught_now[j]
                truncs[name] = timeout
                infos[name] = {"reward_terms": {k: c[j] for k, c in cols.items()}}
        if end_all or timeout:
            stats = self.episode_stats(success)
            for name in infos:  # "r" (own return) and "l" (steps) as Stable-Baselines3's Monitor reports them
                infos[name]["episode"] = {**stats, "r": self._returns[name], "l": self.steps}
            self._set_agents([])
        elif n_caught or (broken_now is not None and any(broken_now)):
            self._set_agents([a for a in self.agents if not terms[a]])
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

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
        }

    # actions ----------------------------------------------------------------
    def _active_actions(self, actions: dict, expected: list[str], known: list[str]) -> dict:
        """`actions` restricted to the `expected` agents. Actions for agents of `known`
        that are done (broken AUVs, caught targets) are ignored; any other extra
        name, or a missing expected agent, raises `ValueError`."""
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict of agent name -> action, got {type(actions).__name__}")
        if actions.keys() == set(expected):
            return actions
        unknown = [a for a in actions if a not in expected and a not in known]
        if unknown:
            raise ValueError(f"actions for unknown agent(s) {unknown}; active agents: {expected}")
        missing = [a for a in expected if a not in actions]
        if missing:
            raise ValueError(f"missing actions for active agent(s) {missing}")
        return {a: actions[a] for a in expected}

    def _commands(self, actions: dict, active: list[tuple[str, int]], n: int, speed: float) -> np.ndarray:
        """Desired velocities (n, 2) in m/s of a team from the actions of its `active`
        (name, row) agents; the other rows are 0."""
        out = np.zeros((n, 2))
        if not active:
            return out
        values = [actions[name] for name, _ in active]
        if self.config.action_type == "discrete":
            for (name, i), a in zip(active, values):
                if isinstance(a, np.ndarray) and a.size == 1:
                    a = a.reshape(()).item()
                if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)) or not 0 <= a < 9:
                    raise ValueError(f"action for {name} must be an integer in [0, 8], got {a!r}")
                out[i] = DISCRETE_HEADINGS[int(a)]
            return out * speed
        flat = _stacked(values)
        if flat is None:  # lists, tuples or odd arrays: check each
            flat = np.array([_continuous_action(name, a) for (name, _), a in zip(active, values)], np.float64)
        rows = self._all_rows[:n] if len(active) == n else np.array([i for _, i in active], np.intp)
        bad = _clip_scale(flat, speed, out, rows)
        if bad >= 0:
            raise ValueError(f"action for {active[bad][0]} contains NaN: {values[bad]!r}")
        return out

    def _scripted_pursuers(self) -> np.ndarray:
        """Pursuer commands from `pursuer_policy` (working AUVs), or zeros."""
        cfg = self.config
        if self.pursuer_policy is None:
            return np.zeros((cfg.n_auvs, 2))
        working = [(n, i) for i, n in enumerate(self.auv_names) if self.world.auv_working[i]]
        acts = self.pursuer_policy.act({n: self.perception.observations[i] for n, i in working})
        try:
            acts = self._active_actions(acts, [n for n, _ in working], self.auv_names)
        except ValueError as e:
            raise ValueError(f"pursuer_policy returned bad actions: {e}") from None
        return self._commands(acts, working, cfg.n_auvs, cfg.auv_speed)

    # observations -------------------------------------------------------------
    def _set_agents(self, agents: list[str]) -> None:
        """The agents still in the episode (and the active AUVs and targets with their indices)."""
        self.agents = agents
        self._agent_set = set(agents)
        self._active_auvs = [(a, self._index[a]) for a in agents if a[0] == "a"]
        self._active_targets = [(a, self._index[a]) for a in agents if a[0] == "t"]

    def _observations(self) -> dict[str, np.ndarray]:
        rows = self.perception.observations  # (A, size), broken AUVs too (for their final step)
        out = {n: rows[i] for n, i in self._active_auvs}  # empty unless the pursuers learn
        if self.targets_learn:
            rows = self._target_observations()
            out.update({n: rows[j] for n, j in self._active_targets})
        return out

    def _target_observations(self) -> np.ndarray:
        cfg, w, lay, seen = self.config, self.world, self._layouts["targets"], self.perception
        size, vs = cfg.area_size, lay.vel_scale
        out = np.empty((cfg.n_targets, lay.size), np.float32)
        part = lay.parts
        out[:, part["position"][0]] = w.target_pos * (2.0 / size) - 1.0
        out[:, part["velocity"][0]] = w.target_vel * (1.0 / vs)
        out[:, part["sonar"][0]] = seen.rays[cfg.n_auvs:] * (1.0 / cfg.sensing_range)
        rel = -seen.rel  # (T, A, 2) AUV minus target
        sensed = ((seen.d2 <= cfg.target_sensing_range ** 2) & w.auv_working[None]).astype(float)
        tab = np.empty((cfg.n_targets, cfg.n_auvs, 5))
        tab[:, :, 0] = sensed
        tab[:, :, 1:3] = rel * (sensed[..., None] / size)
        tab[:, :, 3:5] = w.auv_vel[None] * (sensed[..., None] / vs)
        out[:, part["pursuers"][0]] = tab.reshape(cfg.n_targets, -1)
        out[:, part["time"][0]] = w.time / cfg.time_limit
        np.maximum(out, lay.low, out=out)
        np.minimum(out, lay.high, out=out)
        return out

    def _own_terms(self, contacts: list[float], approach: list[float]) -> tuple[list[dict], list[float]]:
        """Each AUV's own reward terms and their sums."""
        if contacts is approach is self._no_contacts:
            return self._quiet_terms
        own = pursuer_own_terms(self.config, contacts, approach)
        return own, [sum(t.values()) for t in own]

    def _approach(self) -> list[float]:
        """Metres each AUV got closer to its nearest known free target this step."""
        if self.config.reward_approach == 0:
            return self._no_contacts
        near = self._nearest_known_target_distance()
        known = np.isfinite(near) & np.isfinite(self._near_target)  # inf until a target is known
        gain = np.where(known, self._near_target - np.where(known, near, 0.0), 0.0)
        self._near_target = near
        return gain.tolist()

    def _nearest_known_target_distance(self) -> np.ndarray:
        """(A,) distance from each AUV to its nearest found, free target (inf if none)."""
        if self.config.reward_approach == 0:
            return np.zeros(self.config.n_auvs)
        kn = self.knowledge
        known = kn.known & self.world.target_free  # (A, T)
        d = np.linalg.norm(self.world.auv_pos[:, None] - kn.pos, axis=2)
        return np.where(known, d, np.inf).min(axis=1)

    # state ------------------------------------------------------------------
    def _make_state_space(self) -> spaces.Box:
        c = self.config
        self._obstacle_slots = c.obstacle_count_range[1] if c.obstacles is None else len(c.obstacles)
        n = (c.n_auvs * 5 + c.n_targets * 7 + len(c.dynamic_obstacles) * 5 + self._obstacle_slots * 3
             + c.map_cells ** 2 + 1)
        return spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)

    def state(self) -> np.ndarray:
        """Global state in [-1, 1]: per AUV (x, y, vx, vy, working), per target
        (x, y, vx, vy, found, caught, hold fraction), per moving obstacle
        (x, y, r, vx, vy), per static obstacle slot (x, y, bounding radius; zeros
        if unused), the coarse explored map, time. Positions map [0, size] to
        [-1, 1]; velocities divide by the observation's `vel_scale`."""
        if self.world is None:
            raise RuntimeError("call reset() before state()")
        c, w = self.config, self.world
        size, vs = c.area_size, self._layouts["pursuers"].vel_scale
        pos = lambda q: q * (2.0 / size) - 1.0  # noqa: E731
        bounds = self.layout.obstacle_bounds()
        slots = np.zeros(self._obstacle_slots * 3)
        b = np.hstack([pos(bounds[:, :2]), bounds[:, 2:] / size]).ravel()
        slots[: len(b)] = b
        d = w.dyn_state
        parts = [
            np.hstack([pos(w.auv_pos), w.auv_vel / vs, w.auv_working[:, None]]).ravel(),
            np.hstack([pos(w.target_pos), w.target_vel / vs, self.knowledge.found[:, None],
                       ~w.target_free[:, None], (self.hold / c.capture_hold_steps)[:, None]]).ravel(),
            np.hstack([pos(d[:, :2]), d[:, 2:3] / size, d[:, 3:] / vs]).ravel(),
            slots,
            self.explored.coarse.ravel(),
            [min(w.time / c.time_limit, 1.0)],
        ]
        return np.clip(np.concatenate(parts), -1.0, 1.0).astype(np.float32)

    # rendering ----------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        """Plain arrays describing the world now (for renderers and figures)."""
        w = self.world
        return {
            "size": self.config.area_size,
            "explore_cell": self.config.explore_cell,
            "sensing_range": self.config.sensing_range,
            "capture_radius": self.config.capture_radius,
            "auv_radius": self.config.auv_radius,
            "target_radius": self.config.target_radius,
            "circles": self.layout.circles,
            "polygons": self.layout.polygons,
            "dynamic": w.dyn_state[:, :3].copy(),
            "auv_pos": w.auv_pos.copy(),
            "auv_working": w.auv_working.copy(),
            "target_pos": w.target_pos.copy(),
            "target_found": self.knowledge.found.copy(),
            "target_caught": ~w.target_free,
            "explored": self.explored.explored & self.explored.free,
            "trails": np.array(self._trail),  # (steps + 1, A + T, 2)
            "time": w.time,
        }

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
