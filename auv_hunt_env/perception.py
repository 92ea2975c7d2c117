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

__all__ = ["Perception"]


class Perception:
    """Binds one episode's sonar, explored map, team knowledge and observation
    layout; `run(world, hold, capture)` perceives the world as it is now.

    After a run: `rays` (A + T, R) metres, `rel` (T, A, 2) target minus AUV,
    `d2` (T, A) squared distances, `groups` (A,) communication groups (and
    `previous_groups`), `observations` (A, size) float32, a fresh array each run.
    """

    def __init__(self, cfg: HuntConfig, sonar: Sonar, explored: ExploredMap, knowledge: TeamKnowledge,
                 layout: ObservationLayout):
        self.cfg, self.explored, self.layout = cfg, explored, layout
        self.comm_range = np.inf if cfg.comm_range is None else float(cfg.comm_range)
        self._args = (*sonar.kernel_args, self.comm_range, knowledge.range2, *knowledge.arrays, *explored.grid_args,
                      *explored.team_args, *explored.view_args, cfg.capture_radius ** 2, cfg.capture_count,
                      cfg.capture_hold_steps, *layout.fill_args)
        n, t = cfg.n_auvs, cfg.n_targets
        self.groups = np.zeros(n, np.int64)
        self.previous_groups = np.zeros(n, np.int64)
        self.rays = np.zeros((n + t, cfg.n_rays))

    def run(self, world, hold: np.ndarray, capture: bool = True) -> tuple[int, list, np.ndarray, list]:
        """Perceive `world` at its current time; returns (newly explored free
        cells, newly found targets, new capture hold counts, newly caught targets)
        (lists of bools per target; `capture=False`: no capture test, hold 0)."""
        cfg = self.cfg
        self.observations = np.empty((cfg.n_auvs, self.layout.size), np.float32)
        new_found = np.zeros(cfg.n_targets, bool)
        self.previous_groups, self.groups = self.groups, self.previous_groups  # the kernel refills `groups`
        new_cells, self.rel, self.d2, new_hold, caught = _perceive(
            world.pos, world.vel, world.moving, cfg.n_auvs, world.obstacle_circles(), world.time,
            world.time / self.layout.time_limit, capture, np.asarray(hold, np.int64), self.groups,
            self.previous_groups, self.rays, new_found, self.observations, *self._args)
        self.explored.n_explored += new_cells
        return new_cells, new_found.tolist(), new_hold, caught.tolist()


@numba.njit(cache=True, nogil=True)
def _perceive(pos, vel, moving, n_auvs, circles, time, time_frac, capture, hold, groups, previous, rays, new_found,
              obs,
              dirs, max_range, size, edges, normals, offsets, starts, ends, centres, radii,  # Sonar.kernel_args
              comm_range, range2, found, sensed, known, kpos, kvel, seen_at,  # TeamKnowledge.arrays
              cell, n, range2_map, pad, stride, win, wx, wy,  # ExploredMap.grid_args
              explored, free, coarse_of, coarse_explored, coarse_free, coarse,  # ExploredMap.team_args
              views, v_free, v_coarse_of, view_counts, v_coarse_free, view_coarse,  # ExploredMap.view_args
              radius2, count, hold_steps,
              inv_size, inv_vs, inv_range, inv_tl, o_sonar, o_targets, o_mates, o_explored, o_time, low, high):
    """`Perception.run` (the groups of the previous step come in `previous`)."""
    auv_pos, target_pos, working, free_targets = pos[:n_auvs], pos[n_auvs:], moving[:n_auvs], moving[n_auvs:]
    _sweep(pos, circles, dirs, max_range, size, edges, normals, offsets, starts, ends, centres, radii, rays)
    rel, d2 = pair_offsets(target_pos, auv_pos)
    groups[:] = comm_groups(auv_pos, working, comm_range)
    if views.shape[0]:
        _merge_views(groups, previous, views, v_free, v_coarse_of, view_counts, v_coarse_free, view_coarse)
        _mark_views(auv_pos, working, groups, cell, n, range2_map, pad, stride, win, wx, wy, views, v_free,
                    v_coarse_of, view_counts, v_coarse_free, view_coarse)
    new_cells = _mark(auv_pos[working], cell, n, range2_map, pad, stride, win, wx, wy, explored, free, coarse_of,
                      coarse_explored, coarse_free, coarse)
    _sense_targets(d2, working, range2, target_pos, vel[n_auvs:], time, groups, found, sensed, known, kpos, kvel,
                   seen_at, new_found)
    if capture:
        new_hold, caught = _capture(d2, working, free_targets, target_pos, auv_pos, radius2, count, hold, hold_steps)
    else:
        new_hold, caught = np.zeros_like(hold), np.zeros(len(hold), np.bool_)
    seen = view_coarse if views.shape[0] else coarse.reshape((1, coarse.shape[0]))
    _fill_pursuers(obs, auv_pos, vel[:n_auvs], working, rays, known, ~free_targets | caught, kpos, kvel, seen_at,
                   seen, groups, time, time_frac, inv_size, inv_vs, inv_range, inv_tl, o_sonar, o_targets, o_mates,
                   o_explored, o_time, low, high)
    return new_cells, rel, d2, new_hold, caught
