"""Copying and merging the beliefs of a scripted team (`ScriptedTeam` state) when groups split and meet.

When communication groups meet, their members exchange beliefs and all compute
the same merge, so the joined group continues from one belief. The rules:

- *seniority*: the merging beliefs are ordered by the lowest AUV index each
  brings; team-level state (random generator, step counters, IPF's dispersion
  history and degrees) comes from the senior (first) belief.
- *per-AUV state* (explore goal and bans, progress history, escape, PSO
  waypoint, current estimate) comes from the belief that heard that AUV most
  recently (ties: the senior), so every AUV keeps its own.
- *maps*: the obstacle memory keeps each cell's most recent sighting; the
  coarse "cell last seen" times take the maximum; the drift-aware search
  removes a particle either belief removed and keeps each cell's newer current
  estimate; the sighting filter keeps each target's estimate of the newer sighting.
- *assignment*: each AUV's claim (target it hunts, and since when: its last
  "added" entry of the assignment log) comes from the belief that heard it most
  recently. A target claimed by more than `capture_count` AUVs keeps the oldest
  claims, ties to the lowest AUV index; the others become explorers (logged as
  removed at the merge). Ring state (radius, closing, pinned) of a target comes
  from the belief of its first remaining hunter.
- *explore goals* (IPF, PSO: exclusive): two explorers heading for the same cell
  after a merge: the lower index keeps it, the other picks a new one next step.
"""

from __future__ import annotations

import copy
import operator

import numpy as np

__all__ = ["clone", "merge", "claim_times", "CONSTANT", "PER_AUV", "TEAM", "SPECIAL"]

CONSTANT = ("config", "params", "layout", "dirs", "cell_centres", "hist_len", "rows", "replan_every", "diagonal",
            "k_districts")
PER_AUV = ("goal", "banned_until", "hist", "hist_n", "escape_until", "escape_sense", "hunt_ff", "waypoint",
           "exploring", "current.thrust", "current.estimate", "current.command", "current.samples")
TEAM = ("rng", "steps", "hist_k", "delta_hist", "degrees", "_push_sum", "_explore_steps")  # pushes: diagnostics
SPECIAL = ("memory", "cell_seen", "assigner", "ring_r", "ring_closing", "ring_wait", "ring_pinned", "current",
           "search", "sightings")
_RING = ("ring_r", "ring_closing", "ring_wait", "ring_pinned")


def clone(policy):
    """An independent copy of a scripted team's state (the static parts shared)."""
    new = copy.copy(policy)
    new.__dict__ = {k: v if k in CONSTANT else copy.deepcopy(v) for k, v in policy.__dict__.items()}
    return new


def _get(obj, path: str):
    try:
        return operator.attrgetter(path)(obj)
    except AttributeError:
        return None


def merge(policies: list, owner: np.ndarray, time: float) -> None:
    """Merge `policies` (senior first) into `policies[0]`, in place; `owner` (A,) the index of the policy
    that heard each AUV most recently (see the module docstring)."""
    base, others = policies[0], policies[1:]
    if not others:
        return
    for path in PER_AUV:
        dst = _get(base, path)
        if dst is None:
            continue
        for k, other in enumerate(others, start=1):
            rows = owner == k
            if rows.any():
                dst[rows] = _get(other, path)[rows]
    for other in others:
        newer = other.memory.seen > base.memory.seen
        base.memory.seen[newer] = other.memory.seen[newer]
        base.memory.point[newer] = other.memory.point[newer]
        np.maximum(base.cell_seen, other.cell_seen, out=base.cell_seen)
        if base.search is not None:
            base.search.merge(other.search)
        if base.sightings is not None:
            base.sightings.merge(other.sightings)
    if hasattr(base, "assigner"):
        _merge_assignment(policies, owner, time)
    if base.params.goal_exclusion:
        _unique_goals(base.goal)


def claim_times(assigner) -> dict[int, float]:
    """AUV -> time it joined the team it hunts now (its last "added" log entry for that target)."""
    hunting = {i: j for j, team in assigner.teams.items() for i in team}
    out: dict[int, float] = {}
    for t, j, added, _ in reversed(assigner.log):
        for i in added:
            if hunting.get(i) == j and i not in out:
                out[i] = t
    return {i: out.get(i, -np.inf) for i in hunting}


def _merge_assignment(policies: list, owner: np.ndarray, time: float) -> None:
    base = policies[0]
    k = base.assigner.k
    claims = []  # (since, auv, target)
    for i in range(len(owner)):
        a = policies[owner[i]].assigner
        since = claim_times(a)
        for j, team in a.teams.items():
            if i in team:
                claims.append((since[i], i, j))
    teams: dict[int, list[int]] = {}
    dropped: dict[int, list[int]] = {}
    for _, i, j in sorted(claims):
        (teams.setdefault(j, []) if len(teams.get(j, [])) < k else dropped.setdefault(j, [])).append(i)
    log = list(base.assigner.log)
    for other in policies[1:]:
        o = other.assigner.log
        n = 0
        while n < min(len(o), len(base.assigner.log)) and o[n] == base.assigner.log[n]:
            n += 1
        log += o[n:]
    log.sort(key=lambda e: e[0])
    log += [(float(time), j, (), tuple(r)) for j, r in sorted(dropped.items())]
    rings = {name: {} for name in _RING}
    for j, team in teams.items():
        src = next((p for p in [policies[owner[team[0]]], *policies] if j in p.ring_r), None)
        if src is not None:
            for name in _RING:
                rings[name][j] = getattr(src, name)[j]
    base.assigner.teams, base.assigner.log = teams, log
    for name in _RING:
        setattr(base, name, rings[name])


def _unique_goals(goal: np.ndarray) -> None:
    """Keep each explore goal cell for its lowest-index AUV; the others drop it (-1)."""
    seen: set[int] = set()
    for i, g in enumerate(goal):
        if g >= 0:
            if g in seen:
                goal[i] = -1
            seen.add(int(g))
