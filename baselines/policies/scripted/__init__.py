"""The scripted team policies: the paper's IPF (SPEC 6.1), PF and pf_greedy (6.2), PSO (6.3), random, chase.

    team.py      ScriptedTeam (decoding, memory, explore goals, escape, obstacle field) + FieldParams
    memory.py    ObstacleMemory, the team's grid of sonar hits
    fields.py    the obstacle field: sonar and AUV repulsion, safety filter
    degrees.py   IPF's dispersion, homodromous and district degrees and the descent of U = sum w / H
    assignment.py  TaskAssigner, the hunters' assignment to targets
    ring.py      the staged ring slots of IPF and PSO (RingMixin)
    pf.py        the paper's PF: assignment, exploring pull, ring, obstacle field (IPF without the degrees)
    ipf.py       IPF = PF + the three degrees
    pf_greedy.py, pso.py, random_policy.py, chase.py   the other policies and their parameter dataclasses

Build them with `baselines.make(name, config=...)`. The inner loops run in
numba kernels beside the code they serve. Each kernel does the same
floating-point operations, in the same order, as the NumPy expression it
replaces (sums start from their first term and run in index order, ties go to
the first index, no fused multiply-add), so the decisions are bit-for-bit
those of the vectorised code; transcendental functions (sin, cos, atan2) stay
in NumPy.
"""
