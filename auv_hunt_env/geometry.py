"""Obstacle geometry: the sonar (compiled ray casts), inside-an-obstacle tests and nearest-surface queries.

Obstacles are held as plain arrays: circles `(C, 3)` of `x, y, r` and convex
polygons as edges `(E, 4)` of `x0, y0, x1, y1` (counter-clockwise) with the
index of the polygon each edge belongs to. The area's walls are the square
`[0, size]^2` and are handled analytically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .jit import entry, helper
from .structs import KernelData, LazyBundle, bundle

__all__ = ["PolygonSet", "Sonar", "SonarData", "covered", "nearest_surface", "near_circles", "ray_directions",
           "cast_rays"]


@dataclass(frozen=True)
class PolygonSet:
    """Convex polygons as edge arrays (sorted by polygon)."""

    edges: np.ndarray  # (E, 4)
    starts: np.ndarray  # (P,) first edge index of each polygon
    normals: np.ndarray  # (E, 2) outward unit normals
    offsets: np.ndarray  # (E,) n . x0
    owner: np.ndarray  # (E,) polygon index of each edge
    centres: np.ndarray  # (P, 2) vertex centroid of each polygon
    radii: np.ndarray  # (P,) bounding radius around the centroid

    @staticmethod
    def build(polygons: list[np.ndarray]) -> PolygonSet:
        edges, starts = [], []
        for verts in polygons:
            starts.append(sum(len(e) for e in edges))
            edges.append(np.concatenate([verts, np.roll(verts, -1, axis=0)], axis=1))
        e = np.concatenate(edges) if edges else np.zeros((0, 4))
        d = e[:, 2:] - e[:, :2]
        normals = np.stack([d[:, 1], -d[:, 0]], axis=1)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        offsets = np.einsum("ij,ij->i", normals, e[:, :2])
        starts = np.asarray(starts, dtype=np.intp)
        owner = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, len(e))))
        centres = np.array([v.mean(axis=0) for v in polygons]).reshape(-1, 2)
        radii = np.array([np.linalg.norm(v - v.mean(axis=0), axis=1).max() for v in polygons])
        return PolygonSet(e, starts, normals, offsets, owner, centres, radii)

    def __len__(self) -> int:
        return len(self.starts)

    @property
    def ends(self) -> np.ndarray:
        """(P,) one past the last edge index of each polygon."""
        return np.append(self.starts[1:], len(self.edges)).astype(np.intp)

    def near(self, points: np.ndarray, reach: float) -> PolygonSet:
        """The polygons whose bounding circle comes within `reach` of any point."""
        if not len(self.starts):
            return self
        d = np.sqrt(((points[:, None, :] - self.centres[None]) ** 2).sum(axis=2)) - self.radii
        keep = (d <= reach).any(axis=0)
        if keep.all():
            return self
        if not keep.any():
            return _EMPTY
        edge_keep = keep[self.owner]
        counts = np.bincount(self.owner, minlength=len(keep))[keep]
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)
        owner = np.repeat(np.arange(len(counts)), counts)
        return PolygonSet(self.edges[edge_keep], starts, self.normals[edge_keep], self.offsets[edge_keep],
                          owner, self.centres[keep], self.radii[keep])


def near_circles(circles: np.ndarray, points: np.ndarray, reach: float) -> np.ndarray:
    """The circles (C, 3) that come within `reach` of any point."""
    if not len(circles):
        return circles
    d = np.sqrt(((points[:, None, :] - circles[None, :, :2]) ** 2).sum(axis=2)) - circles[:, 2]
    return circles[(d <= reach).any(axis=0)]


_EMPTY = PolygonSet.build([])


def ray_directions(n_rays: int) -> np.ndarray:
    """(n_rays, 2) unit vectors, ray k at angle 2*pi*k/n_rays from +x (world frame:
    the vehicles are omnidirectional and have no body heading)."""
    a = np.arange(n_rays) * (2 * math.pi / n_rays)
    return np.stack([np.cos(a), np.sin(a)], axis=1)


class SonarData(KernelData):
    """What `cast_rays` reads of a `Sonar`: ray directions (R, 2), range and area size (m), and the
    static polygons' edge arrays (`PolygonSet`: edges, normals, offsets, starts, ends, centres, radii)."""

    FIELDS = ("dirs", "max_range", "size", "edges", "normals", "offsets", "starts", "ends", "centres", "radii")


make_sonar_data = bundle(SonarData)


class Sonar:
    """Ray casts from many origins along fixed directions against the walls, the
    static polygons and the circles of the moment. `sweep(origins, circles)` ->
    (P, R) distances (a compiled kernel; polygons out of range of an origin are skipped)."""

    def __init__(self, directions: np.ndarray, max_range: float, polygons: PolygonSet, size: float):
        self.dirs = np.ascontiguousarray(directions, float)
        self.max_range = float(max_range)
        self.size = float(size)
        self.polygons = polygons
        p = polygons
        self.kernel_fields = SonarData.values(dirs=self.dirs, max_range=self.max_range, size=self.size, edges=p.edges,
                                              normals=p.normals, offsets=p.offsets, starts=p.starts, ends=p.ends,
                                              centres=p.centres, radii=p.radii)

    kernel_data = LazyBundle(SonarData)

    def sweep(self, origins: np.ndarray, circles: np.ndarray) -> np.ndarray:
        """Distance along each ray to the first wall or obstacle, capped at the
        range; 0 for an origin inside an obstacle or outside the area. origins (P, 2), circles (C, 3)."""
        out = np.empty((len(origins), len(self.dirs)))
        entry(cast_rays)(np.ascontiguousarray(origins, float), np.ascontiguousarray(circles, float).reshape(-1, 3),
                         self.kernel_data, out)
        return out


@helper
def cast_rays(origins, circles, sonar, out):
    """Fill `out` (P, R) with the first-hit distance of each ray (see `Sonar.sweep`) of `sonar` (`SonarData`).

    Circle: o + t d meets |x - c| = r at t = b - sqrt(b^2 - c2), b = (c - o).d,
    c2 = |c - o|^2 - r^2. Edge a + u e: t = (a - o) x e / (d x e),
    u = (a - o) x d / (d x e), a hit when t >= 0 and 0 <= u <= 1.
    """
    dirs, max_range, size = sonar.dirs, sonar.max_range, sonar.size
    edges, normals, offsets, starts, ends = sonar.edges, sonar.normals, sonar.offsets, sonar.starts, sonar.ends
    centres, radii = sonar.centres, sonar.radii
    n_rays = dirs.shape[0]
    for p in range(origins.shape[0]):
        ox, oy = origins[p, 0], origins[p, 1]
        for r in range(n_rays):
            dx, dy = dirs[r, 0], dirs[r, 1]
            t = max_range
            if dx > 1e-12:
                t = min(t, (size - ox) / dx)
            elif dx < -1e-12:
                t = min(t, -ox / dx)
            if dy > 1e-12:
                t = min(t, (size - oy) / dy)
            elif dy < -1e-12:
                t = min(t, -oy / dy)
            out[p, r] = max(t, 0.0)
        inside = not (0.0 <= ox <= size and 0.0 <= oy <= size)  # in a wall
        for c in range(circles.shape[0]):
            if inside:
                break
            cx, cy, rad = circles[c, 0] - ox, circles[c, 1] - oy, circles[c, 2]
            c2 = cx * cx + cy * cy - rad * rad
            if c2 <= 0.0:
                inside = True
                continue
            if math.sqrt(cx * cx + cy * cy) - rad > max_range:
                continue
            for r in range(n_rays):
                b = cx * dirs[r, 0] + cy * dirs[r, 1]
                disc = b * b - c2
                if b < 0.0 or disc < 0.0:  # behind the origin, or the line misses
                    continue
                t = b - math.sqrt(disc)
                if t < out[p, r]:
                    out[p, r] = t
        for k in range(starts.shape[0]):
            if inside:
                break
            ux, uy = ox - centres[k, 0], oy - centres[k, 1]
            if math.sqrt(ux * ux + uy * uy) - radii[k] > max_range:
                continue
            inside = True
            for e in range(starts[k], ends[k]):
                if normals[e, 0] * ox + normals[e, 1] * oy - offsets[e] > 0.0:
                    inside = False
                ex, ey = edges[e, 2] - edges[e, 0], edges[e, 3] - edges[e, 1]
                wx, wy = edges[e, 0] - ox, edges[e, 1] - oy
                for r in range(n_rays):
                    dx, dy = dirs[r, 0], dirs[r, 1]
                    denom = dx * ey - dy * ex
                    if abs(denom) < 1e-12:  # parallel to the edge
                        continue
                    t = (wx * ey - wy * ex) / denom
                    u = (wx * dy - wy * dx) / denom
                    if t >= 0.0 and 0.0 <= u <= 1.0 and t < out[p, r]:
                        out[p, r] = t
        if inside:
            for r in range(n_rays):
                out[p, r] = 0.0


def covered(points: np.ndarray, circles: np.ndarray, polygons: PolygonSet) -> np.ndarray:
    """(P,) True where a point lies inside or on a circle (C, 3) or one of the
    convex `polygons`: where `nearest_surface` (without walls) is not positive.

    Inside a polygon: on the inner side of all its edges; a point less than 1e-9 outside is tested for lying
    on an edge exactly as `_polygon_distance` measures it (the distance is at least the largest outer side).
    NumPy, one pass per obstacle: it runs once per layout (the explored map's free cells), where a kernel
    would only add to the first run's compile."""
    pts = np.ascontiguousarray(points, float).reshape(-1, 2)
    x, y = pts[:, 0], pts[:, 1]
    hit = np.zeros(len(pts), bool)
    for cx, cy, r in np.asarray(circles, float).reshape(-1, 3):
        dx, dy = x - cx, y - cy
        hit |= np.sqrt(dx * dx + dy * dy) - r <= 0.0
    p = polygons
    for s, e in zip(p.starts, p.ends):
        side = (x[:, None] * p.normals[s:e, 0] + y[:, None] * p.normals[s:e, 1] - p.offsets[s:e]).max(axis=1)
        hit |= side <= 0.0
        near = np.flatnonzero(~hit & (side < 1e-9))
        if len(near):
            hit[near] = _on_edges(x[near], y[near], p.edges[s:e])
    return hit


def _on_edges(x: np.ndarray, y: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Whether each point (x, y) is at distance 0 from one of the segments `edges` (E, 4)."""
    on = np.zeros(len(x), bool)
    for ax, ay, bx, by in edges:
        abx, aby = bx - ax, by - ay
        s = np.minimum(np.maximum(((x - ax) * abx + (y - ay) * aby) / max(abx * abx + aby * aby, 1e-12), 0.0), 1.0)
        dx, dy = x - (ax + s * abx), y - (ay + s * aby)
        on |= np.sqrt(dx * dx + dy * dy) == 0.0
    return on


def nearest_surface(
    points: np.ndarray,
    circles: np.ndarray,
    polygons: PolygonSet,
    size: float | None = None,
    reach: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance from each point to the nearest obstacle surface (and wall).

    Returns `(distance (P,), away (P, 2))`: distance is negative inside an
    obstacle; `away` is the unit vector pointing from the surface to the point
    (the direction to move to get away from it). `size=None` ignores walls.
    With `reach`, obstacles farther than `reach` from every point are skipped
    (distances beyond `reach` are then only upper bounds).
    """
    if reach is not None:
        circles = near_circles(circles, points, reach)
        polygons = polygons.near(points, reach)
    n = len(points)
    best = np.full(n, np.inf)
    away = np.zeros((n, 2))
    if size is not None:
        x, y = points[:, 0], points[:, 1]
        walls = np.stack([x, size - x, y, size - y], axis=1)
        k = walls.argmin(axis=1)
        best = walls[np.arange(n), k]
        normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        away = normals[k].copy()
    if len(circles):
        rel = points[:, None, :] - circles[None, :, :2]  # (P, C, 2)
        dist_c = np.sqrt((rel * rel).sum(axis=2))
        sd = dist_c - circles[None, :, 2]
        k = sd.argmin(axis=1)
        d = sd[np.arange(n), k]
        closer = d < best
        if closer.any():
            r = rel[np.arange(n), k]
            norm = np.maximum(dist_c[np.arange(n), k], 1e-12)[:, None]
            best = np.where(closer, d, best)
            away = np.where(closer[:, None], r / norm, away)
    if len(polygons):
        d, a = _polygon_distance(points, polygons)
        closer = d < best
        best = np.where(closer, d, best)
        away = np.where(closer[:, None], a, away)
    return best, away


def _polygon_distance(points: np.ndarray, polys: PolygonSet) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance and away-direction to the nearest convex polygon."""
    e = polys.edges
    a = e[:, :2]
    ab = e[:, 2:] - a
    ap = points[:, None, :] - a[None]  # (P, E, 2)
    ab2 = np.maximum((ab * ab).sum(axis=1), 1e-12)
    s = np.clip((ap * ab[None]).sum(axis=2) / ab2, 0.0, 1.0)
    closest = a[None] + s[..., None] * ab[None]
    diff = points[:, None, :] - closest
    dist = np.sqrt((diff * diff).sum(axis=2))  # (P, E) unsigned edge distance
    side = points @ polys.normals.T - polys.offsets  # (P, E) > 0 outside that edge
    edge_min = np.minimum.reduceat(dist, polys.starts, axis=1)  # (P, Poly)
    inside = np.maximum.reduceat(side, polys.starts, axis=1) <= 0
    signed = np.where(inside, -edge_min, edge_min)
    n = len(points)
    k = signed.argmin(axis=1)
    d = signed[np.arange(n), k]
    # direction: from the closest edge point of the chosen polygon
    masked = np.where(polys.owner[None, :] == k[:, None], dist, np.inf)
    j = masked.argmin(axis=1)
    vec = diff[np.arange(n), j]
    norm = np.linalg.norm(vec, axis=1, keepdims=True)
    away = np.where(norm > 1e-9, vec / np.maximum(norm, 1e-12), polys.normals[j])
    away = np.where((d < 0)[:, None], polys.normals[j], away)  # inside: out through the nearest edge
    return d, away
