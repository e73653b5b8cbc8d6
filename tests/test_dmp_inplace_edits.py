"""Learned arrays (weights_, start_, goal_) edited in place after a roll-out checked them.

A policy search updates ``weights_`` in place (``weights_ += step``); an update that carries a
NaN, or a goal scaled off the unit sphere, must be refused by name at the next roll-out, not
rolled out as NaN (or as non-unit quaternions) without a word.
"""

from __future__ import annotations

import numpy as np
import pytest

import dmpmanifold as dm
from dmpmanifold.dmp import OrientationDMP
from dmpmanifold.dmp.quaternion import from_rotation_vector
from dmpmanifold.errors import ValidationError


@pytest.fixture()
def orientation_demo():
    t = np.linspace(0.0, 1.0, 101)
    r = t / t[-1]
    q = from_rotation_vector((10 * r**3 - 15 * r**4 + 6 * r**5)[:, None] * np.array([0.8, 0.0, -0.6]))
    return t, q


def test_orientation_weights_edited_in_place_to_nan_are_refused(orientation_demo):
    t, q = orientation_demo
    od = OrientationDMP(5).fit(t, q)
    ref = od.rollout(dt=0.01)
    w00 = float(od.weights_[0, 0])
    od.weights_[0, 0] = np.nan  # used to roll out NaN quaternions
    with pytest.raises(ValidationError, match=r"weights_ contains 1 NaN or infinite value\(s\)"):
        od.rollout(dt=0.01)
    od.weights_[0, 0] = w00  # the fitted numbers again, bit for bit
    np.testing.assert_array_equal(od.rollout(dt=0.01).orientation, ref.orientation)
    # a finite in-place update is taken
    od.weights_ *= 2.0
    np.testing.assert_array_equal(od.rollout(dt=0.01).orientation,
                                  od.rollout(dt=0.01, weights=od.weights_.copy()).orientation)


@pytest.mark.parametrize("attr", ["start_", "goal_"])
def test_orientation_ends_edited_in_place_off_the_unit_sphere_are_refused(orientation_demo, attr):
    t, q = orientation_demo
    od = OrientationDMP(5).fit(t, q)
    od.rollout(dt=0.01)
    getattr(od, attr)[0] *= 2.0  # used to roll out non-unit "quaternions" (|q| up to 2)
    with pytest.raises(ValidationError, match=rf"{attr} must be unit quaternions"):
        od.rollout(dt=0.01)
    getattr(od, attr)[0] = np.nan
    with pytest.raises(ValidationError, match=rf"{attr} contains 1 NaN"):
        od.rollout(dt=0.01)


def test_pose_orientation_weights_edited_in_place_to_nan_are_refused(orientation_demo):
    t, q = orientation_demo
    positions = np.linspace([0.0, 0.0, 0.0], [0.3, 0.1, 0.2], t.shape[0])
    pose = dm.PoseDMP(n_basis=5).fit(t, positions, q)
    pose.rollout(dt=0.01)
    pose.orientation_dmp.weights_[1, 2] = np.inf
    with pytest.raises(ValidationError, match=r"weights_ contains 1 NaN or infinite value\(s\)"):
        pose.rollout(dt=0.01)


@pytest.fixture(scope="module")
def arc_dmp():
    t, y = dm.dmp.minimum_jerk_arc(duration=1.0, dt=0.01)
    return dm.DMP(3, n_basis=10).fit(t, y)


_PATHS = [
    {},                                                  # the matrix-vector path
    {"fields": ("position",)},                           # used to return NaN without a word
    {"dtype": np.float32},                               # likewise
    {"goal": np.array([[0.7, 0.2, 0.6], [0.6, 0.1, 0.5]])},  # shared weights, a batch of goals
    {"weights": None, "start": np.zeros((5, 3))},        # a GEMM over a batch
]


# an attribute the call's own argument replaces is not used on that path: not a case
@pytest.mark.parametrize("attr, kwargs", [(attr, kw) for attr in ("weights_", "start_", "goal_") for kw in _PATHS
                                          if kw.get(attr[:-1]) is None])
def test_position_attribute_edited_in_place_to_nan_is_refused_by_name(arc_dmp, attr, kwargs):
    d = dm.DMP(3, n_basis=10)
    d.weights_, d.start_, d.goal_, d.demo_duration_ = (arc_dmp.weights_.copy(), arc_dmp.start_.copy(),
                                                       arc_dmp.goal_.copy(), 1.0)
    ref = d.rollout(**kwargs)  # checks (and memoises) the three arrays
    name = attr[:-1]
    getattr(d, attr).flat[1] = np.nan
    # used to say "the roll-out overflows: ... too large" (default path) or return NaN (fields=, dtype=)
    with pytest.raises(ValidationError, match=rf"the roll-out would not be finite: {name} hold\(s\) NaN"):
        d.rollout(**kwargs)
    getattr(d, attr).flat[1] = getattr(arc_dmp, attr).flat[1]
    again = d.rollout(**kwargs)
    for field in ("position", "velocity", "acceleration"):
        a, b = getattr(again, field), getattr(ref, field)
        assert (a is None) == (b is None)
        if a is not None:
            np.testing.assert_array_equal(a, b)
