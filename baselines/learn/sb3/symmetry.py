"""The square area's eight symmetries (rotations by 90 degrees, reflections) acting on the pursuers' observations
and actions: a data augmentation for behaviour cloning.

The task is symmetric under them in distribution (random obstacles and starts, walls, rays at 2 pi k / n_rays
with n_rays a multiple of 4, a square explored map), so a demonstration seen rotated or mirrored is as valid as
the original: `g(obs)` with the action `g(act)`. Each element is an orthogonal integer matrix M acting on
every planar vector of the observation (own position about the centre, velocities, relative positions), a
permutation of the sonar rays and of the explored cells; flags, ages and time are unchanged. All of it is one
linear map per element, `obs @ P.T`.
"""

from __future__ import annotations

import numpy as np

from auv_hunt_env import ObservationLayout

__all__ = ["MATRICES", "Symmetries"]

_R = np.array([[0, -1], [1, 0]])  # rotation by +90 degrees
_F = np.array([[1, 0], [0, -1]])  # mirror in the x axis
MATRICES = tuple(np.linalg.matrix_power(_R, k) @ (_F if f else np.eye(2, dtype=int)) for f in (0, 1) for k in range(4))
_VECTORS = {"targets": (("dx", "dy"), ("vx", "vy")), "teammates": (("dx", "dy"), ("vx", "vy"))}


class Symmetries:
    """The eight maps of one pursuer layout: `obs_maps` (8, D, D) and `act_maps` (8, 2, 2), element 0 the identity."""

    def __init__(self, layout: ObservationLayout):
        n_rays = layout.parts["sonar"][1][0]
        if n_rays % 4:
            raise ValueError(f"n_rays must be a multiple of 4 for the square's symmetries, got {n_rays}")
        self.layout = layout
        self.obs_maps = np.stack([self._obs_map(m) for m in MATRICES]).astype(np.float32)
        self.act_maps = np.stack(MATRICES).astype(np.float32)

    def _obs_map(self, m: np.ndarray) -> np.ndarray:
        parts, d = self.layout.parts, self.layout.size
        p = np.eye(d)

        def vector(cols: np.ndarray) -> None:  # columns (x, y) of one planar vector
            p[np.ix_(cols, cols)] = m

        vector(np.arange(d)[parts["position"][0]])
        vector(np.arange(d)[parts["velocity"][0]])
        for name, pairs in _VECTORS.items():
            sl, (rows, width) = parts[name]
            cols = np.arange(d)[sl].reshape(rows, width)
            names = self.layout.columns[name]
            for r in range(rows):
                for a, b in pairs:
                    vector(cols[r, [names.index(a), names.index(b)]])
        sonar = np.arange(d)[parts["sonar"][0]]
        n = len(sonar)
        ang = 2 * np.pi * np.arange(n) / n
        turned = m @ np.stack([np.cos(ang), np.sin(ang)])  # direction of ray k after the map
        dest = np.rint(np.arctan2(turned[1], turned[0]) / (2 * np.pi / n)).astype(int) % n
        self._permute(p, sonar, dest)
        cells = np.arange(d)[parts["explored"][0]]
        k = parts["explored"][1][0]
        iy, ix = np.divmod(np.arange(k * k), k)  # explored is [iy, ix]
        u = m @ np.stack([ix - (k - 1) / 2, iy - (k - 1) / 2])
        jx, jy = np.rint(u + (k - 1) / 2).astype(int)
        self._permute(p, cells, jy * k + jx)
        return p

    @staticmethod
    def _permute(p: np.ndarray, cols: np.ndarray, dest: np.ndarray) -> None:
        """Rows of `p` so that column cols[i] moves to cols[dest[i]]."""
        p[cols] = 0.0
        p[cols[dest], cols] = 1.0

    def apply(self, obs: np.ndarray, act: np.ndarray, element: int) -> tuple[np.ndarray, np.ndarray]:
        """(obs, act) batches seen through element `element` (0-7)."""
        return obs @ self.obs_maps[element].T, act @ self.act_maps[element].T

    def random_batch(self, obs, act, generator):
        """Torch batches (N, D), (N, 2) with one uniformly drawn element per sample (`generator`: torch.Generator)."""
        import torch

        which = torch.randint(0, 8, (len(obs),), generator=generator)
        out_obs, out_act = torch.empty_like(obs), torch.empty_like(act)
        for g in range(8):
            sel = which == g
            out_obs[sel] = obs[sel] @ torch.as_tensor(self.obs_maps[g]).T
            out_act[sel] = act[sel] @ torch.as_tensor(self.act_maps[g]).T
        return out_obs, out_act
