"""Decentralised scripted teams: every AUV decides from what its communication group knows.

`Decentralised(IPF, config)` is the team policy `baselines.make` builds for the
scripted controllers. Each step it splits the observations into communication
groups (AUV i hears j when i's observation shows j working; the groups are the
connected components of "i hears j or j hears i"), and each group runs its own
belief, a scripted controller (`ScriptedTeam`) fed only with the group's
observations, and takes the actions of its own members. The members of a group
hear the same observations and run the same deterministic code, so they hold the
same belief: it is kept once per group. A group that splits goes on from copies
of its belief; groups that meet merge theirs (`merge.py`: the senior belief, the
lowest AUV index, gives the team-level state; each AUV's own state and claim come
from the belief that heard it last; conflicting claims on a target keep the
oldest ones).

A teammate outside the group reads as zeros in the observation: *unknown*, not
broken (the observation decoder would call it broken). Its last heard position
and its claim on a target are kept. An AUV is known broken when its row says so
(global sharing shows broken teammates) or when it drops out of the group while
its last heard position is within `comm_range - margin` of a member, margin =
v_max (2 dt + share_delay) + 4 position_noise (it could not have moved out of range
in one step, so it stopped talking: broken).

With global sharing (the default `comm_range=None`) every working AUV is in one
group for the whole episode, so the decisions are the centralised controller's,
bit for bit.
"""

from __future__ import annotations

import numpy as np

from auv_hunt_env.observation import M_WORKING, N_TEAMMATE_COLUMNS

from ..protocol import TeamView, _present, decode_batch, njit
from .merge import clone, merge

__all__ = ["Decentralised", "Roster", "comm_components"]


class Roster:
    """What one belief knows of each teammate: the step it was last heard (-1: never), where, and
    whether it is known to be broken."""

    def __init__(self, n_auvs: int):
        self.heard = np.full(n_auvs, -1, np.int64)
        self.last_pos = np.zeros((n_auvs, 2))
        self.broken = np.zeros(n_auvs, bool)

    def copy(self) -> Roster:
        new = Roster(0)
        new.heard, new.last_pos, new.broken = self.heard.copy(), self.last_pos.copy(), self.broken.copy()
        return new

    def complete(self, view: TeamView, row_known: np.ndarray, step: int, comm_range: float | None,
                 margin: float) -> None:
        """Mark in `view` (in place) who is known (`view.known`), fill the unknown ones' positions with
        their last heard ones and infer breakdowns. `row_known` (A,): the first observer's teammate rows
        that are not zeros (and itself)."""
        if row_known.all():  # everyone in the group (global sharing)
            self.broken |= ~view.working
            view.known = row_known
            self.heard[:] = step
            self.last_pos[:] = view.pos
            return
        known = row_known.copy()
        known[view.present] = True
        self.broken |= known & ~view.working
        heard_now = known.copy()
        if not known.all():
            if comm_range is not None:
                lost = ~known & ~self.broken & (self.heard == step - 1)
                for j in np.flatnonzero(lost):
                    d = np.hypot(*(view.present_pos - self.last_pos[j]).T).min()
                    self.broken[j] = d <= comm_range - margin  # it could not have left the range: stopped
            known |= self.broken
            fill = ~heard_now & (self.heard >= 0)
            view.pos[fill] = self.last_pos[fill]
            view.vel[~heard_now] = 0.0
            view.working[~heard_now] = False
        view.known = known
        self.heard[heard_now] = step
        self.last_pos[heard_now] = view.pos[heard_now]


class _Belief:
    __slots__ = ("policy", "roster")

    def __init__(self, policy, roster: Roster):
        self.policy, self.roster = policy, roster

    def copy(self) -> _Belief:
        return _Belief(clone(self.policy), self.roster.copy())


class Decentralised:
    """A scripted team run per communication group (see the module docstring). Attributes of the
    controller (`assignment`, `assignment_log`, `params`, ...) read those of the senior group's belief
    (the group of the lowest-index working AUV); `beliefs` maps each AUV to its group's controller."""

    def __init__(self, cls: type, config=None, **params):
        self.root = cls(config, **params)
        self.config, self.layout = self.root.config, self.root.layout
        self.n_auvs = self.config.n_auvs
        mates = self.layout.parts["teammates"]
        self._o_mates, self._w_mates = mates[0].start, mates[1][1]  # start and row width (padded: + present)
        c = self.config
        self._margin = c.max_body_speed * (2.0 * c.dt + c.share_delay) + 4.0 * c.position_noise
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.root.reset(seed)
        first = _Belief(self.root, Roster(self.n_auvs))
        self._of = [first] * self.n_auvs
        self._senior = first
        self.step = 0

    @property
    def beliefs(self) -> dict[int, object]:
        """AUV index -> the controller its group runs."""
        return {i: b.policy for i, b in enumerate(self._of)}

    @property
    def rosters(self) -> dict[int, Roster]:
        """AUV index -> what its group knows of each teammate."""
        return {i: b.roster for i, b in enumerate(self._of)}

    def __getattr__(self, name: str):
        if name.startswith("_") or name in ("root",):
            raise AttributeError(name)
        return getattr(self._senior.policy, name)

    def act(self, observations: dict) -> dict:
        present, names = _present(tuple(observations))
        batch = np.array([observations[k] for k in names], dtype=np.float64)
        labels, rows_known = comm_components(batch, present, self.n_auvs, self._o_mates, self._w_mates)
        first = self._of[present[0]]
        if labels.max() == labels[0] and all(self._of[i] is first for i in present):  # one group, as before
            groups, beliefs = [np.arange(len(present))], [first]
        else:
            groups = [np.flatnonzero(labels == g) for g in np.unique(labels)]  # by lowest member
            beliefs = self._regroup(groups, present)
        out: dict = {}
        for rows, b in zip(groups, beliefs):
            sub = batch if len(rows) == len(present) else batch[rows]
            view = decode_batch(sub, present[rows], [names[r] for r in rows], self.layout, self.n_auvs)
            b.roster.complete(view, rows_known[rows[0]], self.step, self.config.comm_range, self._margin)
            out.update(b.policy.act_view(view))
        self._senior = beliefs[0]
        self.step += 1
        return out

    def _regroup(self, groups: list[np.ndarray], present: np.ndarray) -> list[_Belief]:
        """The belief of each group: its members' previous beliefs (copied if another group continues from
        the same one), merged when there are several."""
        claimed: set[int] = set()
        out = []
        for rows in groups:
            members = present[rows]
            sources: list[_Belief] = []
            for i in members:
                if all(self._of[i] is not s for s in sources):
                    sources.append(self._of[i])
            parts = []
            for s in sources:
                parts.append(s.copy() if id(s) in claimed else s)
                claimed.add(id(s))
            out.append((members, sources, parts))
        result = []
        for members, sources, parts in out:
            b = parts[0] if len(parts) == 1 else self._merge(members, sources, parts)
            for i in members:
                self._of[i] = b
            result.append(b)
        return result

    def _merge(self, members: np.ndarray, sources: list[_Belief], parts: list[_Belief]) -> _Belief:
        src_of = {i: next(k for k, s in enumerate(sources) if s is self._of[i]) for i in members}
        heard = np.stack([p.roster.heard for p in parts])  # (S, A)
        owner = heard.argmax(axis=0)  # most recent; ties: the senior (first)
        for i, k in src_of.items():
            owner[i] = k
        base = parts[0]
        merge([p.policy for p in parts], owner, base.policy.steps * self.config.dt)
        r = base.roster
        cols = np.arange(self.n_auvs)
        r.heard = heard[owner, cols]
        r.last_pos = np.stack([p.roster.last_pos for p in parts])[owner, cols]
        r.broken = np.logical_or.reduce([p.roster.broken for p in parts])
        return base


@njit
def comm_components(batch, present, n_auvs, o_mates, w_mates):
    """(P,) group label (lowest member's AUV index) of each observer, and (P, A) which AUVs each observer's
    teammate rows (from `o_mates`, `w_mates` wide) show (nonzero) plus itself. Observer i hears j when its row
    of j says working; groups are the connected components of "i hears j or j hears i" among the present AUVs."""
    P = len(present)
    row_of, parent = np.empty(n_auvs, np.int64), np.empty(P, np.int64)
    for j in range(n_auvs):
        row_of[j] = -1
    for r in range(P):
        row_of[present[r]] = r
        parent[r] = r
    shows = np.empty((P, n_auvs), np.bool_)  # every entry is set below
    for r in range(P):
        i = present[r]
        shows[r, i] = True
        k = 0
        for j in range(n_auvs):
            if j == i:
                continue
            c = o_mates + w_mates * k
            k += 1
            nz = False
            for q in range(N_TEAMMATE_COLUMNS):
                if batch[r, c + q] != 0.0:
                    nz = True
            shows[r, j] = nz
            if batch[r, c + M_WORKING] > 0.5 and row_of[j] >= 0:  # union
                a, b = r, row_of[j]
                while parent[a] != a:
                    a = parent[a]
                while parent[b] != b:
                    b = parent[b]
                if a != b:
                    parent[max(a, b)] = min(a, b)
    labels = np.empty(P, np.int64)
    for r in range(P):
        a = r
        while parent[a] != a:
            a = parent[a]
        labels[r] = present[a]
    return labels, shows
