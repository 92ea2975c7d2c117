"""The pursuit ring of IPF and PSO: hunters assigned to targets (`assignment.TaskAssigner`), placed in ring slots.

Each team's hunters take evenly spaced ring slots around their target
(`RingMixin.hunter_goals`). The ring is closed in stages so the target is not
driven off before the team is in place:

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

Every rule here beyond the paper's "pull toward evenly spaced ring slots" has a
switch in `RingParams` (`waiting_ring`, `ring_staging`, `wall_capture`,
`wall_align`); all off, the hunters take slots at `ring_radius` from the moment
they are assigned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_hunt_env.rules import encircled

from ..protocol import TeamView, helper, mean, njit
from .assignment import TaskAssigner
from .fields import clip_norm, f64, unit_xy

__all__ = ["RingParams", "RingMixin", "ring_slots", "match_slots", "ring_velocity"]


# ring ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RingParams:
    """The staged pursuit ring of IPF and PSO (lengths in metres, times in seconds)."""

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
    # rules beyond the paper (switches for the ablation; docs/design.md "Deviations from the paper")
    waiting_ring: bool = True  # a team short of K waits outside the target's sensing range (off: closes at once)
    ring_staging: bool = True  # the closing ring shrinks in stages to ring_radius, then final_radius (off:
    #                            ring_radius at once)
    wall_capture: bool = True  # a target pinned against a surface is captured there (flankers)
    wall_align: bool = True  # near a surface the ring turns symmetric about its normal

    _BOOLS = ("waiting_ring", "ring_staging", "wall_capture", "wall_align")
    _RANGES = {"ring_radius": (0.5, 50.0), "final_radius": (0.5, 50.0), "wait_margin": (-20.0, 50.0),
             "shrink_speed": (0.001, 5.0), "slot_tolerance": (0.1, 50.0), "shrink_patience": (0.0, 6000.0),
             "wall_margin": (0.0, 20.0), "feed_forward": (0.0, 2.0), "align_distance": (0.0, 50.0),
             "pin_enter": (0.0, 20.0), "pin_exit": (0.0, 30.0), "pin_ring": (1.0, 50.0),
             "flank_radius": (1.0, 15.0)}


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
        self.assigner.update(t, view.pos, view.working, est, view.t_found, view.t_caught, view.known)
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
            self.ring_closing[j] |= complete or not p.waiting_ring
            closing = self.ring_closing[j]
            R = (self.ring_r[j] if p.ring_staging else p.ring_radius) if closing else wait_r
            near_pts = self.memory.valid_near(centre, p.pin_ring, t)
            D, n_in = _nearest_surface_point(centre, float(c.area_size), near_pts)
            th_w = math.atan2(-n_in[1], -n_in[0])  # toward the nearest surface
            pinned = self.ring_pinned[j]
            if closing and complete:
                if pinned and D > p.pin_exit:
                    pinned = False
                elif not pinned and p.wall_capture and D < p.pin_enter and R < p.pin_ring:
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
                idx = match_slots(centre, hp, ang)
                ang, rad, need = ang[idx], rad[idx], nd[idx]
            else:
                if closing and p.wall_align and D < p.align_distance:
                    ang0 = th_w + math.pi / n + 2 * math.pi * np.arange(n) / n
                    ang = ang0[match_slots(centre, hp, ang0)]
                else:
                    ang = ring_slots(centre, hp)
                rad = np.full(n, R)
            pts = _place_slots(centre, np.cos(ang), np.sin(ang), rad, need, float(c.auv_radius), float(p.wall_margin),
                               float(c.area_size), near_pts if closing else near_pts[:0], _CLEAR_FRACTIONS)
            if closing and p.ring_staging and (complete or not p.waiting_ring) and not pinned:
                err = np.sqrt(((pts - hp) ** 2).sum(axis=1))
                floor = p.ring_radius
                if R <= p.ring_radius + 1e-9 and encircled(centre, hp, margin=0.0):
                    floor = min(p.final_radius, p.ring_radius)
                inplace = (err < p.slot_tolerance).all()
                if inplace or t - self.ring_wait[j] > p.shrink_patience:
                    self.ring_r[j] = max(floor, R - p.shrink_speed * c.dt)
                    if inplace:
                        self.ring_wait[j] = t
            ff = view.t_vel[j] * p.feed_forward if view.t_age[j] < 1.0 else np.zeros(2)
            pull = ring_velocity(centre, hp, pts, p.k_pursuit)
            vel[h] = clip_norm(ff + pull, c.auv_speed)
            self.hunt_ff[h] = ff
            slots[h] = pts
        return hunting, slots, vel


_CLEAR_FRACTIONS = np.linspace(1.0, 0.0, 12)  # of the slot's radius above 1.2 m, tried largest first


# slot geometry ------------------------------------------------------------------------------------


def ring_slots(target: np.ndarray, hunters: np.ndarray) -> np.ndarray:
    """(n,) slot angles evenly spaced 2*pi/n around `target`, in the hunters' bearing order, rotated to
    best match their current bearings (circular mean of the offsets)."""
    rel = hunters - target
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    n = len(phi)
    order = np.argsort(phi, kind="stable")
    base = 2 * math.pi * np.arange(n) / n
    off = phi[order] - base
    theta0 = math.atan2(mean(np.sin(off)), mean(np.cos(off)))
    out = np.empty(n)
    out[order] = theta0 + base
    return np.mod(out + math.pi, 2 * math.pi) - math.pi


def match_slots(target: np.ndarray, hunters: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(n,) index into the n fixed slot `angles` for each hunter: both taken in angular order, with the
    cyclic shift that minimises the summed squared bearing deviation."""
    rel = hunters - target
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    n = len(phi)
    h_order = np.argsort(phi, kind="stable")
    s_order = np.argsort(np.mod(angles + math.pi, 2 * math.pi) - math.pi, kind="stable")
    shifts = (np.arange(n)[:, None] + np.arange(n)[None, :]) % n  # [shift, k]
    dev = np.mod(angles[s_order][shifts] - phi[h_order][None, :] + math.pi, 2 * math.pi) - math.pi
    best = int((dev * dev).sum(axis=1).argmin())
    out = np.empty(n, dtype=np.intp)
    out[h_order] = s_order[shifts[best]]
    return out


def ring_velocity(target: np.ndarray, hunters: np.ndarray, slots: np.ndarray, k: float,
                  clearance: float = 0.8) -> np.ndarray:
    """(n, 2) pull toward each hunter's slot point (n, 2) around `target`: straight `k (h - p)` when the
    segment to the slot stays outside `clearance` times the slot's radius from the target, otherwise
    polar (radial to the slot's radius, tangential along the ring), so hunters go around the target,
    not through it."""
    hunters, slots, target = f64(hunters), f64(slots), f64(target)
    rel = np.concatenate([slots, hunters]) - target  # bearings of the slots, then of the hunters
    ang = np.arctan2(rel[:, 1], rel[:, 0])
    return _ring_velocity(target, hunters, slots, ang[:len(slots)], ang[len(slots):], float(k), float(clearance))


@njit
def _ring_velocity(target, hunters, slots, angles, phi, k, clearance):
    """`ring_velocity` given the bearings `angles` of the slots and `phi` of the hunters from `target`."""
    n = len(hunters)
    out = np.empty((n, 2))
    for i in range(n):
        rel0, rel1 = hunters[i, 0] - target[0], hunters[i, 1] - target[1]
        s0, s1 = slots[i, 0] - target[0], slots[i, 1] - target[1]
        radius = math.sqrt(s0 * s0 + s1 * s1)
        r = math.sqrt(rel0 * rel0 + rel1 * rel1)
        g0, g1 = slots[i, 0] - hunters[i, 0], slots[i, 1] - hunters[i, 1]
        s = min(max(-(rel0 * g0 + rel1 * g1) / max(g0 * g0 + g1 * g1, 1e-12), 0.0), 1.0)
        c0, c1 = rel0 + s * g0, rel1 + s * g1
        if math.sqrt(c0 * c0 + c1 * c1) < clearance * radius:
            e0, e1 = unit_xy(rel0, rel1)
            dphi = (angles[i] - phi[i] + math.pi) % (2 * math.pi) - math.pi
            t = max(r, radius) * dphi
            out[i, 0] = k * ((radius - r) * e0 + t * -e1)
            out[i, 1] = k * ((radius - r) * e1 + t * e0)
        else:
            out[i, 0], out[i, 1] = k * g0, k * g1
    return out


@njit
def _nearest_surface_point(point, area, points):
    """(distance, unit vector from the surface to `point`) for the nearest of the four walls of the
    `area` and the obstacle `points` (Q, 2)."""
    x, y = point[0], point[1]
    best, bx, by = np.inf, 0.0, 0.0
    for q in range(4 + len(points)):
        if q < 4:
            cx = 0.0 if q == 0 else area if q == 1 else x
            cy = y if q < 2 else 0.0 if q == 2 else area
        else:
            cx, cy = points[q - 4, 0], points[q - 4, 1]
        d = math.sqrt((cx - x) ** 2 + (cy - y) ** 2)
        if d < best:
            best, bx, by = d, cx, cy
    away = np.empty(2)  # not np.array([...]): a list and np.array to compile
    away[0], away[1] = (x - bx) / max(best, 1e-9), (y - by) / max(best, 1e-9)
    return best, away


@njit
def _place_slots(centre, cos_a, sin_a, rad, need, radius, wall_margin, area, obstacles, frac):
    """(n, 2) slot points at radii `rad` and bearings (cos, sin) around `centre`, clipped to stay
    min(need + 0.5 - radius, wall_margin) inside the area, then cleared of the `obstacles` (see
    `_clear_slots`) if there are any."""
    n = len(rad)
    pts = np.empty((n, 2))
    for i in range(n):
        lo = min(need[i] + 0.5 - radius, wall_margin)
        pts[i, 0] = min(max(centre[0] + rad[i] * cos_a[i], lo), area - lo)
        pts[i, 1] = min(max(centre[1] + rad[i] * sin_a[i], lo), area - lo)
    if len(obstacles):
        pts = _clear_slots(centre, pts, obstacles, need, frac)
    return pts


@helper
def _clear_slots(centre, slots, obstacles, need, frac):
    """Move each slot radially toward `centre` (not closer than 1.2 m) until it is `need` (n,) clear of
    every obstacle point; if no radius is clear, the clearest one. `frac` the radius fractions above
    1.2 m tried, largest first."""
    n = len(slots)
    out = np.empty((n, 2))
    for i in range(n):
        r0, r1 = slots[i, 0] - centre[0], slots[i, 1] - centre[1]
        r = math.sqrt(r0 * r0 + r1 * r1)
        e0, e1 = r0 / max(r, 1e-9), r1 / max(r, 1e-9)
        first_ok, best, best_d = -1, 0, -np.inf
        for j in range(len(frac)):
            rad = 1.2 + (max(r, 1.2) - 1.2) * frac[j]
            x, y = centre[0] + rad * e0, centre[1] + rad * e1
            d = np.inf
            for q in range(len(obstacles)):
                d = min(d, math.sqrt((x - obstacles[q, 0]) ** 2 + (y - obstacles[q, 1]) ** 2))
            if d >= need[i] and first_ok < 0:
                first_ok = j
            if d > best_d:
                best, best_d = j, d
        j = first_ok if first_ok >= 0 else best
        rad = 1.2 + (max(r, 1.2) - 1.2) * frac[j]
        out[i, 0], out[i, 1] = centre[0] + rad * e0, centre[1] + rad * e1
    return out
