"""`pf_greedy` (SPEC 6.2, the stricter reading of the paper's PF): the plain potential field, no cooperation.

Every AUV that knows an uncaught target is attracted to the nearest one, the
others explore toward their own nearest unexplored cell; Ge-Cui obstacle
repulsion, AUV-AUV safety repulsion and the safety filter apply in every mode
(`ScriptedTeam.field_velocity`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..protocol import TeamView
from . import fields as F
from .team import FieldParams, ScriptedTeam

__all__ = ["PFGreedy", "PFGreedyParams"]


@dataclass(frozen=True)
class PFGreedyParams(FieldParams):
    """`pf_greedy` parameters (IPF's field, no cooperation: explorers head for their own nearest cell)."""

    goal_exclusion: bool = False


class PFGreedy(ScriptedTeam):
    """Plain potential field: no degrees, no assignment, no ring slots (SPEC 6.2, `pf_greedy`)."""

    params_cls = PFGreedyParams

    def _velocities(self, view: TeamView) -> np.ndarray:
        c, p = self.config, self.params
        est = self.target_estimate(view)
        known = view.t_found & ~view.t_caught
        if known.any():
            d = np.sqrt(((view.pos[:, None] - est[None]) ** 2).sum(axis=2))
            d[:, ~known] = np.inf
            goal = est[d.argmin(axis=1)]
            attract = F.clip_norm(p.k_pursuit * (goal - view.pos), c.auv_speed)
            self.goal[:] = -1
        else:
            goal = self.explore_goals(view, view.working.copy())
            attract = self.explore_attraction(view, goal)
        escaping = self.update_escape(view, goal)
        return self.field_velocity(view, attract[view.present], goal, escaping)
