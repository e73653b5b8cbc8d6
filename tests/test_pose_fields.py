"""``fields=``, ``dtype=`` and ``out=`` of PoseDMP.rollout and OrientationDMP.rollout, and their reprs.

The same keywords, meanings and refusals as ``DMP.rollout`` (tests/test_dmp.py): only the named
quantities, float64 or float32, written into the caller's arrays.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dmpmanifold as dm
from dmpmanifold.dmp import orientation as orientation_module
from dmpmanifold.dmp import quaternion as Q
from dmpmanifold.dmp.demos import minimum_jerk_arc
from dmpmanifold.dmp.orientation import ORIENTATION_FIELDS, OrientationDMP
from dmpmanifold.dmp.pose import POSE_FIELDS, PoseDMP
from dmpmanifold.errors import ValidationError

TAU = 5.0
DT = 0.01  # 501 samples: the RK4 integration stays quick
N_STEPS = 501


def _orientation_demo() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, TAU + 0.0005, 0.001)
    r = t / TAU
    m = 10 * r**3 - 15 * r**4 + 6 * r**5
    bump = 64 * r**3 * (1 - r) ** 3
    rv = np.stack((0.8 * m, 0.5 * bump, -0.6 * m + 0.3 * bump), axis=1)
    return t, Q.multiply(Q.from_rotation_vector(rv), Q.from_rotation_vector(np.array([0.1, 0.2, 0.3])))


@pytest.fixture(scope="module")
def pose() -> PoseDMP:
    t, y = minimum_jerk_arc(duration=TAU, dt=0.001)
    _, q = _orientation_demo()
    return dm.PoseDMP(n_basis=20, tau=TAU).fit(t, y, q)


@pytest.fixture(scope="module")
def odmp(pose) -> OrientationDMP:
    return pose.orientation_dmp


def _goal_quaternions(odmp, n=3, seed=0):
    rng = np.random.default_rng(seed)
    turns = Q.from_rotation_vector(rng.uniform(-0.4, 0.4, (n, 3)))
    return Q.multiply(turns, np.broadcast_to(odmp.goal_, (n, 4)))


def _goal_positions(pose, n=3, seed=1):
    rng = np.random.default_rng(seed)
    return pose.position_dmp.goal_ + rng.uniform(-0.2, 0.2, (n, 3))


def _close(a, b, rtol):
    scale = float(np.abs(b).max())
    assert float(np.abs(a - b).max()) <= rtol * scale


# ----------------------------------------------------------------------------- OrientationDMP


@pytest.fixture(scope="module")
def o_ref(odmp):
    """The default (all-field, float64) batched roll-out the options are compared with."""
    return odmp.rollout(goal=_goal_quaternions(odmp), dt=DT)


@pytest.mark.parametrize("field", ORIENTATION_FIELDS)
def test_orientation_fields_give_the_default_numbers(odmp, o_ref, field):
    r = odmp.rollout(goal=_goal_quaternions(odmp), dt=DT, fields=(field,))
    assert all(getattr(r, f) is None for f in ORIENTATION_FIELDS if f != field)
    got = getattr(r, field)
    assert got.dtype == np.float64 and got.flags.c_contiguous and r.is_batch
    # the same integration and the same conversion: bit for bit
    np.testing.assert_array_equal(got, getattr(o_ref, field))
    np.testing.assert_array_equal(r.t, o_ref.t)


def test_orientation_float32_is_the_float64_rollout_cast(odmp, o_ref):
    r = odmp.rollout(goal=_goal_quaternions(odmp), dt=DT, fields=("angular_acceleration", "orientation"),
                     dtype=np.float32)
    assert r.angular_velocity is None
    for name in ("orientation", "angular_acceleration"):
        got = getattr(r, name)
        assert got.dtype == np.float32
        np.testing.assert_array_equal(got, getattr(o_ref, name).astype(np.float32))
    # dtype alone: every field, float32, the default's order of fields
    every = odmp.rollout(dt=DT, dtype="float32")
    single = odmp.rollout(dt=DT)
    for name in ORIENTATION_FIELDS:
        np.testing.assert_array_equal(getattr(every, name), getattr(single, name).astype(np.float32))


def test_orientation_out_is_written_in_place_and_returned(odmp, o_ref):
    goals = _goal_quaternions(odmp)
    quat = np.full((3, N_STEPS, 4), np.nan, dtype=np.float32)
    omega = np.full((3, N_STEPS, 3), np.nan, dtype=np.float32)
    r = odmp.rollout(goal=goals, dt=DT, fields=("orientation", "angular_velocity"), out=(quat, omega))
    assert r.orientation is quat and r.angular_velocity is omega and r.angular_acceleration is None
    np.testing.assert_array_equal(quat, o_ref.orientation.astype(np.float32))
    np.testing.assert_array_equal(omega, o_ref.angular_velocity.astype(np.float32))
    # a bare array for one field; reusing it overwrites it
    r2 = odmp.rollout(goal=goals[::-1], dt=DT, fields="orientation", out=quat)
    assert r2.orientation is quat
    np.testing.assert_array_equal(quat, o_ref.orientation[::-1].astype(np.float32))
    # a single roll-out into a 2-D buffer, float64: identical to the returned default
    one = np.empty((N_STEPS, 3))
    assert odmp.rollout(dt=DT, fields=["angular_acceleration"], out=one).angular_acceleration is one
    np.testing.assert_array_equal(one, odmp.rollout(dt=DT).angular_acceleration)


def test_orientation_fields_with_per_member_weights(odmp):
    rng = np.random.default_rng(3)
    W = odmp.weights_ + rng.normal(0.0, 0.5, (2, 3, odmp.n_basis))
    ref = odmp.rollout(weights=W, dt=DT)
    r = odmp.rollout(weights=W, dt=DT, fields=("angular_velocity",), dtype=np.float32)
    assert r.angular_velocity.shape == (2, N_STEPS, 3)
    np.testing.assert_array_equal(r.angular_velocity, ref.angular_velocity.astype(np.float32))


@pytest.mark.parametrize(
    "make_out, match",
    [
        (lambda s: np.empty(s[:-1] + (3,)), r"out for 'orientation' has shape \(3, 501, 3\), the roll-out needs "
                                            r"\(3, 501, 4\)"),
        (lambda s: np.empty(s, dtype=np.int64), "dtype"),
        (lambda s: np.empty(s, dtype=np.float16), "dtype"),
        (lambda s: np.empty(s[:1] + s[2:] + s[1:2]).swapaxes(1, 2), "C-contiguous"),
        (lambda s: np.broadcast_to(np.empty(s[1:]), s), "C-contiguous|read-only"),
        (lambda s: [np.empty(s), np.empty(s)], "one array per requested field"),
        (lambda s: [list(s)], "numpy array"),
        (lambda s: np.ma.zeros(s), "plain numpy.ndarray"),
    ],
)
def test_orientation_bad_out_is_refused_before_integrating(odmp, monkeypatch, make_out, match):
    calls = []
    monkeypatch.setattr(orientation_module, "_integrate_chart", lambda *a: calls.append(a))
    with pytest.raises(ValidationError, match=match):
        odmp.rollout(goal=_goal_quaternions(odmp), dt=DT, fields=("orientation",), out=make_out((3, N_STEPS, 4)))
    assert calls == []


def test_orientation_out_refuses_another_dtype_overlap_and_read_only(odmp):
    goals = _goal_quaternions(odmp)
    with pytest.raises(ValidationError, match="computed in float32"):
        odmp.rollout(goal=goals, dt=DT, fields=("orientation",), dtype=np.float32, out=np.empty((3, N_STEPS, 4)))
    base = np.empty(3 * N_STEPS * 4)
    quat = base.reshape(3, N_STEPS, 4)
    omega = base[: 3 * N_STEPS * 3].reshape(3, N_STEPS, 3)  # the same memory, another shape
    with pytest.raises(ValidationError, match="out arrays for 'orientation' and 'angular_velocity' overlap"):
        odmp.rollout(goal=goals, dt=DT, fields=("orientation", "angular_velocity"), out=(quat, omega))
    ro = np.empty((3, N_STEPS, 3))
    ro.setflags(write=False)
    with pytest.raises(ValidationError, match="out for 'angular_velocity' is read-only"):
        odmp.rollout(goal=goals, dt=DT, fields=("angular_velocity",), out=ro)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fields": ("orientation", "position")},
         r"unknown name\(s\) \['position'\]; known: \('orientation', 'angular_velocity', 'angular_acceleration'\)"),
        ({"fields": ("quaternion",)}, "unknown"),
        ({"fields": ()}, "at least one"),
        ({"fields": ("orientation", "orientation")}, "twice"),
        ({"fields": 3}, "tuple of names"),
        ({"dtype": np.int32}, "dtype must be numpy.float64 or numpy.float32"),
        ({"dtype": "complex128"}, "dtype must be"),
    ],
)
def test_orientation_bad_fields_and_dtype_are_refused(odmp, kwargs, match):
    with pytest.raises(ValidationError, match=match):
        odmp.rollout(dt=DT, **kwargs)


def test_orientation_default_rollout_is_unchanged(odmp):
    # without the options every field is there, float64, as integrate_orientation gives it
    r = odmp.rollout(dt=DT)
    q, w, dw = orientation_module.integrate_orientation(
        N_STEPS, DT, odmp.start_, odmp.goal_, odmp.weights_, odmp.centres, odmp.widths, TAU, odmp.K, odmp.D, odmp.eps)
    np.testing.assert_array_equal(r.orientation, q)
    np.testing.assert_array_equal(r.angular_velocity, w)
    np.testing.assert_array_equal(r.angular_acceleration, dw)
    assert not r.is_batch and r.orientation.dtype == np.float64


# ----------------------------------------------------------------------------- PoseDMP


@pytest.fixture(scope="module")
def p_ref(pose):
    return pose.rollout(goal_position=_goal_positions(pose), goal_quaternion=_goal_quaternions(pose.orientation_dmp),
                        dt=DT)


def _pose_goals(pose):
    return {"goal_position": _goal_positions(pose), "goal_quaternion": _goal_quaternions(pose.orientation_dmp)}


@pytest.mark.parametrize("field", POSE_FIELDS)
def test_pose_fields_give_the_default_numbers(pose, p_ref, field):
    r = pose.rollout(**_pose_goals(pose), dt=DT, fields=(field,))
    assert all(getattr(r, f) is None for f in POSE_FIELDS if f != field)
    got = getattr(r, field)
    assert got.shape == getattr(p_ref, field).shape and got.dtype == np.float64 and got.flags.c_contiguous
    if field in ORIENTATION_FIELDS:
        np.testing.assert_array_equal(got, getattr(p_ref, field))
    else:  # a differently ordered GEMM: round-off relative to the motion's scale
        _close(got, getattr(p_ref, field), 8 * np.finfo(np.float64).eps)
    np.testing.assert_array_equal(r.t, p_ref.t)
    assert r.is_batch and len(r) == 3 and getattr(r[1], field).shape == got.shape[1:]


def test_pose_position_fields_skip_the_orientation_integration(pose, monkeypatch):
    calls = []
    real = orientation_module._integrate_chart
    monkeypatch.setattr(orientation_module, "_integrate_chart", lambda *a: calls.append(1) or real(*a))
    r = pose.rollout(dt=DT, fields=("position", "acceleration"))
    assert calls == [] and r.orientation is None and r.velocity is None
    pose.rollout(dt=DT, fields=("angular_velocity",))
    assert calls == [1]  # named, the orientation is integrated once (one member)


def test_pose_float32_is_the_float64_rollout_rounded(pose, p_ref):
    r = pose.rollout(**_pose_goals(pose), dt=DT, dtype=np.float32)
    for name in POSE_FIELDS:
        got = getattr(r, name)
        assert got.dtype == np.float32 and got.flags.c_contiguous
        if name in ORIENTATION_FIELDS:  # integrated in float64, cast once
            np.testing.assert_array_equal(got, getattr(p_ref, name).astype(np.float32))
        else:  # computed in float32 (the operator rounded): ~1e-7 relative
            _close(got, getattr(p_ref, name), 1e-6)
    assert float(np.abs(r.position - p_ref.position).max()) < 1e-6  # a micrometre on a metre-sized arc


def test_pose_out_is_written_in_place_and_returned(pose, p_ref):
    names = ("angular_acceleration", "position", "orientation")
    bufs = tuple(np.full(getattr(p_ref, n).shape, np.nan) for n in names)
    r = pose.rollout(**_pose_goals(pose), dt=DT, fields=names, out=bufs)
    for name, buf in zip(names, bufs):
        assert getattr(r, name) is buf
    np.testing.assert_array_equal(bufs[0], p_ref.angular_acceleration)
    np.testing.assert_array_equal(bufs[2], p_ref.orientation)
    _close(bufs[1], p_ref.position, 8 * np.finfo(np.float64).eps)
    # the returned arrays are the written ones: a second roll-out into them is what it returns
    again = pose.rollout(dt=DT, fields="orientation", out=np.empty((N_STEPS, 4), dtype=np.float32))
    np.testing.assert_array_equal(again.orientation, pose.rollout(dt=DT).orientation.astype(np.float32))


def test_pose_single_part_in_a_batch_is_copied_into_every_member(pose):
    goals = _goal_positions(pose)  # batched position, single orientation
    ref = pose.rollout(goal_position=goals, dt=DT)
    assert not ref.orientation.flags.writeable  # the default: a broadcast view, as before
    quat = np.full((3, N_STEPS, 4), np.nan)
    r = pose.rollout(goal_position=goals, dt=DT, fields=("orientation", "velocity"), out=(quat, np.empty((3, N_STEPS, 3))))
    assert r.orientation is quat and quat.flags.writeable
    np.testing.assert_array_equal(quat, ref.orientation)
    _close(r.velocity, ref.velocity, 8 * np.finfo(np.float64).eps)
    # and the other way round, allocated: a batched orientation, a single position
    qgoals = _goal_quaternions(pose.orientation_dmp)
    ref2 = pose.rollout(goal_quaternion=qgoals, dt=DT)
    r2 = pose.rollout(goal_quaternion=qgoals, dt=DT, fields=("position", "angular_velocity"))
    assert r2.position.shape == (3, N_STEPS, 3) and r2.position.flags.c_contiguous and r2.position.flags.writeable
    _close(r2.position, ref2.position, 8 * np.finfo(np.float64).eps)
    np.testing.assert_array_equal(r2.angular_velocity, ref2.angular_velocity)


def test_pose_refuses_out_overlapping_across_the_parts(pose):
    # each part alone would take its buffer: the pose checks them together
    base = np.empty(N_STEPS * 4)
    pos = base[: N_STEPS * 3].reshape(N_STEPS, 3)
    quat = base.reshape(N_STEPS, 4)
    with pytest.raises(ValidationError, match="out arrays for 'position' and 'orientation' overlap"):
        pose.rollout(dt=DT, fields=("position", "orientation"), out=(pos, quat))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fields": ("position", "orientation"), "out": (np.empty((N_STEPS, 3)), np.empty((N_STEPS, 3)))},
         r"out for 'orientation' has shape \(501, 3\), the roll-out needs \(501, 4\)"),
        ({"fields": ("position",), "out": np.empty((N_STEPS, 3), dtype=np.float32), "dtype": np.float64},
         "computed in float64"),
        ({"fields": ("position", "jerk")},
         r"unknown name\(s\) \['jerk'\]; known: \('position', 'velocity', 'acceleration', 'orientation', "
         r"'angular_velocity', 'angular_acceleration'\)"),
        ({"fields": ()}, "at least one"),
        ({"fields": ("orientation", "orientation")}, "twice"),
        ({"dtype": np.float16}, "dtype must be"),
        ({"fields": ("position",), "goal_position": np.zeros((2, 3)), "goal_quaternion": np.tile([1.0, 0, 0, 0], (3, 1))},
         r"batch sizes of the positions \(2\) and the quaternions \(3\) do not match"),
        ({"fields": ("orientation",), "goal_quaternion": [2.0, 0.0, 0.0, 0.0]}, "goal"),
    ],
)
def test_pose_refusals_come_before_either_part_is_rolled_out(pose, monkeypatch, kwargs, match):
    calls = []
    monkeypatch.setattr(orientation_module, "_integrate_chart", lambda *a: calls.append(a))
    monkeypatch.setattr(type(pose.position_dmp), "rollout", lambda *a, **k: calls.append(a))
    with pytest.raises(ValidationError, match=match):
        pose.rollout(dt=DT, **kwargs)
    assert calls == []


def test_pose_rollout_of_orientation_fields_only_is_a_usable_rollout(pose):
    qgoals = _goal_quaternions(pose.orientation_dmp, n=2)
    r = pose.rollout(goal_quaternion=qgoals, dt=DT, fields=("orientation",))
    assert r.position is None and r.is_batch and len(r) == 2 and r.n_steps == N_STEPS
    one = r[0]
    assert one.position is None and one.orientation.shape == (N_STEPS, 4) and not one.is_batch


@settings(max_examples=8, deadline=None)
@given(
    rv=st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3),
    shift=st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
)
def test_pose_float32_equals_float64_cast_for_random_goals(pose, rv, shift):
    qg = Q.multiply(Q.from_rotation_vector(np.array(rv)), pose.orientation_dmp.goal_)
    g = pose.position_dmp.goal_ + np.array(shift)
    ref = pose.rollout(goal_position=g, goal_quaternion=qg, dt=0.02)
    r = pose.rollout(goal_position=g, goal_quaternion=qg, dt=0.02, fields=("position", "orientation"), dtype=np.float32)
    np.testing.assert_array_equal(r.orientation, ref.orientation.astype(np.float32))
    _close(r.position, ref.position, 1e-6)
    # the float32 quaternions are unit to float32 round-off
    assert float(np.abs(np.linalg.norm(r.orientation.astype(np.float64), axis=-1) - 1.0).max()) < 1e-6


# ----------------------------------------------------------------------------- repr


def test_reprs_show_the_hyper_parameters_and_whether_fitted(pose):
    fresh = PoseDMP(n_basis=12, K=100.0, D=20.0, tau=2.0, ridge=0.5, method="forcing")
    assert repr(fresh) == ("PoseDMP(n_basis=12, K=100.0, D=20.0, tau=2.0, eps=4.60517, ridge=0.5, "
                           "method='forcing', fitted=False)")
    assert repr(OrientationDMP(n_basis=7, eps=3.0)) == (
        "OrientationDMP(n_basis=7, K=150.0, D=24.9, tau=None, eps=3, ridge=0.0, fitted=False)")
    assert repr(pose).startswith("PoseDMP(n_basis=20, K=150.0, D=24.9, tau=5.0,") and repr(pose).endswith("fitted=True)")
    assert repr(pose.orientation_dmp).endswith("fitted=True)")
