"""The rules that keep the first compile short (`auv_hunt_env.jit`), checked on the code: one set of compile
flags for every kernel, kernels that compile without the code paths a config does not take, bundles built
together, and the compile profiler that measures it all."""

from __future__ import annotations

import importlib
import pickle
import pkgutil

import numba
import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

import auv_hunt_env
import baselines
import baselines.policies.scripted
from auv_hunt_env import HuntConfig
from auv_hunt_env.geometry import Sonar, SonarData
from auv_hunt_env.jit import _FLAGS, entry, falses, zeros2
from auv_hunt_env.limits import SensorLimits
from auv_hunt_env.sensing import TeamKnowledge, ray_directions
from baselines.perf.compile_profile import PARTS, run_profile


def _kernel_modules():
    """The modules that define kernels: the env's and the scripted controllers' (not the entry points)."""
    names = ["baselines.policies.protocol"]
    for pkg in (auv_hunt_env, baselines.policies.scripted):
        names += [i.name for i in pkgutil.iter_modules(pkg.__path__, pkg.__name__ + ".") if i.name.split(".")[-1]
                  != "__main__"]
    return [importlib.import_module(n) for n in names]


def _dispatchers():
    for mod in _kernel_modules():
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__:
                yield f"{mod.__name__}.{name}", obj


def test_every_kernel_compiles_with_the_shared_flags():
    """Library functions (min, np.empty, ...) compile once per argument types *and caller flags*: every kernel
    of both packages must use `auv_hunt_env.jit`'s decorators."""
    found = dict(_dispatchers())
    assert "auv_hunt_env.perception._perceive" in found and "baselines.policies.scripted.degrees.degree_step" in found
    for name, d in found.items():
        opts = d.targetoptions
        assert {k: opts.get(k) for k in _FLAGS} == _FLAGS, name
        assert set(opts) - set(_FLAGS) <= {"no_cpython_wrapper", "inline", "nopython", "boundscheck"}, (name, opts)
        assert not opts.get("boundscheck"), name


def test_zeroed_arrays():
    z, f = entry(zeros2)(3), entry(falses)(4)
    assert z.shape == (3, 2) and z.dtype == np.float64 and not z.any() and not np.signbit(z).any()
    assert f.shape == (4,) and f.dtype == np.bool_ and not f.any()
    assert entry(zeros2)(0).shape == (0, 2) and entry(falses)(0).shape == (0,)


def test_entry_is_the_helpers_code_callable_from_python():
    """A helper has no Python wrapper (a call from Python raises, naming `entry`); its `entry` is one kernel
    (memoised) of the same function, with the shared flags."""
    with pytest.raises(TypeError, match=r"entry\(zeros2\)"):
        zeros2(3)
    assert entry(zeros2) is entry(zeros2) and entry(zeros2).py_func is zeros2.py_func
    assert {k: entry(zeros2).targetoptions.get(k) for k in _FLAGS} == _FLAGS


def test_helpers_and_kernels_share_the_library_functions():
    """numba compiles a library function (np.empty, min, ...) once per argument types *and caller flags*: a
    helper's typing sees the kernels' flags, so a kernel and a helper allocating alike compile np.empty once
    (a helper made with numba's own `no_cpython_wrapper` flag compiled it a second time)."""
    code = """
import numba
import numpy as np
from auv_hunt_env.jit import _FLAGS, helper
h = {helper}(lambda n: np.empty((n, 2)))
k = numba.njit(**_FLAGS)(lambda n: h(n).shape[0] + np.empty((n, 2)).shape[0])
assert k(3) == 6
"""
    ours = run_profile(code.format(helper="helper"))["signatures"]["numba library functions"]
    flagged = run_profile(code.format(helper="numba.njit(no_cpython_wrapper=True, **_FLAGS)"))["signatures"]
    assert ours < flagged["numba library functions"]


def test_limits_off_means_no_limits_bundle():
    assert SensorLimits(HuntConfig()).kernel_data is None
    for field, value in (("position_noise", 0.5), ("sonar_noise", 0.5), ("detection_prob", 0.9), ("share_delay", 1.0)):
        assert SensorLimits(HuntConfig(**{field: value})).kernel_data is not None, field
    env = auv_hunt_env.parallel_env()
    env.reset(seed=0)
    assert env.unwrapped.perception._limits is None and env.unwrapped.perception._delayed is None


def test_sensing_without_limits_equals_limits_that_change_nothing():
    """The pruned kernel (limits None) and the full one with every detection on and zero noise agree bit for bit."""
    lim = SensorLimits(HuntConfig(n_auvs=4, n_targets=2, capture_count=3, detection_prob=0.5))
    lim.detect[:] = True  # the limit is on (its code runs) but detects everything
    rng = np.random.default_rng(1)
    a, b = TeamKnowledge(4, 2, 15.0), TeamKnowledge(4, 2, 15.0)
    groups = np.array([0, 0, 2, 2])
    for t in range(30):
        d2 = rng.uniform(0, 400, (2, 4))
        working = rng.random(4) < 0.9
        tpos, tvel = rng.uniform(0, 120, (2, 2)), rng.normal(0, 0.1, (2, 2))
        new_a = a.update(d2, working, tpos, tvel, float(t), groups)
        new_b = b.update(d2, working, tpos, tvel, float(t), groups, lim.kernel_data)
        np.testing.assert_array_equal(new_a, new_b)
        for k in ("found", "sensed", "known", "pos", "vel", "seen_at"):
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)


def test_bundles_built_alone_or_together_read_the_owners_arrays():
    """A module's bundle is built on first use when the module runs alone, or handed in by `Perception`'s one
    constructor call: both read (and write) the owner's arrays, so the kernels give the same results."""
    env = auv_hunt_env.parallel_env("comparison")
    env.reset(seed=3)
    u, cfg = env.unwrapped, env.config
    alone = Sonar(ray_directions(cfg.n_rays), cfg.sensing_range, u.polys, cfg.area_size)
    assert "_kernel_data" not in vars(alone)
    circles = u.world.obstacle_circles()
    np.testing.assert_array_equal(alone.sweep(u.world.pos, circles), u.sonar.sweep(u.world.pos, circles))
    assert isinstance(alone.kernel_data, SonarData) and isinstance(u.sonar.kernel_data, SonarData)
    np.testing.assert_array_equal(u.sonar.sweep(u.world.pos, circles)[: cfg.n_auvs], u.perception.rays[: cfg.n_auvs])
    t = u.targets  # its bundle (made with Perception's) holds the targets' own heading and speed arrays
    t.heading[:], t.speed[:], t.planned, t.step_count = 0.25, 0.1, None, 1  # step 1: no random-walk draw
    far = np.full_like(u.perception.d2, 1e9)  # no AUV sensed, no ray short: the targets wander on their heading
    out = t.act(np.random.default_rng(0), u.perception.rel, far, u.world.auv_working,
                np.full((cfg.n_targets, cfg.n_rays), 99.0), u._ray_dirs)
    np.testing.assert_array_equal(out, np.tile([0.1 * np.cos(0.25), 0.1 * np.sin(0.25)], (cfg.n_targets, 1)))
    copy = pickle.loads(pickle.dumps(u.perception.kernel_data))  # bundles pickle through their fields
    assert type(copy) is type(u.perception.kernel_data)


def test_bundle_fields_are_checked():
    with pytest.raises(TypeError, match=r"SonarData: missing fields \['size'\], unknown \['sise'\]"):
        SonarData.values(dirs=np.zeros((2, 2)), max_range=1.0, sise=1.0, edges=np.zeros((0, 4)),
                         normals=np.zeros((0, 2)), offsets=np.zeros(0), starts=np.zeros(0, np.int64),
                         ends=np.zeros(0, np.int64), centres=np.zeros((0, 2)), radii=np.zeros(0))


def test_compile_profile_attributes_the_first_compile():
    """A new process with an empty cache compiles `zeros2` once: the profile names it, with its time split into
    the four parts, and the numba library functions it pulls in (np.empty) on their own row."""
    p = run_profile("from auv_hunt_env.jit import entry, zeros2\nentry(zeros2)(3)\nentry(zeros2)(5)\n")
    assert set(p["inclusive"]) == {"auv_hunt_env.jit.zeros2"}
    assert p["signatures"]["auv_hunt_env.jit.zeros2"] == 1
    assert "numba library functions" in p["exclusive"]
    row = p["exclusive"]["auv_hunt_env.jit.zeros2"]
    assert set(row) == set(PARTS) and row["typing"] > 0 and row["lowering"] > 0 and row["llvm"] > 0
    total = sum(sum(v.values()) for v in p["exclusive"].values())
    assert total == pytest.approx(p["compile_s"]) and p["compile_s"] <= p["cpu_s"]
    assert p["inclusive"]["auv_hunt_env.jit.zeros2"] == pytest.approx(total, rel=0.05)


@pytest.mark.parametrize("workload", ["env", "ipf_comparison"])
def test_first_run_compiles_each_function_once(workload):
    """A first run compiles each of our functions for one signature: a kernel Python calls as well as kernels
    is one `njit` kernel, not a helper plus its `entry` (that would compile it twice)."""
    from baselines.perf.cold import COLD

    p = run_profile(COLD[workload])
    ours = {k: n for k, n in p["signatures"].items() if k != "numba library functions"}
    assert "auv_hunt_env.perception._perceive" in ours
    assert {k: n for k, n in ours.items() if n != 1} == {}


def test_compile_flags_are_numba_options():
    """`_FLAGS` are real numba options (a typo would be ignored silently by functools.partial until compile)."""
    f = numba.njit(**_FLAGS)(lambda x: x + 1)
    assert f(1) == 2
