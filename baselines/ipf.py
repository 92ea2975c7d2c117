"""IPF: the paper's improved potential field (SPEC 6.1).

Explorers follow the eq. 2 exploring pull toward the nearest unexplored cell
(not taken by another explorer, our cooperative reading of "deterministic from
shared knowledge"), plus the pushes of the three degrees (eq. 3 first case,
gain `G(H)`). Hunters are assigned by `TaskAssigner` and take evenly spaced
ring slots around their target. The ring is closed in stages so the target
is not driven off before the team is in place:

- team short of K: slots on a waiting ring just outside the target's sensing
  range (the target is not disturbed; it only flees from AUVs it senses);
- team complete: the ring shrinks at `shrink_speed` while every hunter is
  within `slot_tolerance` of its slot (or after `shrink_patience` s anyway),
  down to `ring_radius` (3.5 m), then to `final_radius` once the hunters
  encircle the target.

Near a wall or obstacle (target within `align_distance` of the nearest
surface: walls from the config, obstacles from the team's sonar memory) the
ring is turned symmetric about the surface normal and slots that would lie in
or too near the surface are pulled in radially. A target pinned against a
surface (closer than `pin_enter`; it cannot be surrounded by an even
ring there) is captured where it stands: two flankers at `flank_radius`,
level with it along the surface but slightly on the surface side (bearing
< 90 deg from the surface direction, so no bearing gap reaches 180 deg), the
others at the ring radius on the open side; the target keeps pressing into
the surface and stays put. (Our addition: the paper does not discuss walls.)
Slots stay `wall_margin` inside the area (flankers: the safety clearance).
Obstacle field and escape as in `pf.ScriptedTeam`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import fields as F
from . import kernels as K
from .assignment import TaskAssigner
from .pf import FieldParams, ScriptedTeam
from .protocol import TeamView

__all__ = ["IPF", "IPFParams", "RingMixin"]


@dataclass(frozen=True)
class RingParams:
    ring_radius: float = 3.5
    final_radius: float = 3.0
    wait_margin: float = 1.0  # waiting ring = max(sensing ranges) + this
    shrink_speed: float = 0.1  # m/s
    slot_tolerance: float = 2.5
    shrink_patience: float = 40.0
    wall_margin: float = 1.5
    feed_forward: float = 1.0
    align_distance: float = 6.0  # target this close to a surface: ring symmetric about its normal
    pin_enter: float = 2.5  # target pinned this close to a surface: capture it there (flankers)
    pin_exit: float = 4.0
    pin_ring: float = 8.0  # only once the ring is this tight (also the surface search radius)
    flank_radius: float = 2.0  # flankers' distance from a pinned target

    _RANGES = {"ring_radius": (0.5, 50.0), "final_radius": (0.5, 50.0), "wait_margin": (-20.0, 50.0),
             "shrink_speed": (0.001, 5.0), "slot_tolerance": (0.1, 50.0), "shrink_patience": (0.0, 6000.0),
             "wall_margin": (0.0, 20.0), "feed_forward": (0.0, 2.0), "align_distance": (0.0, 50.0),
             "pin_enter": (0.0, 20.0), "pin_exit": (0.0, 30.0), "pin_ring": (1.0, 50.0),
             "flank_radius": (1.0, 15.0)}


@dataclass(frozen=True)
class IPFParams(FieldParams, RingParams):
    """IPF parameters (SPEC 6.1 defaults)."""

    w_dispersion: float = 0.3  # push weights, fractions of v_A
    w_homodromous: float = 0.2
    w_district: float = 0.4
    dispersion_window: int = 200
    sigma_floor: float = 0.02
    n_districts: int = 4
    homodromous_radius: float = 30.0

    _RANGES = {"w_dispersion": (0.0, 2.0), "w_homodromous": (0.0, 2.0), "w_district": (0.0, 2.0),
               "dispersion_window": (1, 100000), "sigma_floor": (1e-6, 1.0), "n_districts": (1, 64),
               "homodromous_radius": (0.0, 1e4)}
    _INTS = ("dispersion_window", "n_districts")

    def __post_init__(self) -> None:
        super().__post_init__()
        if math.isqrt(self.n_districts) ** 2 != self.n_districts:
            raise ValueError(f"n_districts must be a square number in [1, 64], got {self.n_districts}")


class RingMixin:
    """Assignment and staged ring slots, shared by IPF and PSO."""

    def _reset_ring(self) -> None:
        self.assigner = TaskAssigner(self.config.capture_count)
        self.ring_r: dict[int, float] = {}
        self.ring_closing: dict[int, bool] = {}
        self.ring_wait: dict[int, float] = {}
        self.ring_pinned: dict[int, bool] = {}

    @property
    def assignment(self) -> dict[int, list[int]]:
        """Target index -> hunter AUV indices (current)."""
        return {j: list(t) for j, t in self.assigner.teams.items()}

    @property
    def assignment_log(self) -> list[tuple[float, int, tuple[int, ...], tuple[int, ...]]]:
        """(time_s, target, added AUVs, removed AUVs) for every change."""
        return self.assigner.log

    def hunter_goals(self, view: TeamView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Update the assignment; returns (hunting (A,), slot points (A, 2) NaN for explorers,
        hunter velocity demand (A, 2)). Sets `hunt_ff` (A, 2), the target-velocity feed-forward."""
        c, p, t = self.config, self.params, view.time
        n_auvs = c.n_auvs
        est = self.target_estimate(view)
        self.assigner.update(t, view.pos, view.working, est, view.t_found, view.t_caught)
        hunting = self.assigner.hunting(n_auvs)
        slots = np.full((n_auvs, 2), np.nan)
        vel = np.zeros((n_auvs, 2))
        self.hunt_ff = np.zeros((n_auvs, 2))
        wait_r = max(c.sensing_range, c.target_sensing_range) + p.wait_margin
        for j in [j for j in self.ring_r if j not in self.assigner.teams]:
            del self.ring_r[j], self.ring_closing[j], self.ring_wait[j], self.ring_pinned[j]
        for j, team in self.assigner.teams.items():
            h = np.asarray(team)
            n = len(h)
            centre, hp = est[j], view.pos[h]
            if j not in self.ring_r:
                self.ring_r[j], self.ring_closing[j], self.ring_wait[j], self.ring_pinned[j] = wait_r, False, t, False
            complete = n >= c.capture_count
            self.ring_closing[j] |= complete
            closing = self.ring_closing[j]
            R = self.ring_r[j] if closing else wait_r
            near_pts = self.memory.valid_near(centre, p.pin_ring, t)
            D, n_in = K.nearest_surface_point(centre, float(c.area_size), near_pts)
            th_w = math.atan2(-n_in[1], -n_in[0])  # toward the nearest surface
            pinned = self.ring_pinned[j]
            if closing and complete:
                if pinned and D > p.pin_exit:
                    pinned = False
                elif not pinned and D < p.pin_enter and R < p.pin_ring:
                    pinned = True
            self.ring_pinned[j] = pinned
            need = np.full(n, c.auv_radius + p.wall_margin - 0.5)
            if pinned and n >= 2:
                # pinned: capture it where it is. Two flankers almost level with it along the surface
                # (bearing a < 90 deg from the surface direction, as far round as the clearance allows),
                # the others on the open side; the target keeps pressing the surface.
                flank_need = c.auv_radius + p.safety_margin + 0.15
                cos_a = min(max((D - flank_need) / p.flank_radius, 0.0), 1.0)
                a = max(math.acos(cos_a), math.radians(60.0))
                th_in = math.atan2(n_in[1], n_in[0])
                far = th_in + np.linspace(-math.radians(50), math.radians(50), n - 2) if n > 2 else np.zeros(0)
                ang = np.concatenate([[th_w + a, th_w - a], far])
                rad = np.concatenate([[p.flank_radius] * 2, np.full(n - 2, p.ring_radius)])
                nd = np.concatenate([[flank_need] * 2, np.full(n - 2, need[0])])
                idx = F.match_slots(centre, hp, ang)
                ang, rad, need = ang[idx], rad[idx], nd[idx]
            else:
                if closing and D < p.align_distance:
                    ang0 = th_w + math.pi / n + 2 * math.pi * np.arange(n) / n
                    ang = ang0[F.match_slots(centre, hp, ang0)]
                else:
                    ang = F.ring_slots(centre, hp)
                rad = np.full(n, R)
            pts = K.place_slots(centre, np.cos(ang), np.sin(ang), rad, need, float(c.auv_radius), float(p.wall_margin),
                                float(c.area_size), near_pts if closing else near_pts[:0], _CLEAR_FRACTIONS)
            if closing and complete and not pinned:
                err = np.sqrt(((pts - hp) ** 2).sum(axis=1))
                floor = p.ring_radius
                if R <= p.ring_radius + 1e-9 and _encircles(centre, hp):
                    floor = min(p.final_radius, p.ring_radius)
                inplace = (err < p.slot_tolerance).all()
                if inplace or t - self.ring_wait[j] > p.shrink_patience:
                    self.ring_r[j] = max(floor, R - p.shrink_speed * c.dt)
                    if inplace:
                        self.ring_wait[j] = t
            ff = view.t_vel[j] * p.feed_forward if view.t_age[j] < 1.0 else np.zeros(2)
            pull = F.ring_velocity(centre, hp, pts, p.k_pursuit)
            vel[h] = F.clip_norm(ff + pull, c.auv_speed)
            self.hunt_ff[h] = ff
            slots[h] = pts
        return hunting, slots, vel


_CLEAR_FRACTIONS = np.linspace(1.0, 0.0, 12)  # of the slot's radius above 1.2 m, tried largest first


def _encircles(centre: np.ndarray, hunters: np.ndarray) -> bool:
    """Whether the hunters' bearings from `centre` leave no gap of pi or more."""
    rel = hunters - centre
    a = sorted(np.arctan2(rel[:, 1], rel[:, 0]).tolist())
    return max(b - a_ for a_, b in zip(a, a[1:] + [a[0] + 2 * math.pi])) < math.pi


class IPF(RingMixin, ScriptedTeam):
    """The paper's IPF team policy; `assignment` and `assignment_log` show the task allocation."""

    params_cls = IPFParams
    exclusive_goals = True

    def _reset_extra(self) -> None:
        self._reset_ring()
        self.delta_hist = np.zeros(0)
        self.degrees = {"H_D": 1.0, "H_H": 1.0, "H_DD": 1.0}

    def degree_pushes(self, view: TeamView, needed: bool = True) -> np.ndarray:
        """(A, 2) sum of the three degree pushes (m/s) for the working AUVs, from the team-level degrees
        (which are updated every step; `needed=False`: skip the pushes, all zero)."""
        c, p = self.config, self.params
        n = c.n_auvs
        out = np.zeros((n, 2))
        w = np.flatnonzero(view.working)
        if len(w) < 2:
            return out
        pos, vel = view.pos[w], view.vel[w]
        hist = self.delta_hist[len(self.delta_hist) - (p.dispersion_window - 1):] if p.dispersion_window > 1 \
            else self.delta_hist[:0]
        h_d, delta = F.dispersion_degree(pos, hist, math.hypot(c.area_size, c.area_size), p.sigma_floor)
        self.delta_hist = np.append(hist, delta)
        mu = F.mean(self.delta_hist)
        sectors = F.heading_sectors(vel)
        moving = np.count_nonzero(np.hypot(vel[:, 0], vel[:, 1]) > F.MOVING)
        h_h = F.homodromous_degree(sectors) if moving >= 2 else 1.0
        h_dd = F.district_degree(F.district_of(pos, c.area_size, p.n_districts), p.n_districts)
        self.degrees = {"H_D": h_d, "H_H": h_h, "H_DD": h_dd}
        if not needed:
            return out
        nu, au = view.unknown_fraction, view.unexplored_fraction
        v = K.degree_pushes(pos, vel, sectors, F.district_unexplored(view.explored, p.n_districts),
                            bool(delta < mu), p.w_dispersion * F.gain(h_d), p.w_homodromous * F.gain(h_h),
                            p.w_district * F.gain(h_dd) * nu * au, float(p.homodromous_radius), F.SECTORS, F.MOVING,
                            float(c.area_size), math.isqrt(p.n_districts), p.n_districts)
        out[w] = v * c.auv_speed
        return out

    def _velocities(self, view: TeamView) -> np.ndarray:
        hunting, slots, hunt_vel = self.hunter_goals(view)
        explorer = view.working & (hunting < 0)
        egoal = self.explore_goals(view, explorer)
        self.goal[~explorer] = -1
        pull = self.explore_attraction(view, egoal)
        pushes = self.degree_pushes(view, needed=bool(explorer.any()))
        attract = np.where(explorer[:, None], pull + pushes, hunt_vel)
        goal = np.where(explorer[:, None], egoal, slots)
        escaping = self.update_escape(view, goal)
        return self.field_velocity(view, attract[view.present], goal, escaping)
