"""Vectorised obstacle geometry: ray casts and nearest-surface queries.

Obstacles are held as plain arrays: circles `(C, 3)` of `x, y, r` and convex
polygons as edges `(E, 4)` of `x0, y0, x1, y1` (counter-clockwise) with the
index of the polygon each edge belongs to. The area's walls are the square
`[0, size]^2` and are handled analytically.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PolygonSet", "Sonar", "nearest_surface", "near_circles"]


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


class Sonar:
    """Ray casts from many origins along fixed directions, with everything
    that depends only on the directions, the walls and the static polygons
    computed once. `sweep(origins, circles)` -> (P, R) distances."""

    def __init__(self, directions: np.ndarray, max_range: float, polygons: PolygonSet, size: float):
        self.dirs = np.asarray(directions, float)
        self.max_range = float(max_range)
        self.polygons = polygons
        dx, dy = self.dirs[:, 0], self.dirs[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            # walls: leaving [0, size] along x at t = (bound - ox) / dx = wall_x - ox * inv_dx;
            # 1/0 becomes a huge finite number so the hot path needs no NaN handling
            self.inv_dx, self.inv_dy = _safe_inverse(dx), _safe_inverse(dy)
            self.wall_x = np.where(self.inv_dx > 0, size, 0.0) * self.inv_dx
            self.wall_y = np.where(self.inv_dy > 0, size, 0.0) * self.inv_dy
            if len(polygons):
                e = polygons.edges
                ex, ey = e[:, 2] - e[:, 0], e[:, 3] - e[:, 1]
                # ray o + t d meets edge a + u (b - a): t = (a x e - o x e) / (d x e), u = (a x d - o x d) / (d x e)
                denom = dx[:, None] * ey - dy[:, None] * ex  # (R, E); 0 for an edge parallel to a ray
                self.inv = 1.0 / np.where(np.abs(denom) < 1e-12, np.nan, denom)  # NaN propagates silently
                self.t0 = (e[:, 0] * ey - e[:, 1] * ex) * self.inv
                self.u0 = (e[:, 0][None, :] * dy[:, None] - e[:, 1][None, :] * dx[:, None]) * self.inv
                self.cross_e = np.stack([ey, -ex])  # o @ cross_e = o x e  (P, E)
                self.cross_d = np.stack([dy, -dx])  # o @ cross_d = o x d  (P, R)
                self.normals_t = polygons.normals.T.copy()

    def sweep(self, origins: np.ndarray, circles: np.ndarray) -> np.ndarray:
        """Distance along each ray to the first wall or obstacle, capped at the
        range; 0 for an origin inside an obstacle. origins (P, 2), circles (C, 3)."""
        ox, oy = origins[:, 0:1], origins[:, 1:2]
        best = np.minimum(self.wall_x - ox * self.inv_dx, self.wall_y - oy * self.inv_dy)
        np.minimum(best, self.max_range, out=best)
        np.maximum(best, 0.0, out=best)
        if len(circles):
            cx = circles[:, 0] - ox  # (P, C)
            cy = circles[:, 1] - oy
            c2 = cx * cx + cy * cy - circles[:, 2] * circles[:, 2]
            b = cx[:, None, :] * self.dirs[:, 0:1] + cy[:, None, :] * self.dirs[:, 1:2]  # (P, R, C)
            disc = b * b - c2[:, None, :]
            t = b - np.sqrt(np.maximum(disc, 0.0))
            t[(disc < 0) | (t < 0)] = np.inf  # the line misses, or the circle is behind
            np.minimum(best, t.min(axis=2), out=best)
            best[(c2 <= 0).any(axis=1)] = 0.0  # origin inside a circle
        if len(self.polygons):
            t = self.t0 - (origins @ self.cross_e)[:, None, :] * self.inv  # (P, R, E)
            u = self.u0 - (origins @ self.cross_d)[:, :, None] * self.inv
            t[~((t >= 0) & (u >= 0) & (u <= 1))] = np.inf  # misses, and NaN for parallel edges
            np.minimum(best, t.min(axis=2), out=best)
            side = origins @ self.normals_t - self.polygons.offsets  # (P, E) > 0 outside that edge
            best[(np.maximum.reduceat(side, self.polygons.starts, axis=1) <= 0).any(axis=1)] = 0.0
        return best


def _safe_inverse(x: np.ndarray) -> np.ndarray:
    """1 / x with zeros mapped to a huge finite value of the same sign convention."""
    return 1.0 / np.where(np.abs(x) < 1e-12, 1e-12, x)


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
