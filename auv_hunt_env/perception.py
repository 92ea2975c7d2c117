"""The env's per-step perception as one compiled call.

After physics, a step runs, in order, kernels that their modules own: the
sonar sweep of every body (`geometry`), the target-AUV offsets, communication
groups, explored map and views, and what each AUV knows of the targets
(`sensing`), the capture test (`rules`) and the pursuers' observations
(`observation`). With 8 bodies and 16 rays the work is a few microseconds;
calling the kernels one by one from Python cost several times that, so
`Perception.run` makes a single call that chains them.
"""

from __future__ import annotations

import numba
import numpy as np

from .config import HuntConfig
from .geometry import Sonar, _sweep
from .observation import ObservationLayout, _fill_pursuers
from .rules import _capture
from .sensing import (
    ExploredMap,
    TeamKnowledge,
    _mark,
    _mark_views,
    _merge_views,
    _sense_targets,
    comm_groups,
    pair_offsets,
)
from .targets import NO_DRAWS, TargetBehaviour, _demands

__all__ = ["Perception"]

_NO_PLAN = np.zeros((0, 2))  # no planned target demands


class Perception:
    """Binds one episode's sonar, explored map, team knowledge and observation
    layout; `run(world, capture)` perceives the world as it is now.

    Updated in place by each run: `rays` (A + T, R) metres, `rel` (T, A, 2)
    target minus AUV, `d2` (T, A) squared distances, `groups` (A,)
    communication groups (and `previous_groups`), `hold` (T,) capture hold
    counts, `new_found` and `caught` (T,) the targets newly found and newly
    caught. `observations` (A, size) float32 is a fresh array each run.
    With the built-in `targets`, a run also plans their next demands
    (`TargetBehaviour.planned`) when no random draw comes before them.
    """

    def __init__(self, cfg: HuntConfig, sonar: Sonar, explored: ExploredMap, knowledge: TeamKnowledge,
                 layout: ObservationLayout, targets: TargetBehaviour | None = None):
        self.cfg, self.explored, self.layout, self.targets = cfg, explored, layout, targets
        self.comm_range = np.inf if cfg.comm_range is None else float(cfg.comm_range)
        n, t = cfg.n_auvs, cfg.n_targets
        self.rays = np.zeros((n + t, cfg.n_rays))
        self.rel, self.d2 = np.zeros((t, n, 2)), np.zeros((t, n))
        self.groups, self.previous_groups = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.hold = np.zeros(t, np.int64)
        self.new_found, self.caught = np.zeros(t, bool), np.zeros(t, bool)
        self._obs_shape = (n, layout.size)
        self._target_args = (targets.range2, cfg.target_speed, cfg.target_wander_speed) if targets else (0.0,) * 3
        self._args = (n, self.rays, self.rel, self.d2, self.groups, self.previous_groups, self.hold, self.new_found,
                      self.caught, *sonar.kernel_args, self.comm_range, knowledge.range2, *knowledge.arrays,
                      *explored.grid_args, *explored.team_args, *explored.view_args, cfg.capture_radius ** 2,
                      cfg.capture_count, cfg.capture_hold_steps, *layout.fill_args)

    def run(self, world, capture: bool = True) -> tuple[int, int, int]:
        """Perceive `world` at its current time; returns the numbers of newly
        explored free cells, newly found targets and newly caught targets
        (`capture=False`: no capture test, all hold counts 0)."""
        targets = self.targets
        self.observations = obs = np.empty(self._obs_shape, np.float32)
        if targets is not None and not targets.draws_next():
            targets.planned = plan = np.empty((self.cfg.n_targets, 2))
            heading, speed = targets.heading, targets.speed
        else:
            plan, heading, speed = _NO_PLAN, NO_DRAWS, NO_DRAWS
        counts = _perceive(world.pos, world.vel, world.moving, world.obstacle_circles(), world.time,
                           world.time / self.layout.time_limit, capture, obs, plan, heading, speed,
                           *self._target_args, *self._args)
        self.explored.n_explored += counts[0]
        return counts


@numba.njit(cache=True, nogil=True)
def _perceive(pos, vel, moving, circles, time, time_frac, capture, obs,
              demands, heading, speed, target_range2, flee_speed, wander_speed,  # TargetBehaviour's (if planned)
              n_auvs, rays, rel, d2, groups, previous, hold, new_found, caught,  # Perception's own arrays
              dirs, max_range, size, edges, normals, offsets, starts, ends, centres, radii,  # Sonar.kernel_args
              comm_range, range2, found, sensed, known, kpos, kvel, seen_at,  # TeamKnowledge.arrays
              cell, n, range2_map, pad, stride, win, wx, wy,  # ExploredMap.grid_args
              explored, free, coarse_of, coarse_explored, coarse_free, coarse,  # ExploredMap.team_args
              views, v_free, v_coarse_of, view_counts, v_coarse_free, view_coarse,  # ExploredMap.view_args
              radius2, count, hold_steps,
              inv_size, inv_vs, inv_range, inv_tl, o_sonar, o_targets, o_mates, o_explored, o_time, low, high):
    """`Perception.run`."""
    auv_pos, target_pos, working, free_targets = pos[:n_auvs], pos[n_auvs:], moving[:n_auvs], moving[n_auvs:]
    _sweep(pos, circles, dirs, max_range, size, edges, normals, offsets, starts, ends, centres, radii, rays)
    pair_offsets(target_pos, auv_pos, rel, d2)
    previous[:] = groups
    groups[:] = comm_groups(auv_pos, working, comm_range)
    if views.shape[0]:
        _merge_views(groups, previous, views, v_free, v_coarse_of, view_counts, v_coarse_free, view_coarse)
        _mark_views(auv_pos, working, groups, cell, n, range2_map, pad, stride, win, wx, wy, views, v_free,
                    v_coarse_of, view_counts, v_coarse_free, view_coarse)
    new_cells = _mark(auv_pos[working], cell, n, range2_map, pad, stride, win, wx, wy, explored, free, coarse_of,
                      coarse_explored, coarse_free, coarse)
    new_found[:] = False
    _sense_targets(d2, working, range2, target_pos, vel[n_auvs:], time, groups, found, sensed, known, kpos, kvel,
                   seen_at, new_found)
    if capture:
        n_caught = _capture(d2, working, free_targets, target_pos, auv_pos, radius2, count, hold_steps, hold, caught)
    else:
        hold[:] = 0
        caught[:] = False
        n_caught = 0
    seen = view_coarse if views.shape[0] else coarse.reshape((1, coarse.shape[0]))
    _fill_pursuers(obs, auv_pos, vel[:n_auvs], working, rays, known, ~free_targets | caught, kpos, kvel, seen_at,
                   seen, groups, time, time_frac, inv_size, inv_vs, inv_range, inv_tl, o_sonar, o_targets, o_mates,
                   o_explored, o_time, low, high)
    if demands.shape[0]:
        _demands(heading, speed, NO_DRAWS, wander_speed, rel, d2, working, rays[n_auvs:], dirs, target_range2,
                 flee_speed, demands)
    return new_cells, new_found.sum(), n_caught
