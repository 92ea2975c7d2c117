"""The registry's factories of the scripted team policies (`baselines.make("ipf", config)` and the others):
each imports its controller only when called."""

from __future__ import annotations

__all__ = ["ipf", "ipf_current", "pf", "pf_greedy", "pso", "random", "chase"]


def ipf(config, **params):
    from .distributed import Decentralised
    from .ipf import IPF

    return Decentralised(IPF, config, **params)


def ipf_current(config, **params):
    return ipf(config, **{"current_compensation": True, "current_search": True, **params})


def pf(config, **params):
    from .distributed import Decentralised
    from .pf import PF

    return Decentralised(PF, config, **params)


def pf_greedy(config, **params):
    from .distributed import Decentralised
    from .pf_greedy import PFGreedy

    return Decentralised(PFGreedy, config, **params)


def pso(config, **params):
    from .distributed import Decentralised
    from .pso import PSO

    return Decentralised(PSO, config, **params)


def random(config, **params):
    from .random_policy import RandomPolicy

    return RandomPolicy(config, **params)


def chase(config, **params):
    from .chase import ChasePolicy

    return ChasePolicy(config, **params)
