"""Task assignment of hunters to targets (SPEC 6.1 item 1): `TaskAssigner`, used by the pursuit ring (ring.py)."""

from __future__ import annotations

import numpy as np

__all__ = ["TaskAssigner"]


class TaskAssigner:
    """Task assignment of hunters to targets (SPEC 6.1 item 1), deterministic from shared knowledge.

    Each step: hunters that broke down leave their team, hunters of a caught
    target become eligible again; then every found, uncaught target without a full
    team (filled in order of the most hunters already, then target index) gets the
    nearest eligible AUVs (working, hunting nothing) until it has `k`. Teams stick
    otherwise. If two or more teams are short and nobody is eligible, the smallest
    short team gives its hunters (nearest first) to the largest one, so a team can
    always complete. `teams[target] = [auv indices]`; every change is logged in
    `log` as (time_s, target, added AUVs, removed AUVs).

    With teammates out of communication range (`known` not all true; see
    `distributed.py`) the group cannot count on them, and two groups each
    waiting with a short team on a different target would wait forever. So
    there a short team is kept or formed only on the *rally target* (the
    lowest-index open target, once the group has found every target; before
    that, none): other teams are formed only when they can be filled to `k` at
    once, and short ones are released. Groups that know every target thus wait
    at the same target and meet there."""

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
               caught: np.ndarray, known: np.ndarray | None = None) -> None:
        """Apply this step's knowledge: AUV positions (A, 2), working (A,), target positions (T, 2),
        found (T,), caught (T,). `known` (A,): AUVs whose status is known (default all); an unknown one
        (out of communication range) keeps its team, but is not assigned, moved or counted as broken."""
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
            gone = [i for i in team if not working[i] and (known is None or known[i])]
            if gone:
                self.teams[j] = [i for i in team if i not in gone]
                note(j, [], gone)
        open_targets = [j for j in range(len(found)) if found[j] and not caught[j]]
        cautious = known is not None and not known.all()
        rally = (open_targets[0] if open_targets and found.all() else -1) if cautious else None
        if cautious:
            for j in open_targets:
                if j != rally and 0 < len(self.teams.get(j, ())) < self.k:
                    note(j, [], self.teams.pop(j))
        busy = set(i for team in self.teams.values() for i in team)
        eligible = [i for i in range(len(working)) if working[i] and i not in busy]
        for j in sorted(open_targets, key=lambda j: (-len(self.teams.get(j, [])), j)):
            team = self.teams.setdefault(j, [])
            need = self.k - len(team)
            if need <= 0 or not eligible or (cautious and j != rally and len(eligible) < need):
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
            donors = [i for i in self.teams[small] if working[i]]
            if not donors:  # only unknown hunters left: nothing to give
                short.pop()
                continue
            d = np.linalg.norm(pos[donors] - t_pos[big], axis=1)
            move = [donors[q] for q in np.argsort(d, kind="stable")[: self.k - len(self.teams[big])]]
            self.teams[big] += move
            self.teams[small] = [i for i in self.teams[small] if i not in move]
            note(big, move, [])
            note(small, [], move)
            short = [j for j in short if 0 < len(self.teams[j]) < self.k]
        for j in [j for j, t in self.teams.items() if not t]:
            del self.teams[j]
        for j in sorted(changes):
            a, r = changes[j]
            if a or r:
                self.log.append((float(time), j, tuple(a), tuple(r)))
