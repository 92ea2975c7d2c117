"""How the numba kernels (the env's and the baselines') are compiled, and what keeps their first compile short.

Compiled code is cached in `__pycache__` (`cache=True`), so only the first run on a machine compiles;
that run pays for every kernel, every signature and every numba library function the kernels use
(0.1-0.6 s of CPU each), so:

- one set of compile flags for every kernel of both packages: numba compiles a library function (`min`,
  `np.empty`, ...) once per argument types *and caller flags*, so kernels whose flags differed compiled it
  twice. Every kernel uses NumPy's error model (a float division by zero gives inf / nan instead of raising;
  no kernel divides by zero, and the check is code to compile);
- a code path a config does not take is not compiled: a `None` argument prunes the branch behind
  `if x is not None` at compile time (e.g. `perception._perceive` without a finite `comm_range`, the
  sensor limits when they are all off);
- few library signatures: arrays are allocated as `np.empty(shape)` (float64), `np.empty(shape, np.int64)`
  or `np.empty(shape, np.bool_)` (each dtype spelling and each shape type is a signature of its own), zeroed
  ones by `zeros2(n)` ((n, 2) float64) and `falses(n)` below (`np.zeros` compiles itself, a second
  `np.empty` and a fill per signature); no `np.full`, `np.arange`, `a.sum()`, `int(math.floor(x))` (a loop
  or `math.floor` alone does it);
- no array slice assignment from an array (`a[i:j] = b`: numba compiles an error formatter for it),
  no `np.sort` (`rules.sort_prefix` is the insertion sort numba runs on short arrays), no boolean
  indexing or array expressions (`np.flatnonzero(a & b)`, `a[mask]`, `1.0 - w / c`): plain loops;
- no literal `0` as the argument of another kernel (`n = 0; ...; f(a, n)` compiles `f` for
  `Literal[int](0)` and again for `int64`): start such counters as `np.int64(0)`;
- no C-callable wrapper (`no_cfunc_wrapper`): nothing takes a kernel's address; and a function that only
  kernels call in a run is a `helper`: no Python wrapper (its unboxing code is a good part of a small
  kernel's compile) and no cache entry of its own (its callers' cache entries hold its code). A helper
  compiles with the kernels' flags (the wrapper is dropped after typing, `_NoPythonWrapper`), so the
  library functions it uses are the kernels' ones. Python calls a helper's code through `entry(h)`, a
  kernel of its own; a function Python calls in the same runs as kernels do stays a kernel
  (`targets.target_demands`, `fields._clip_norm`), or it would compile twice. A small function of
  scalars called from several places (`targets._unit2`, `fields.unit_xy`, `rules.sort_prefix`) is a
  `helper`, not `inline`: numba's inlining runs the untyped pipeline again at every call site, which cost
  more than compiling it once; `inline` is left to functions of arrays and bundles called at one place
  (`sensing.pair_offsets`, `sensing._window`), where a call would pass every array field;
- structref bundles are filled by one intrinsic (`structs.constructor`), not by numba's per-type
  constructor function.
"""

from __future__ import annotations

import functools

import numba
import numpy as np
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import AnalysisPass, register_pass
from numba.core.registry import CPUDispatcher
from numba.core.typed_passes import AnnotateTypes

__all__ = ["njit", "helper", "inline", "entry", "zeros2", "falses"]

_FLAGS = dict(nogil=True, error_model="numpy", no_cfunc_wrapper=True)

njit = functools.partial(numba.njit, cache=True, **_FLAGS)
"""A kernel: cached, without the GIL, NumPy's error model, without a C-callable wrapper."""


@register_pass(mutates_CFG=False, analysis_only=True)
class _NoPythonWrapper(AnalysisPass):
    """Lower without the Python wrapper: set after typing, so the library functions the function's typing
    compiled saw the kernels' flags (numba keys them by the caller's flags, `no_cpython_wrapper` included)."""

    _name = "auv_hunt_no_python_wrapper"

    def __init__(self):  # numba's passes declare __init__ abstract
        AnalysisPass.__init__(self)

    def run_pass(self, state):
        state.flags.no_cpython_wrapper = True
        return False


class _HelperCompiler(CompilerBase):
    """numba's nopython pipeline with `_NoPythonWrapper` before the lowering."""

    def define_pipelines(self):
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(_NoPythonWrapper, AnnotateTypes)
        pm.finalize()
        return [pm]


class _HelperDispatcher(CPUDispatcher):
    """A helper's dispatcher: it has no Python wrapper, so a call from Python raises instead of crashing."""

    def __call__(self, *args, **kws):
        f = self.py_func
        raise TypeError(f"{f.__module__}.{f.__qualname__} is a helper of kernels (no Python wrapper): from Python "
                        f"call auv_hunt_env.jit.entry({f.__name__})(...)")


def helper(func):
    """A function only kernels call (not callable from Python, see `entry`): the kernels' flags, without a
    Python wrapper and without a cache entry of its own (its callers' entries hold its code)."""
    if numba.config.DISABLE_JIT:
        return func
    return _HelperDispatcher(py_func=func, locals={}, targetoptions={"nopython": True, **_FLAGS},
                             pipeline_class=_HelperCompiler)


inline = functools.partial(njit, inline="always")
"""A small helper of kernels, compiled inside each caller (numba inlines it) rather than on its own: for a
function of arrays or bundles called at one place (see the module docstring)."""


@functools.cache
def entry(h):
    """The Python-callable kernel of helper `h` (the same code, a dispatcher of its own): Python calls
    `entry(h)(...)`, kernels call `h`, so a run whose kernels call `h` compiles no Python wrapper and no cache
    entry for it, and one that calls it only from Python compiles only the kernel."""
    return njit(getattr(h, "py_func", h))


@helper
def zeros2(n):
    """`np.zeros((n, 2))` in kernels (see the module docstring)."""
    out = np.empty((n, 2))
    for i in range(n):
        out[i, 0] = out[i, 1] = 0.0
    return out


@helper
def falses(n):
    """`np.zeros(n, np.bool_)` in kernels (see the module docstring)."""
    out = np.empty(n, np.bool_)
    for i in range(n):
        out[i] = False
    return out
