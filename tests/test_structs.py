"""`structs.bundle`: the one set-up of a kernel bundle (numba type, boxing, cached constructor, intrinsic)."""

from __future__ import annotations

import copy
import pickle
import sys

import numpy as np
import pytest

import auv_hunt_env.geometry as geometry
from auv_hunt_env.jit import njit
from auv_hunt_env.structs import KernelData, LazyBundle, bundle


class PairData(KernelData):
    """A test bundle: an array and a scale."""

    FIELDS = ("values", "scale")


make_pair_data = bundle(PairData)


@njit
def _scaled_sum(p):
    return p.values.sum() * p.scale


@njit
def _build_in_a_kernel(values):
    return make_pair_data((values, 2.0))


class Owner:
    kernel_data = LazyBundle(PairData)

    def __init__(self, values):
        self.kernel_fields = PairData.values(values=values, scale=0.5)


def test_bundle_sets_up_type_constructor_and_intrinsic():
    module = sys.modules[__name__]
    assert module.PairDataType.__name__ == "PairDataType" and module._new_pair_data is PairData._new
    x = np.arange(4.0)
    p = PairData.build(values=x, scale=3.0)
    assert _scaled_sum(p) == 18.0
    x[0] = 10.0  # arrays are shared, not copied
    assert _scaled_sum(p) == 48.0
    assert _scaled_sum(_build_in_a_kernel(np.ones(3))) == 6.0
    assert _scaled_sum(Owner(np.ones(2)).kernel_data) == 1.0
    for clone in (pickle.loads(pickle.dumps(p)), copy.deepcopy(p)):
        assert _scaled_sum(clone) == 48.0
    with pytest.raises(TypeError, match="missing fields"):
        PairData.build(values=x)


def test_the_env_bundles_are_set_up_by_bundle():
    """The constructor of each env bundle is its module's own function (numba's cache is keyed by that file)."""
    assert geometry.SonarData._new is geometry._new_sonar_data
    assert geometry._new_sonar_data.py_func.__code__.co_filename == geometry.__file__
    assert geometry._new_sonar_data.py_func.__module__ == "auv_hunt_env.geometry"
