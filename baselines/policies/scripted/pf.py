"""`pf`: the paper's PF (SPEC 6.2), IPF's potential field without the three degrees.

The paper compares IPF with "PF", which "doesn't have the function of
cooperation"; the cooperation IPF adds is the three degrees. So `pf` keeps
eqs. 1-3 without them: task assignment (`assignment.TaskAssigner`), the eq. 2
exploring pull toward the nearest unexplored cell, pursuit and encirclement in
ring slots (`ring`), Ge-Cui obstacle repulsion and the escape
(`ScriptedTeam`). `IPF` is this class plus the degrees (`explorer_pushes`).
The stricter reading (no assignment, no ring: every AUV chases the nearest
target) is `pf_greedy`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..protocol import TeamView
from .ring import RingMixin, RingParams
from .team import FieldParams, ScriptedTeam

__all__ = ["PF", "PFParams"]


@dataclass(frozen=True)
class PFParams(FieldParams, RingParams):
    """PF parameters: the field, the ring and the switches of the rules beyond the paper (SPEC 6.1 defaults)."""


class PF(RingMixin, ScriptedTeam):
    """The paper's PF: IPF without the three degrees; `assignment` and `assignment_log` show the allocation."""

    params_cls = PFParams

    def _reset_extra(self) -> None:
        self._reset_ring()

    def explorer_pushes(self, view: TeamView, explorer: np.ndarray) -> np.ndarray | None:
        """(A, 2) pushes (m/s) added to the exploring pull of the `explorer` AUVs; None: none (PF)."""
        return None

    def _velocities(self, view: TeamView) -> np.ndarray:
        hunting, slots, hunt_vel = self.hunter_goals(view)
        explorer = view.working & (hunting < 0)
        egoal = self.explore_goals(view, explorer)
        self.goal[~explorer] = -1
        pull = self.explore_attraction(view, egoal)
        pushes = self.explorer_pushes(view, explorer)
        if pushes is not None:
            pull = pull + pushes
        attract = np.where(explorer[:, None], pull, hunt_vel)
        goal = np.where(explorer[:, None], egoal, slots)
        escaping = self.update_escape(view, goal)
        return self.field_velocity(view, attract[view.present], goal, escaping)
