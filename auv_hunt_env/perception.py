"""The env's per-step perception as one compiled call.

After physics, a step runs, in order, kernels that their modules own: the
sonar sweep of every body (`geometry`), the target-AUV offsets, communication
groups, explored map and views, and what each AUV knows of the targets
(`sensing`), the capture test (`rules`), the pursuers' observations
(`observation`) and the built-in targets' next demands (`targets`). With 8
bodies and 16 rays the work is a few microseconds; calling the kernels one by
one from Python cost several times that, so `Perception.run` makes a single
call that chains them. Its argument is a `PerceptionData`: Perception's own
arrays and, as named fields, the bundle of each module it chains.
"""

from __future__ import annotations

import numpy as np

from .config import HuntConfig
from .geometry import Sonar, SonarData, cast_rays, make_sonar_data
from .jit import njit
from .limits import SensorLimits, delay_steps, remember
from .observation import ObservationFill, ObservationLayout, fill_pursuers, make_observation_fill
from .rules import _capture
from .sensing import (
    ExploredMap,
    KnowledgeData,
    MapData,
    TeamKnowledge,
    comm_groups,
    make_knowledge_data,
    make_map_data,
    mark_explored,
    mark_group_views,
    merge_views,
    pair_offsets,
    sense_targets,
)
from .structs import KernelData, bundle
from .targets import TargetBehaviour, TargetData, idle_target_fields, make_target_data, target_demands

__all__ = ["Perception", "PerceptionData"]

_NO_PLAN = np.zeros((0, 2))  # no planned target demands


class PerceptionData(KernelData):
    """`_perceive`'s bundle: `n_auvs`, the capture rule (`capture_radius2` m^2, `capture_count`,
    `capture_hold_steps`, `capture_surround`, `capture_wall_radius` m), `Perception`'s arrays (`rays`, `rel`,
    `d2`, `groups`, `previous_groups`, `hold`, `new_found`, `caught`, `target_steps`) and the bundles of the
    modules it chains: `sonar` (`SonarData`), `knowledge` (`KnowledgeData`), `explored` (`MapData`),
    `fill` (`ObservationFill`), `targets` (`TargetData`)."""

    FIELDS = ("n_auvs", "capture_radius2", "capture_count", "capture_hold_steps", "capture_surround",
              "capture_wall_radius", "rays", "rel", "d2", "groups", "previous_groups", "hold", "new_found", "caught",
              "target_steps", "sonar", "knowledge", "explored", "fill", "targets")


make_perception_data = bundle(PerceptionData)
_OWN = PerceptionData.FIELDS[:-5]  # Perception's own fields; then the five bundles of the modules it chains


@njit
def _new_bundles(own, sonar, knowledge, explored, fill, targets):
    """The `PerceptionData` of the fields `own` and of the bundles made of the other five field tuples,
    and those five: every bundle of an episode from one compiled constructor."""
    s, k, m = make_sonar_data(sonar), make_knowledge_data(knowledge), make_map_data(explored)
    f, t = make_observation_fill(fill), make_target_data(targets)
    return make_perception_data(own + (s, k, m, f, t)), s, k, m, f, t


class Perception:
    """Binds one episode's sonar, explored map, team knowledge and observation
    layout; `run(world, capture)` perceives the world as it is now.

    Updated in place by each run: `rays` (A + T, R) metres, `rel` (T, A, 2)
    target minus AUV, `d2` (T, A) squared distances, `groups` (A,)
    communication groups (and `previous_groups`), `hold` (T,) capture hold
    counts, `new_found` and `caught` (T,) the targets newly found and newly
    caught, `target_steps` (2, T) each target's free steps and, of those, its
    pinned steps (centre within `capture_wall_radius` of a surface).
    `observations` (A, size) float32 is a fresh array each run.
    With the built-in `targets`, a run also plans their next demands
    (`TargetBehaviour.planned`) when no random draw comes before them.
    """

    def __init__(self, cfg: HuntConfig, sonar: Sonar, explored: ExploredMap, knowledge: TeamKnowledge,
                 layout: ObservationLayout, targets: TargetBehaviour | None = None, limits: SensorLimits | None = None):
        self.cfg, self.explored, self.layout, self.targets = cfg, explored, layout, targets
        self.limits = limits if limits is not None else SensorLimits(cfg)
        n, t = cfg.n_auvs, cfg.n_targets
        self.rays = np.zeros((n + t, cfg.n_rays))
        self.rel, self.d2 = np.zeros((t, n, 2)), np.zeros((t, n))
        self.groups, self.previous_groups = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.hold = np.zeros(t, np.int64)
        self.new_found, self.caught = np.zeros(t, bool), np.zeros(t, bool)
        self.target_steps = np.zeros((2, t), np.int64)
        self.observations = np.zeros((n, layout.size), np.float32)
        self._base_shape = (n, layout.base.size)  # the kernel fills the unpadded layout; `layout.pad` pads it
        own = dict(
            n_auvs=n, capture_radius2=float(cfg.capture_radius ** 2),
            capture_count=int(cfg.capture_count), capture_hold_steps=int(cfg.capture_hold_steps),
            capture_surround=cfg.capture_rule == "surround", capture_wall_radius=float(cfg.capture_wall_radius),
            rays=self.rays, rel=self.rel, d2=self.d2, groups=self.groups, previous_groups=self.previous_groups,
            hold=self.hold, new_found=self.new_found, caught=self.caught, target_steps=self.target_steps)
        own = tuple(own[k] for k in _OWN)
        fields = (sonar.kernel_fields, knowledge.kernel_fields, explored.kernel_fields, layout.base.fill_fields(),
                  targets.kernel_fields if targets is not None else idle_target_fields())
        p, *bundles = _new_bundles(own, *fields)
        s, k, m, f, t = (cls.adopt(b, v) for cls, b, v in
                         zip((SonarData, KnowledgeData, MapData, ObservationFill, TargetData), bundles, fields))
        sonar.kernel_data, knowledge.kernel_data, explored.kernel_data = s, k, m
        if targets is not None:
            targets.kernel_data = t
        self.kernel_data = PerceptionData.adopt(p, own + (s, k, m, f, t))
        # None: a code path this config does not take, so `_perceive` compiles without it (numba prunes the
        # branch on a None argument): the flood fill of finite-range groups, the per-AUV views
        self._comm = None if cfg.comm_range is None else float(cfg.comm_range)
        self._views = explored.kernel_data if explored.n_views else None
        self._limits = self.limits.kernel_data  # a `LimitsData`, or None: no limit is on, none of their code compiled
        self._delayed = self.limits.kernel_data if delay_steps(cfg) > 0 else None  # the delay ring of shared info
        self._seen = explored.coarse_views()  # (n_views or 1, map cells): the coarse map each AUV's observation shows

    @property
    def pinned_fraction(self) -> float:
        """The mean over targets with a free step of the fraction of their free steps spent pinned (centre within
        `capture_wall_radius` of a wall, obstacle or broken AUV); 0.0 before any."""
        free, pinned = self.target_steps
        seen = free > 0
        return float((pinned[seen] / free[seen]).mean()) if seen.any() else 0.0

    def run(self, world, capture: bool = True) -> tuple[int, int, int]:
        """Perceive `world` at its current time; returns the numbers of newly
        explored free cells, newly found targets and newly caught targets
        (`capture=False`: no capture test, all hold counts 0)."""
        targets = self.targets
        obs = np.empty(self._base_shape, np.float32)
        plan = _NO_PLAN
        if targets is not None and not targets.draws_next():
            targets.planned = plan = np.empty((self.cfg.n_targets, 2))
        counts = _perceive(self.kernel_data, self._comm, self._views, self._seen, self._limits, self._delayed,
                           world.pos, world.vel,
                           world.moving, world.obstacle_circles(), world.time, world.time / self.layout.time_limit,
                           capture, obs, plan if targets is not None else None)
        self.observations = self.layout.pad(obs) if self.layout.padded else obs
        self.explored.n_explored += counts[0]
        return counts


@njit
def _perceive(p, comm_range, views, seen, limits, delayed, pos, vel, moving, circles, time, time_frac, capture, obs,
              plan):
    """`Perception.run` with `p` its `PerceptionData`; `plan` (T, 2) gets the built-in targets'
    next demands (an empty `plan`: none planned; None: no built-in targets). `comm_range` None: one
    group (an infinite range); `views` (`p.explored` or None): the per-AUV views are kept; `seen`:
    the coarse map rows the observations show (`ExploredMap.coarse_views`); `limits` (`LimitsData`, or None
    when every sensor limit is off); `delayed` (`limits` or None): a `share_delay` is on, so this step's
    states go into its ring."""
    n_auvs, rays, rel, d2, groups, previous = p.n_auvs, p.rays, p.rel, p.d2, p.groups, p.previous_groups
    hold, new_found, caught, explored = p.hold, p.new_found, p.caught, p.explored
    auv_pos, target_pos, working, free_targets = pos[:n_auvs], pos[n_auvs:], moving[:n_auvs], moving[n_auvs:]
    cast_rays(pos, circles, p.sonar, rays)
    pair_offsets(target_pos, auv_pos, rel, d2)
    if comm_range is None:
        for i in range(n_auvs):
            previous[i], groups[i] = groups[i], 0
    else:
        labels = comm_groups(auv_pos, working, comm_range)
        for i in range(n_auvs):
            previous[i], groups[i] = groups[i], labels[i]
    if views is not None:
        merge_views(groups, previous, views)
        mark_group_views(auv_pos, working, groups, views)
    new_cells = mark_explored(auv_pos, working, explored)
    n_targets = new_found.shape[0]
    for j in range(n_targets):
        new_found[j] = False
    sense_targets(d2, working, target_pos, vel[n_auvs:], time, groups, p.knowledge, new_found, limits)
    if capture:
        n_caught = _capture(d2, working, free_targets, target_pos, auv_pos, p.capture_radius2, p.capture_count,
                            p.capture_hold_steps, p.capture_surround, p.capture_wall_radius, p.sonar.size, circles,
                            p.sonar.edges, hold, caught, p.target_steps)
    else:
        for j in range(n_targets):
            hold[j], caught[j] = 0, False
        n_caught = 0
    fill_pursuers(obs, p.fill, auv_pos, vel[:n_auvs], working, rays, p.knowledge, free_targets, caught, seen,
                  groups, time, time_frac, limits)
    if delayed is not None:
        remember(delayed, auv_pos, vel[:n_auvs], working, p.knowledge)
    if plan is not None and plan.shape[0]:
        target_demands(p.targets, np.empty(0), rel, d2, working, rays[n_auvs:], p.sonar.dirs, plan)
    n_found = 0
    for j in range(n_targets):
        n_found += new_found[j]
    return new_cells, n_found, n_caught
