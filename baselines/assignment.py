"""Task assignment of hunters to targets (SPEC 6.1 item 1), deterministic from shared knowledge.

Each step: hunters that broke down leave their team, hunters of a caught
target become eligible again; then every found, uncaught target without a full
team (filled in order of the most hunters already, then target index) gets the
nearest eligible AUVs (working, hunting nothing) until it has `k`. Teams stick
otherwise. If two or more teams are short and nobody is eligible, the smallest
short team gives its hunters (nearest first) to the largest one, so a team can
always complete. Every change is logged as (time, target, added, removed).
"""

from __future__ import annotations

import numpy as np

__all__ = ["TaskAssigner"]


class TaskAssigner:
    """`teams[target] = [auv indices]`; `log` of (time_s, target, added, removed)."""

    def __init__(self, k: int):
        self.k = k
        self.teams: dict[int, list[int]] = {}
        self.log: list[tuple[float, int, tuple[int, ...], tuple[int, ...]]] = []

    def reset(self) -> None:
        self.teams = {}
        self.log = []

    def hunting(self, n_auvs: int) -> np.ndarray:
        """(A,) target index each AUV hunts, -1 for explorers."""
        out = np.full(n_auvs, -1)
        for j, team in self.teams.items():
            out[team] = j
        return out

    def update(self, time: float, pos: np.ndarray, working: np.ndarray, t_pos: np.ndarray, found: np.ndarray,
               caught: np.ndarray) -> None:
        """Apply this step's knowledge: AUV positions (A, 2), working (A,), target positions (T, 2),
        found (T,), caught (T,)."""
        changes: dict[int, tuple[list[int], list[int]]] = {}

        def note(j: int, added: list[int], removed: list[int]) -> None:
            a, r = changes.setdefault(j, ([], []))
            a += added
            r += removed

        for j in list(self.teams):
            team = self.teams[j]
            if caught[j]:
                note(j, [], team[:])
                del self.teams[j]
                continue
            gone = [i for i in team if not working[i]]
            if gone:
                self.teams[j] = [i for i in team if working[i]]
                note(j, [], gone)
        open_targets = [j for j in range(len(found)) if found[j] and not caught[j]]
        busy = set(i for team in self.teams.values() for i in team)
        eligible = [i for i in range(len(working)) if working[i] and i not in busy]
        for j in sorted(open_targets, key=lambda j: (-len(self.teams.get(j, [])), j)):
            team = self.teams.setdefault(j, [])
            need = self.k - len(team)
            if need <= 0 or not eligible:
                continue
            d = np.linalg.norm(pos[eligible] - t_pos[j], axis=1)
            pick = [eligible[q] for q in np.argsort(d, kind="stable")[:need]]
            team += pick
            eligible = [i for i in eligible if i not in pick]
            note(j, pick, [])
        short = sorted((j for j in open_targets if 0 < len(self.teams.get(j, [])) < self.k),
                       key=lambda j: (-len(self.teams[j]), j))
        while len(short) >= 2:
            big, small = short[0], short[-1]
            donors = self.teams[small]
            d = np.linalg.norm(pos[donors] - t_pos[big], axis=1)
            move = [donors[q] for q in np.argsort(d, kind="stable")[: self.k - len(self.teams[big])]]
            self.teams[big] += move
            self.teams[small] = [i for i in donors if i not in move]
            note(big, move, [])
            note(small, [], move)
            short = [j for j in short if 0 < len(self.teams[j]) < self.k]
        for j in [j for j, t in self.teams.items() if not t]:
            del self.teams[j]
        for j in sorted(changes):
            a, r = changes[j]
            if a or r:
                self.log.append((float(time), j, tuple(a), tuple(r)))
