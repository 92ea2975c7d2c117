"""A filter of noisy target sightings (`position_noise`), in the scripted teams' memory.

With `position_noise = sigma` every sighting of a target is off by a fresh Gaussian error of sigma metres
per axis, while its velocity is exact (README, sensor limits). The ring slots (3-3.5 m from the target)
are placed around the sighting, so with sigma near the ring radius each slot jumps by about a ring radius
every step and the hunters never settle: IPF's success falls to 0% at 3 m without a filter.

`SightingFilter` runs one scalar Kalman filter per target and axis on the shared sightings, with the
exact velocity as the motion model: between two sightings dt apart the estimate moves by the mean of the
two velocities times dt and its variance grows by `q dt` (`sighting_q`, m^2/s: what the velocity does not
explain, e.g. contacts and turns within a step); a sighting with variance sigma^2 is then folded in with
the gain K = P / (P + sigma^2). The first sighting (and one after a gap long enough for P to dwarf
sigma^2) is taken as it is. The filtered position replaces the sighting in the team's view; a target not
sighted this step keeps the estimate of its last sighting (the controllers extrapolate it as before). A
sighting is new when it was made (time - age) after the one the estimate holds, so delayed sharing
(`share_delay`) and missed detections work the same way.

Off when there is no noise (`position_noise = 0`: nothing to filter, decisions bit for bit as without the
filter) or with `sighting_filter=False`. The filter knows sigma from the config, as a team knows its
sensors' specification.
"""

from __future__ import annotations

import math

import numpy as np

from ..protocol import TeamView, njit

__all__ = ["SightingFilter"]


class SightingFilter:
    """Per-target position estimates (T, 2), their variance (T,) and the time of the sighting they hold."""

    def __init__(self, n_targets: int, sigma: float, q: float, dt: float):
        self.r = sigma * sigma
        self.q = q
        self.fresh_age = dt / 2  # sightings are whole control steps apart
        self.pos = np.zeros((n_targets, 2))
        self.vel = np.zeros((n_targets, 2))
        self.var = np.full(n_targets, np.inf)  # inf: no sighting yet
        self.stamp = np.full(n_targets, -np.inf)

    def apply(self, view: TeamView) -> None:
        """Fold this step's sightings into the estimates and write them into `view.t_pos` (in place)."""
        _filter(self.pos, self.vel, self.var, self.stamp, view.t_found, view.t_pos, view.t_vel, view.t_age,
                view.time, self.fresh_age, self.r, self.q)

    def merge(self, other: SightingFilter) -> None:
        """Keep, per target, the estimate of the newer sighting."""
        newer = other.stamp > self.stamp
        for a in ("pos", "vel", "var", "stamp"):
            getattr(self, a)[newer] = getattr(other, a)[newer]


@njit
def _filter(pos, vel, var, stamp, found, t_pos, t_vel, t_age, time, fresh_age, r, q):
    """`SightingFilter.apply`: for each found target with a sighting newer than its estimate's (by more than
    `fresh_age`: the view's times are float32-rounded), predict with the mean of the old and new velocity over
    the time between the sightings, then correct with gain P / (P + r); every found target's `t_pos` becomes
    its estimate."""
    for j in range(len(found)):
        if not found[j]:
            continue
        seen = time - t_age[j]  # when the sighting in the view was made
        if seen > stamp[j] + fresh_age:
            if not math.isfinite(var[j]):
                pos[j, 0], pos[j, 1] = t_pos[j, 0], t_pos[j, 1]
                var[j] = r
            else:
                gap = seen - stamp[j]
                px = pos[j, 0] + 0.5 * (vel[j, 0] + t_vel[j, 0]) * gap
                py = pos[j, 1] + 0.5 * (vel[j, 1] + t_vel[j, 1]) * gap
                p = var[j] + q * gap
                k = p / (p + r)
                pos[j, 0] = px + k * (t_pos[j, 0] - px)
                pos[j, 1] = py + k * (t_pos[j, 1] - py)
                var[j] = (1.0 - k) * p
            vel[j, 0], vel[j, 1] = t_vel[j, 0], t_vel[j, 1]
            stamp[j] = seen
        if math.isfinite(var[j]):
            t_pos[j, 0], t_pos[j, 1] = pos[j, 0], pos[j, 1]
