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
