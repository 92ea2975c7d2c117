"""Current-aware control: each AUV estimates the ocean current from its own motion and cancels it.

No oracle: an AUV knows only its own commands and its observed (ground) velocity.
It models its water-relative velocity ("thrust") with the env's acceleration ramp
(the thrust moves straight toward the last command by at most `auv_speed * dt /
accel_time` per control step), and each step takes `v_observed - thrust` as a sample
of the current at its position; the estimate is an exponential moving average of
the samples (the first sample counts fully). A contact moves an AUV as a current
would, so no sample is taken while it is within `CONTACT_MARGIN` of touching a
teammate, a target it sees or a sonar surface, and from the third sample on one
update moves the estimate by at most `current_clip` m/s. Targets drift too: a target
unseen for longer than the 4 s of velocity extrapolation is predicted carried by the
current estimated nearest to it (`drift`).

Compensation (`current_compensation`) turns a demanded ground velocity `v` into a
water-relative command: the ground velocity it asks for is along `v`, at `|v|` where
that can be reached, and a full-speed demand (`|v| = v_A`) gets the fastest ground
speed along `v` (full thrust, the cross-track current cancelled: faster than `v_A`
downstream), blended in as `(|v| / v_A)^current_boost` so that slow, careful demands
(near obstacles, in ring slots) are met as asked. The command is that ground velocity
minus the estimated current. `compensate_explorers=False` leaves the explorers'
demands as they are (hunters only). The drift-aware search (`current_search`,
`search.py`) uses the same estimates; `ipf_current` turns on both.

Off by default: with no current the estimate is not exactly zero (the observation is
float32), so switching it on would change today's decisions by rounding noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_hunt_env import HuntConfig
from auv_hunt_env.jit import falses

from ..protocol import DISCRETE_ACTIONS, TeamView, njit

__all__ = ["CurrentParams", "CurrentEstimator", "compensate", "CONTACT_MARGIN"]

CONTACT_MARGIN = 0.25  # m beyond touching within which an AUV's own-motion sample is not taken


@dataclass(frozen=True)
class CurrentParams:
    """Current compensation and drift-aware search: switches and gains (shared by the field controllers)."""

    current_compensation: bool = False  # estimate the current from own motion and subtract it
    current_search: bool = False  # search where the estimated current carries unfound targets (`search.py`)
    compensate_explorers: bool = True  # with current_compensation: explorers' demands too (False: hunters only)
    current_gain: float = 0.3  # EMA weight of each new sample of the current
    current_boost: float = 4.0  # exponent p of the full-thrust blend (|v| / v_A)^p (see `compensate`)
    current_clip: float = 0.005  # m/s: largest change of an estimate per step (contacts are not the current)
    search_particles: int = 2048  # particles of the drift-aware search
    search_diffusion: float = 0.05  # m^2/s random walk of the particles (the targets' wander)
    search_threshold: float = 0.3  # a cell is a search candidate at this fraction of its initial particles
    search_weight: float = 0.5  # cost of a search cell: time to reach it / (its share of the particles)^weight
    search_drift: bool = True  # the particles drift with the estimated current (False: they only wander)
    search_pull: bool = True  # the exploring pull's A_u/A is the fraction of candidate cells (False: unexplored)

    _RANGES = {"current_gain": (0.01, 1.0), "current_boost": (0.0, 64.0), "current_clip": (1e-6, 10.0),
               "search_particles": (1, 1_000_000), "search_diffusion": (0.0, 10.0), "search_threshold": (0.0, 100.0),
               "search_weight": (0.0, 8.0)}
    _INTS = ("search_particles",)
    _BOOLS = ("current_compensation", "current_search", "compensate_explorers", "search_drift", "search_pull")


class CurrentEstimator:
    """Per-AUV thrust model and current estimate (m/s), from own commands and observed velocity."""

    def __init__(self, config: HuntConfig, gain: float, boost: float = 4.0, clip: float = 0.005):
        n = config.n_auvs
        accel_time = config.accel_time if config.accel_time is not None else config.dt
        self.max_dv = config.auv_speed * config.dt / accel_time  # thrust change per control step
        self.speed, self.gain, self.boost, self.clip = config.auv_speed, gain, boost, clip
        # centre distances below which an AUV touches a teammate, a target or a surface (sonar ranges are
        # centre to surface), with a margin
        m = config.auv_radius + CONTACT_MARGIN
        self.reach = np.array([config.auv_radius + m, config.target_radius + m, m])
        self.discrete = config.action_type == "discrete"
        self.thrust = np.zeros((n, 2))
        self.estimate = np.zeros((n, 2))
        self.command = np.zeros((n, 2))
        self.samples = np.zeros(n, np.int64)  # 0: no command sent yet

    def observe(self, view: TeamView) -> None:
        """Ramp each acting AUV's thrust toward its last command and fold in the new sample, unless the AUV
        touches something (a contact moves it as much as a current would)."""
        rows = np.flatnonzero(view.acting)
        fresh = view.t_found & (view.t_age < 1.0)
        touching = _touching(rows, view.present, view.pos, view.working, view.t_pos[fresh], view.sonar, self.reach)
        _observe(self.thrust, self.estimate, self.command, self.samples, view.present[rows], view.vel, touching,
                 self.max_dv, self.gain, self.clip)

    def compensate(self, view: TeamView, vel: np.ndarray) -> np.ndarray:
        """(P, 2) water-relative commands for the demanded ground velocities `vel` of the present AUVs."""
        return compensate(vel, self.estimate[view.present], self.speed, self.boost)

    def drift(self, view: TeamView, est: np.ndarray, area: float) -> np.ndarray:
        """Target estimates `est` (T, 2) carried on by the current for the time since they were seen (beyond
        the 4 s of velocity extrapolation): targets drift like the AUVs. The current is the estimate of the
        working AUV nearest each target; the result stays 0.5 m inside the area."""
        late = np.maximum(view.t_age - 4.0, 0.0)
        who = np.flatnonzero(view.working & (self.samples > 1))
        if not len(who) or not late.any():
            return est
        near = who[np.argmin(((view.pos[who][None] - est[:, None]) ** 2).sum(axis=2), axis=1)]
        return np.clip(est + self.estimate[near] * late[:, None], 0.5, area - 0.5)

    def commanded(self, view: TeamView, actions: dict) -> None:
        """Remember the commands (m/s) the actions ask for, as the env reads them."""
        for i, name in zip(view.present[view.acting], np.asarray(view.names)[view.acting]):
            a = actions[name]
            if self.discrete:
                self.command[i] = DISCRETE_ACTIONS[int(a)] * self.speed
            else:
                a = np.asarray(a, np.float64)
                n = math.hypot(a[0], a[1])
                self.command[i] = a * (self.speed / n if n > 1.0 else self.speed)
            self.samples[i] = max(self.samples[i], 1)


def compensate(vel: np.ndarray, current: np.ndarray, vmax: float, boost: float = 4.0) -> np.ndarray:
    """(P, 2) commands u (|u| <= vmax) with u + current along each demanded ground velocity (P, 2)."""
    return _compensate(np.asarray(vel, np.float64), np.asarray(current, np.float64), float(vmax), float(boost))


@njit
def _touching(rows, present, pos, working, targets, sonar, reach):
    """(len(rows),) bool: the present AUVs `rows` (indices into `present`) within `reach` (3,) of a working
    teammate, one of the `targets` (K, 2) or a sonar surface."""
    out = falses(len(rows))
    for k in range(len(rows)):
        r = rows[k]
        i = present[r]
        for j in range(len(pos)):
            if j != i and working[j] and (pos[j, 0] - pos[i, 0]) ** 2 + (pos[j, 1] - pos[i, 1]) ** 2 < reach[0] ** 2:
                out[k] = True
        for j in range(len(targets)):
            if (targets[j, 0] - pos[i, 0]) ** 2 + (targets[j, 1] - pos[i, 1]) ** 2 < reach[1] ** 2:
                out[k] = True
        for q in range(sonar.shape[1]):
            if sonar[r, q] < reach[2]:
                out[k] = True
    return out


@njit
def _observe(thrust, estimate, command, samples, auvs, vel, touching, max_dv, gain, clip):
    """`CurrentEstimator.observe` for the AUVs `auvs` (not updating the estimate of those `touching`); from the
    third sample on, each update moves the estimate by at most `clip` (m/s)."""
    for k in range(len(auvs)):
        i = auvs[k]
        if samples[i] == 0:
            continue
        dx, dy = command[i, 0] - thrust[i, 0], command[i, 1] - thrust[i, 1]
        frac = min(1.0, max_dv / max(math.sqrt(dx * dx + dy * dy), 1e-12))
        thrust[i, 0] += frac * dx
        thrust[i, 1] += frac * dy
        if touching[k]:
            continue
        g = max(gain, 1.0 / samples[i])
        s0 = g * (vel[i, 0] - thrust[i, 0] - estimate[i, 0])
        s1 = g * (vel[i, 1] - thrust[i, 1] - estimate[i, 1])
        n = math.sqrt(s0 * s0 + s1 * s1)
        if samples[i] > 2 and n > clip:  # a contact, not the current: move by at most `clip`
            s0, s1 = s0 * clip / n, s1 * clip / n
        estimate[i, 0] += s0
        estimate[i, 1] += s1
        samples[i] += 1


@njit
def _compensate(vel, cur, vmax, boost):
    """`compensate`: the ground speed along each demand's direction d is min(|v|, g_max) +
    max(g_max - vmax, 0) (|v| / vmax)^boost, g_max the fastest ground speed along d (full thrust, the
    cross-track current cancelled), and the command is that ground velocity minus the current."""
    out = np.empty_like(vel)
    for r in range(len(vel)):
        c0, c1 = cur[r, 0], cur[r, 1]
        nv = math.sqrt(vel[r, 0] ** 2 + vel[r, 1] ** 2)
        u0, u1 = vel[r, 0] - c0, vel[r, 1] - c1
        if nv > 1e-12:
            d0, d1 = vel[r, 0] / nv, vel[r, 1] / nv
            par = c0 * d0 + c1 * d1
            p0, p1 = c0 - par * d0, c1 - par * d1  # cross-track part of the current
            g_max = math.sqrt(max(vmax * vmax - p0 * p0 - p1 * p1, 0.0)) + par
            if g_max > 0.0:
                s = min(nv / vmax, 1.0)  # demands beyond vmax count as full speed
                g = min(nv, vmax, g_max) + max(g_max - vmax, 0.0) * s ** boost
                u0, u1 = g * d0 - c0, g * d1 - c1
        n = math.sqrt(u0 * u0 + u1 * u1)
        if n > vmax:  # rounding, or a current too strong to hold the direction
            u0, u1 = u0 * vmax / n, u1 * vmax / n
        out[r, 0], out[r, 1] = u0, u1
    return out
