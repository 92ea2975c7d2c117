"""Opponent pools of the target side: the pursuer team of each training episode drawn from a weighted list.

`opponent_pool(opponent, cfg)` reads and builds the pool (every entry checked before any env is built);
each env copy holds its own `PoolDraws` (deep copies of the policies) and draws the opponent at each reset
from a generator of its own: a reset with seed s restarts it at `default_rng([POOL_KEY, s])` (so the
sequence follows the VecEnv's seeds, bit for bit, and no global RNG); an unseeded copy draws from OS entropy.
A one-entry pool never draws: it is the fixed-opponent behaviour.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import baselines

__all__ = ["POOL_KEY", "OpponentPool", "PoolDraws", "opponent_pool", "split_pool"]

POOL_KEY = 26  # keeps the pool's stream apart from the env's own seeds


@dataclass(frozen=True)
class OpponentPool:
    """The pool: entry labels, built pursuer team policies, weights (positive, as given)."""

    labels: tuple[str, ...]
    policies: tuple[Any, ...]
    weights: tuple[float, ...]

    def describe(self) -> list[dict]:
        """[{"opponent": label, "weight": w}, ...] (for the run's json)."""
        return [{"opponent": lab, "weight": w} for lab, w in zip(self.labels, self.weights, strict=True)]


class PoolDraws:
    """One env copy's copies of the pool's policies and its seeded draws."""

    def __init__(self, pool: OpponentPool):
        self.labels = pool.labels
        self.policies = [copy.deepcopy(p) for p in pool.policies]
        w = np.asarray(pool.weights, float)
        self.cum = np.cumsum(w) / w.sum()
        self.rng = np.random.default_rng()

    def draw(self, seed: int | None = None) -> int:
        """The index of the next episode's opponent (a seed restarts the stream first)."""
        if seed is not None:
            self.rng = np.random.default_rng([POOL_KEY, int(seed)])
        if len(self.labels) == 1:
            return 0
        return min(int(np.searchsorted(self.cum, self.rng.random(), side="right")), len(self.labels) - 1)


def split_pool(text: str) -> list[str]:
    """`"ipf,pf,ppo:models/x.zip"` -> its entries (commas inside [...] parameters kept)."""
    from baselines.bench.spec import _split_top

    return [e.strip() for e in _split_top(text)]


def _entries(opponent: Any) -> list[tuple[Any, Any]]:
    if isinstance(opponent, str):
        return [(e, 1.0) for e in split_pool(opponent)]
    if isinstance(opponent, dict):
        return list(opponent.items())
    if isinstance(opponent, (list, tuple)):
        return [tuple(e) if isinstance(e, (list, tuple)) else (e, 1.0) for e in opponent]
    return [(opponent, 1.0)]


def _is_team_policy(obj: Any) -> bool:
    return all(callable(getattr(obj, m, None)) for m in ("reset", "act"))


def opponent_pool(opponent: Any, cfg) -> OpponentPool:
    """The pool of `opponent`: an `OpponentPool` (as it is), a team policy, a name, a comma list of names, a
    list of entries (names or team policies, or (entry, weight) pairs) or a {entry: weight} dict. Names are
    `baselines.make` names, NAME[k=v;...] or NAME:PATH (a learned pursuer model), as `--policies`.
    `ValueError` naming the first bad entry."""
    from baselines.bench.spec import make_policy, parse_policies

    if isinstance(opponent, OpponentPool):
        return opponent
    entries = _entries(opponent)
    if not entries:
        raise ValueError(f"opponent: the pool must name at least one pursuer policy, got {opponent!r}")
    checked = []
    for item in entries:
        if len(item) != 2:
            raise ValueError(f"opponent: pool entries are an entry or an (entry, weight) pair, got {item!r}")
        e, w = item
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w <= 0:
            raise ValueError(f"opponent: pool entry {e!r}: weight must be a finite number > 0, got {w!r}")
        if isinstance(e, str):
            try:
                found = parse_policies(e)
            except ValueError as err:
                raise ValueError(f"opponent: pool entry {e!r}: {err}") from None
            if len(found) != 1:
                raise ValueError(f"opponent: pool entry {e!r} must name one policy")
            spec = found[0]
            if spec.name not in baselines.REGISTRY:
                raise ValueError(f"opponent: pool entry {e!r}: name must be one of {sorted(baselines.REGISTRY)}")
            checked.append((spec.label, spec, float(w)))
        elif _is_team_policy(e):
            checked.append((getattr(e, "label", None) or type(e).__name__, e, float(w)))
        else:
            raise ValueError(f"opponent: pool entry {e!r} is neither a policy name nor a team policy with "
                             "reset(seed) and act(observations)")
    labels = [lab for lab, _, _ in checked]
    if len(set(labels)) != len(labels):
        raise ValueError(f"opponent: the pool has duplicate entries: {labels}")
    policies = []
    for lab, e, _ in checked:
        if not _is_team_policy(e):
            try:
                e = make_policy(e, cfg)
            except ValueError as err:
                raise ValueError(f"opponent: cannot make pool entry {lab!r}: {err}") from None
        if getattr(e, "team", "pursuers") != "pursuers":
            raise ValueError(f"opponent: pool entry {lab!r} acts for the {e.team}, not the pursuers")
        policies.append(e)
    return OpponentPool(tuple(labels), tuple(policies), tuple(w for _, _, w in checked))
