"""Probes of the DMP library API as a Python user calls it (src/dmpmanifold/dmp/).

Each test holds a behaviour a user relies on: bad input refused by name rather than a
traceback from deep inside, caches that stay bounded, and invariants of the roll-outs.
"""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.dmp import DMP, TDMP
from dmpmanifold.errors import ValidationError


# ----------------------------------------------------------------------------- forcing fit, few samples


def test_forcing_fit_of_two_samples_is_refused_by_name():
    # np.gradient(edge_order=2) needs 3 samples: DMP(...).fit(t, y, method="forcing") of a
    # 2-sample demo used to raise numpy's "Shape of array too small to calculate a numerical
    # gradient" ValueError
    t, y = [0.0, 1.0], [[0.0], [1.0]]
    with pytest.raises(ValidationError, match=r"positions has 2 samples: method='forcing'.*at least 3"):
        DMP(1, n_basis=1, method="forcing").fit(t, y)
    with pytest.raises(ValidationError, match=r"positions has 2 samples: method='forcing'.*at least 3"):
        DMP(1, n_basis=1).fit(t, y, [[0.0], [0.0]], method="forcing")  # acceleration still differenced
    with pytest.raises(ValidationError, match=r"typical_positions has 2 samples: method='forcing'.*at least 3"):
        TDMP(t, y, n_basis=1, method="forcing")
    # given both derivatives nothing is differenced: the fit works
    d = DMP(1, n_basis=1, method="forcing").fit(t, y, [[0.0], [0.0]], [[0.0], [0.0]])
    assert np.isfinite(d.weights_).all()
    # and 3 samples are enough, for the DMP and the TDMP
    t3, y3 = [0.0, 0.5, 1.0], [[0.0], [0.5], [1.0]]
    assert np.isfinite(DMP(1, n_basis=1, method="forcing").fit(t3, y3).weights_).all()
    r = TDMP(t3, y3, n_basis=1, method="forcing").rollout([0.0], [2.0], dt=0.01)
    assert r.position[0, 0] == 0.0 and abs(r.position[-1, 0] - 2.0) < 0.1


# ----------------------------------------------------------------------------- TDMP typical roll-out cache


def test_tdmp_memory_stays_bounded_when_every_plan_has_its_own_tau():
    # the core adapter calls tdmp.adapt(start, goal, dt, tau=tau) with the task's tau (the
    # strike's tau_s is a meta parameter in [0.5, 1.1] s): the typical roll-out cached per
    # (dt, tau, t_end) was kept forever, ~0.1 MB a plan at 2 ms over ~1 s (214 MB after 2000)
    import tracemalloc

    from dmpmanifold.dmp.demos import minimum_jerk_arc

    t, y = minimum_jerk_arc(duration=1.0, dt=0.002)
    td = TDMP(t, y, n_basis=15)
    goal = y[-1] + 0.01
    taus = 1.0 + 1e-4 * np.arange(120)  # as many samples each: the cached entries are of one size
    first = td.adapt(y[0], goal, dt=0.002, tau=float(taus[0]))[2].position.copy()
    tracemalloc.start()
    try:
        for tau in taus[1:20]:
            td.adapt(y[0], goal, dt=0.002, tau=float(tau))
        before = tracemalloc.get_traced_memory()[0]
        for tau in taus[20:]:
            td.adapt(y[0], goal, dt=0.002, tau=float(tau))
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    # 100 more taus: the old cache grew by 13 MB; bounded, by 0.11 MB (measured)
    assert grown < 2e6, f"{grown / 1e6:.3f} MB for 100 plans"
    # an evicted entry is rebuilt to the same numbers
    again = td.adapt(y[0], goal, dt=0.002, tau=float(taus[0]))[2].position
    np.testing.assert_array_equal(again, first)


# ----------------------------------------------------------------------------- assigned weights_, start_, goal_


@pytest.fixture(scope="module")
def arc_dmp():
    from dmpmanifold.dmp.demos import minimum_jerk_arc

    t, y = minimum_jerk_arc(duration=1.0, dt=0.01)
    return DMP(3, n_basis=10).fit(t, y)


def _copy(d: DMP) -> DMP:
    c = DMP(3, n_basis=10)
    c.weights_, c.start_, c.goal_, c.demo_duration_ = d.weights_.copy(), d.start_.copy(), d.goal_.copy(), 1.0
    return c


@pytest.mark.parametrize(("attr", "value", "message"), [
    # used to roll out 1 dimension's weights into all 3 (forcing) or fail inside numpy's broadcasting
    ("weights_", np.zeros((1, 10)), r"weights_ must have shape \(3, 10\), got \(1, 10\)"),
    ("weights_", np.zeros((10, 3)), r"weights_ must have last dimension 10, got shape \(10, 3\)"),
    # used to return a silently batched roll-out of a (n_dims, n_basis) attribute
    ("weights_", np.zeros((2, 3, 10)), r"weights_ must have 2 dimension\(s\), got shape \(2, 3, 10\)"),
    # used to roll out NaN (fields=) or say "the roll-out overflows: ... too large"
    ("weights_", np.full((3, 10), np.nan), r"weights_ contains 30 NaN or infinite value\(s\)"),
    ("start_", np.array([np.nan, 0.0, 0.0]), r"start_ contains 1 NaN or infinite value\(s\)"),
    ("goal_", np.zeros(2), r"goal_ must have last dimension 3, got shape \(2,\)"),
])
def test_an_assigned_learned_attribute_that_does_not_fit_is_refused_by_name(arc_dmp, attr, value, message):
    d = _copy(arc_dmp)
    setattr(d, attr, value)
    with pytest.raises(ValidationError, match=message):
        d.rollout()
    with pytest.raises(ValidationError, match=message):
        d.rollout(fields=("position",), dtype=np.float32)
    if attr == "weights_":
        with pytest.raises(ValidationError, match=message):
            d.forcing(0.5)
    # what is given explicitly does not need the attribute
    if attr == "weights_":
        np.testing.assert_array_equal(d.rollout(weights=arc_dmp.weights_).position, arc_dmp.rollout().position)
    else:
        given = {"start": arc_dmp.start_} if attr == "start_" else {"goal": arc_dmp.goal_}
        np.testing.assert_array_equal(d.rollout(**given).position, arc_dmp.rollout().position)


def test_assigned_learned_attributes_that_fit_give_the_fitted_numbers(arc_dmp):
    ref = arc_dmp.rollout()
    d = _copy(arc_dmp)
    np.testing.assert_array_equal(d.rollout().position, ref.position)
    # lists and float32 are taken as they were before (converted at each use)
    d.weights_, d.start_ = arc_dmp.weights_.tolist(), arc_dmp.start_.tolist()
    np.testing.assert_array_equal(d.rollout().position, ref.position)
    np.testing.assert_array_equal(d.forcing([0.5, 0.1]), arc_dmp.forcing([0.5, 0.1]))
    d.weights_ = arc_dmp.weights_.astype(np.float32)
    np.testing.assert_allclose(d.rollout().position, ref.position, atol=1e-6)
    # in-place edits of an assigned array count (a policy search perturbing the weights)
    d.weights_ = arc_dmp.weights_.copy()
    d.rollout()
    d.weights_ *= 2.0
    np.testing.assert_array_equal(d.rollout().position, arc_dmp.rollout(weights=2.0 * arc_dmp.weights_).position)
    # a valid array after a refused one is taken
    d.weights_ = np.full((3, 10), np.nan)
    with pytest.raises(ValidationError):
        d.rollout()
    d.weights_ = arc_dmp.weights_
    np.testing.assert_array_equal(d.rollout().position, ref.position)


def test_an_assigned_orientation_attribute_that_does_not_fit_is_refused_by_name():
    from dmpmanifold.dmp import OrientationDMP
    from dmpmanifold.dmp.quaternion import from_rotation_vector

    od = OrientationDMP(5, tau=1.0)
    q0, qg = from_rotation_vector([0.1, 0.2, 0.3]), from_rotation_vector([1.0, 0.0, 0.0])
    ref = od.rollout(q0, qg, dt=0.01)
    od.weights_ = np.zeros((5, 3))  # used to fail inside np.broadcast_to
    with pytest.raises(ValidationError, match=r"weights_ must have last dimension 5, got shape \(5, 3\)"):
        od.rollout(q0, qg, dt=0.01)
    od.weights_ = np.full((3, 5), np.nan)  # used to roll out NaN quaternions
    with pytest.raises(ValidationError, match=r"weights_ contains 15 NaN"):
        od.rollout(q0, qg, dt=0.01)
    od.weights_ = [[0.0] * 5] * 3  # a list: used to raise AttributeError, now taken
    np.testing.assert_array_equal(od.rollout(q0, qg, dt=0.01).orientation, ref.orientation)
    od.start_, od.goal_ = 1.1 * q0, qg  # not a unit quaternion
    with pytest.raises(ValidationError, match=r"start_ must be unit quaternions"):
        od.rollout(dt=0.01)
    od.start_ = -q0  # the same rotation: the motion of q0, with q[0] = the given start
    np.testing.assert_array_equal(od.rollout(dt=0.01).orientation, -ref.orientation)


# ----------------------------------------------------------------------------- orientation roll-out size


def test_an_orientation_rollout_too_large_for_memory_is_refused_before_it_starts():
    # OrientationDMP().rollout(t_end=4000.0) at dt = 1 ms holds the forcing term at 8e6 RK4
    # half steps x 30 basis functions (with its temporaries ~11 GB; t_end = 400 s already
    # took 1.1 GB and 13 s) where the position DMP refuses such a roll-out by name
    import time

    from dmpmanifold.dmp import OrientationDMP
    from dmpmanifold.dmp.quaternion import from_rotation_vector

    od = OrientationDMP(30, tau=5.0)
    q0, qg = from_rotation_vector([0.1, 0.2, 0.3]), from_rotation_vector([1.0, 0.0, 0.0])
    began = time.perf_counter()
    with pytest.raises(ValidationError, match=r"orientation forcing values, 8,000,001 RK4 half steps x 30 basis "
                                              r"functions \(MAX_OPERATOR_ENTRIES\)"):
        od.rollout(q0, qg, dt=0.001, t_end=4000.0)
    # a coarse output period does not hide the internal step (tau / 1000)
    with pytest.raises(ValidationError, match="MAX_OPERATOR_ENTRIES"):
        od.rollout(q0, qg, dt=0.5, tau=0.01, t_end=100.0)
    with pytest.raises(ValidationError, match=r"10 x 400 members x 30,001 samples \(MAX_ROLLOUT_VALUES\)"):
        od.rollout(np.tile(q0, (400, 1)), qg, dt=0.001, t_end=30.0)
    assert time.perf_counter() - began < 5.0  # refused up front
    # within the limits the roll-out is unchanged: 3 tau (the settling a user asks for)
    r = od.rollout(q0, qg, dt=0.01, t_end=15.0)
    assert r.orientation.shape == (1501, 4)
    np.testing.assert_allclose(np.linalg.norm(r.orientation, axis=1), 1.0, atol=1e-15)


def test_an_orientation_demo_too_large_for_memory_is_refused_before_the_fit():
    # OrientationDMP(30).fit of 2e6 samples took 24 s and 2.8 GB (1e7, within its sample
    # limit: ~14 GB); DMP.fit refuses a design matrix above MAX_OPERATOR_ENTRIES by name
    from dmpmanifold.dmp import OrientationDMP, PoseDMP
    from dmpmanifold.dmp.quaternion import from_rotation_vector

    n = 400_000  # 1.2e7 design entries with 30 basis functions
    t = np.linspace(0.0, n / 1000.0, n)
    q = from_rotation_vector(np.outer(np.linspace(0.0, 1.0, n), [0.3, 0.2, 0.1]))
    with pytest.raises(ValidationError, match=r"fit design entries, 400,000 samples x 30 basis functions"):
        OrientationDMP(30).fit(t, q)
    with pytest.raises(ValidationError, match=r"fit design entries, 400,000 samples x 30 basis functions"):
        PoseDMP(30).fit(t, np.zeros((n, 3)), q)  # its orientation part is fitted first
    assert OrientationDMP(3).fit(t, q).is_fitted  # 1.2e6 entries: within the limit


# ----------------------------------------------------------------------------- OnlineDMP.run size


def test_an_online_run_whose_record_is_too_large_is_refused_before_the_first_step():
    # OnlineDMP.run allocated its (3, n_steps + 1, n_dims) record whatever its size (a
    # 1000-dim DMP over 200,000 steps: 4.8 GB, then hours of steps), where DMP.rollout refuses
    # more than MAX_ROLLOUT_VALUES values by name
    from dmpmanifold.dmp import OnlineDMP

    d = DMP(1000, n_basis=2)
    online = OnlineDMP(d, np.zeros(1000), np.ones(1000))
    with pytest.raises(ValidationError, match=r"roll-out values, 3 x 1,000 trajectories x 200,001 samples "
                                              r"\(MAX_ROLLOUT_VALUES\)"):
        online.run(0.001, n_steps=200_000)
    with pytest.raises(ValidationError, match="MAX_ROLLOUT_VALUES"):
        online.run(0.001, until=200.0)
    assert online.state.t == 0.0  # no step taken
    r = online.run(0.001, n_steps=3)
    assert r.position.shape == (4, 1000)


# ----------------------------------------------------------------------------- invariants (hypothesis)

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_coord = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
_vec3 = st.tuples(_coord, _coord, _coord).map(np.array)


def _rotation(rv: np.ndarray) -> np.ndarray:
    from dmpmanifold.dmp.quaternion import from_rotation_vector, to_matrix

    return to_matrix(from_rotation_vector(rv))


@settings(max_examples=12, deadline=None)
@given(rv=_vec3, scale=st.floats(0.2, 5.0), shift=_vec3, method=st.sampled_from(["trajectory", "forcing"]))
def test_a_rotated_scaled_shifted_demo_gives_the_rotated_scaled_shifted_motion(arc_dmp, rv, scale, shift, method):
    # the fit is linear and translation invariant per dimension, so it commutes with any
    # similarity x -> c R x + b of the demo: weights c R W, motion c R x(t) + b
    from dmpmanifold.dmp.demos import minimum_jerk_arc

    t, y = minimum_jerk_arc(duration=1.0, dt=0.01)
    M = scale * _rotation(rv)
    base = DMP(3, n_basis=10, method=method).fit(t, y)
    moved = DMP(3, n_basis=10, method=method).fit(t, y @ M.T + shift)
    np.testing.assert_allclose(moved.weights_, M @ base.weights_, atol=1e-9 * scale)
    r0, r1 = base.rollout(dt=0.005, t_end=2.0), moved.rollout(dt=0.005, t_end=2.0)
    np.testing.assert_allclose(r1.position, r0.position @ M.T + shift, atol=1e-11 * (scale + np.abs(shift).max()))
    np.testing.assert_allclose(r1.velocity, r0.velocity @ M.T, atol=1e-10 * scale)


@settings(max_examples=10, deadline=None)
@given(start=_vec3, goal=_vec3, tau=st.floats(0.3, 3.0), dt=st.floats(0.002, 0.05))
def test_online_dmp_with_a_fixed_goal_is_the_exact_rollout_and_a_zero_coupling_changes_nothing(
        arc_dmp, start, goal, tau, dt):
    from dmpmanifold.dmp import OnlineDMP

    ref = arc_dmp.rollout(start, goal, dt=dt, tau=tau)
    free = OnlineDMP(arc_dmp, start, goal, tau=tau).run(dt, ref.n_steps - 1)
    scale = 1.0 + np.abs(start).max() + np.abs(goal).max()
    np.testing.assert_allclose(free.t, ref.t, rtol=0, atol=1e-12 * tau)
    for name in ("position", "velocity", "acceleration"):
        bound = 1e-11 * scale * max(1.0, 1.0 / tau**2)  # velocity ~ 1/tau, acceleration ~ 1/tau^2
        np.testing.assert_allclose(getattr(free, name), getattr(ref, name), rtol=0, atol=bound)
    zero = OnlineDMP(arc_dmp, start, goal, tau=tau, couplings=[lambda s: np.zeros(3)]).run(dt, ref.n_steps - 1)
    for name in ("position", "velocity", "acceleration"):
        np.testing.assert_array_equal(getattr(zero, name), getattr(free, name))


@settings(max_examples=12, deadline=None)
@given(n_batch=st.integers(1, 3), fields=st.permutations(["position", "velocity", "acceleration"]),
       n_fields=st.integers(1, 3), per_member=st.booleans(), data=st.data())
def test_fields_float32_and_out_give_the_full_rollouts_numbers(arc_dmp, n_batch, fields, n_fields, per_member, data):
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    starts, goals = rng.normal(size=(n_batch, 3)), rng.normal(size=(n_batch, 3))
    weights = arc_dmp.weights_ * rng.uniform(0.5, 2.0, size=(n_batch, 1, 1)) if per_member else None
    names = tuple(fields[:n_fields])
    full = arc_dmp.rollout(starts, goals, dt=0.01, weights=weights)
    part = arc_dmp.rollout(starts, goals, dt=0.01, weights=weights, fields=names)
    bufs = [np.empty((n_batch, full.n_steps, 3), dtype=np.float32) for _ in names]
    f32 = arc_dmp.rollout(starts, goals, dt=0.01, weights=weights, fields=names, out=bufs if len(bufs) > 1 else bufs[0])
    for name, buf in zip(names, bufs):
        ref = getattr(full, name)
        top = np.abs(ref).max()
        np.testing.assert_allclose(getattr(part, name), ref, rtol=0, atol=1e-13 * top)
        assert getattr(f32, name) is buf
        np.testing.assert_allclose(buf, ref, rtol=0, atol=1e-6 * top)
    for name in set(("position", "velocity", "acceleration")) - set(names):
        assert getattr(part, name) is None and getattr(f32, name) is None


@settings(max_examples=6, deadline=None)
@given(rv=_vec3, flip_start=st.booleans(), flip_goal=st.booleans())
def test_orientation_dmp_turns_with_the_world_and_ignores_the_sign_of_a_quaternion(rv, flip_start, flip_goal):
    # fitting a demo turned by a world rotation r (q -> r q) gives the turned motion; q and -q
    # are the same rotation: as start or goal they change only the sign of the output
    from dmpmanifold.dmp import OrientationDMP
    from dmpmanifold.dmp.quaternion import angular_distance, from_rotation_vector, multiply

    t = np.linspace(0.0, 1.0, 201)
    r = t / t[-1]
    m = r**3 * (10 - 15 * r + 6 * r**2)
    q = from_rotation_vector(np.outer(m, [0.9, -0.4, 0.5]) + np.outer(np.sin(np.pi * r) ** 3, [0.0, 0.3, 0.0]))
    turn = from_rotation_vector(rv)
    base = OrientationDMP(10).fit(t, q)
    moved = OrientationDMP(10).fit(t, multiply(turn, q))
    a, b = base.rollout(dt=0.005), moved.rollout(dt=0.005)
    assert angular_distance(b.orientation, multiply(turn, a.orientation)).max() < 1e-9
    R = _rotation(rv)
    np.testing.assert_allclose(b.angular_velocity, a.angular_velocity @ R.T, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(b.orientation, axis=1), 1.0, atol=1e-15)
    s0, g = (-1.0 if flip_start else 1.0) * base.start_, (-1.0 if flip_goal else 1.0) * base.goal_
    c = base.rollout(s0, g, dt=0.005)
    np.testing.assert_array_equal(c.orientation, (-1.0 if flip_start else 1.0) * a.orientation)
    np.testing.assert_array_equal(c.angular_velocity, a.angular_velocity)
