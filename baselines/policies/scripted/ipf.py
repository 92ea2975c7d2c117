"""IPF: the paper's improved potential field (SPEC 6.1) = `pf` + the three degrees.

Explorers add to the eq. 2 exploring pull the descent of the eq. 3 repulsive
potential U = w_D/H_D + w_H/H_H + g w_DD/H_DD with respect to their own
position and heading (`degrees.degree_descent`; H floored at 0.05 where 1/H is
undefined), g = (N_u/N)(A_u/A) (the paper applies the district degree "when
both N_u and A_u are large"). Everything else (assignment, ring, obstacle
field, escape, the switches of the rules beyond the paper) is `PF`'s.
The weights are calibrated (`scripts/calibrate.py`, docs/results/calibration/).

`episode_metrics()` gives each degree's mean push per exploring AUV-step, as a fraction of v_A (before the
field's speed clip), for the benchmark.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..protocol import TeamView
from . import degrees as D
from .pf import PF, PFParams

__all__ = ["IPF", "IPFParams", "DEGREES"]

DEGREES = ("dispersion", "homodromous", "district")


@dataclass(frozen=True)
class IPFParams(PFParams):
    """IPF parameters (SPEC 6.1 defaults; degree weights from scripts/calibrate.py)."""

    # eq. 3 weights (push = w * descent of 1/H, fractions of v_A) and the dispersion window: calibrated by
    # scripts/calibrate.py (docs/results/calibration/, trial 39, to 4 significant digits)
    w_dispersion: float = 0.004589
    w_homodromous: float = 0.01608
    w_district: float = 0.01534
    dispersion_window: int = 40
    sigma_floor: float = 0.02
    n_districts: int = 4

    _RANGES = {"w_dispersion": (0.0, 100.0), "w_homodromous": (0.0, 100.0), "w_district": (0.0, 100.0),
               "dispersion_window": (1, 100000), "sigma_floor": (1e-6, 1.0), "n_districts": (1, 64)}
    _INTS = ("dispersion_window", "n_districts")

    def __post_init__(self) -> None:
        super().__post_init__()
        if math.isqrt(self.n_districts) ** 2 != self.n_districts:
            raise ValueError(f"n_districts must be a square number in [1, 64], got {self.n_districts}")


class IPF(PF):
    """The paper's IPF team policy; `assignment`, `assignment_log`, `degrees` (this step's H values)."""

    params_cls = IPFParams

    def _reset_extra(self) -> None:
        super()._reset_extra()
        self.delta_hist = np.zeros(0)
        self.degrees = {"H_D": 1.0, "H_H": 1.0, "H_DD": 1.0}
        self._push_sum = np.zeros(len(DEGREES) + 2)  # the degrees, their sum, the exploring pull
        self._explore_steps = 0
        self.diagonal = math.hypot(self.config.area_size, self.config.area_size)
        self.k_districts = math.isqrt(self.params.n_districts)

    def degree_pushes(self, view: TeamView, explorer: np.ndarray | None = None) -> np.ndarray:
        """(3, A, 2) each degree's push (m/s) for the working AUVs (zero for the others); updates the team-level
        degrees (`self.degrees`) and, for the `explorer` AUVs (A,) bool, the push statistics."""
        c, p = self.config, self.params
        out = np.zeros((3, c.n_auvs, 2))
        w = np.flatnonzero(view.working)
        if len(w) < 2:
            self.degrees = {"H_D": 1.0, "H_H": 1.0, "H_DD": 1.0}
            return out
        pos, vel = view.pos[w], view.vel[w]
        keep = p.dispersion_window - 1
        hist = self.delta_hist[len(self.delta_hist) - keep:] if keep > 0 else self.delta_hist[:0]
        state = D.dispersion_state(pos, hist, self.diagonal, p.sigma_floor)
        self.delta_hist = np.append(hist, state[1])
        gate = view.unknown_fraction * view.unexplored_fraction
        coef = np.array([p.w_dispersion, p.w_homodromous, p.w_district * gate]) * c.auv_speed
        ex = np.zeros(len(w), bool) if explorer is None else explorer[w]
        desc, h_h, h_dd, sums = D.degree_step(
            pos, vel, np.arctan2(vel[:, 1], vel[:, 0]), np.hypot(vel[:, 0], vel[:, 1]) > D.MOVING, state,
            float(c.area_size), self.diagonal, view.explored, self.k_districts, p.n_districts, coef, ex)
        self.degrees = {"H_D": state[0], "H_H": h_h, "H_DD": h_dd}
        out[:, w] = desc
        if explorer is not None:
            n = int(ex.sum())
            self._push_sum += np.append(sums / c.auv_speed, self.explore_pull(view) * n)
            self._explore_steps += n
        return out

    def explorer_pushes(self, view: TeamView, explorer: np.ndarray) -> np.ndarray | None:
        p = self.params
        if not explorer.any():
            self.degree_pushes(view)  # keep the running degrees up to date
            return None
        total = self.degree_pushes(view, explorer).sum(axis=0)
        if p.w_dispersion == 0 and p.w_homodromous == 0 and p.w_district == 0:
            return None  # exactly PF's decisions
        return total

    def episode_metrics(self) -> dict:
        """Mean push of each degree (`push_<degree>`), of their sum (`push_total`) and the exploring pull
        (`explore_pull`) per exploring AUV-step this episode, as fractions of v_A; `explore_steps` the count."""
        n = max(self._explore_steps, 1)
        keys = [f"push_{d}" for d in DEGREES] + ["push_total", "explore_pull"]
        out = {k: float(v / n) for k, v in zip(keys, self._push_sum)}
        out["explore_steps"] = self._explore_steps
        return out
