"""Behaviour of the tight DMP: landmark transforms, the refit identity W' = S W, shape keeping,
batching and the fast path."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dmpmanifold import TDMP, ModelFileError, ValidationError
from dmpmanifold.dmp.demos import minimum_jerk_arc
from dmpmanifold.dmp.tdmp import per_axis_transforms, similarity_transforms

MM = 1e-3  # m
REPRO_RMS = 0.02 * MM  # the DMP requirement on the typical trajectory


def rms(err: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(err**2, axis=-1))))


@pytest.fixture(scope="module")
def demo():
    return minimum_jerk_arc()


@pytest.fixture(scope="module")
def tdmp(demo):
    return TDMP(*demo)


@pytest.fixture(scope="module")
def tdmp_forcing(demo):
    return TDMP(*demo, method="forcing")


@pytest.fixture(scope="module")
def tdmp_axis(demo):
    return TDMP(*demo, transform="per_axis")


coord = st.floats(-1.5, 1.5, allow_nan=False, allow_infinity=False)
points = arrays(np.float64, (3,), elements=coord)


def _far_apart(start, goal):
    return np.linalg.norm(goal - start) > 0.05


# ----------------------------------------------------------------------------- transforms


@settings(max_examples=60, deadline=None)
@given(a=points, b=points)
def test_similarity_maps_displacement_with_a_scaled_rotation(a, b):
    assume(np.linalg.norm(a) > 1e-3)
    S = similarity_transforms(a, b[None])[0]
    np.testing.assert_allclose(S @ a, b, atol=1e-13)
    scale = np.linalg.norm(b) / np.linalg.norm(a)
    if scale > 1e-6:
        R = S / scale
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-13)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


def test_similarity_is_minimal_rotation():
    a = np.array([1.0, 0.0, 0.0])
    b = np.array([0.0, 2.0, 0.0])
    S = similarity_transforms(a, b[None])[0]
    # a quarter turn about z (the common normal), scaled by 2; z itself is untouched
    np.testing.assert_allclose(S, 2.0 * np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]), atol=1e-15)


@pytest.mark.parametrize("eps", [0.0, 1e-14, 1e-9])
def test_similarity_parallel_and_antiparallel_are_robust(eps):
    a = np.array([0.3, -0.4, 1.2])
    for b in (2.0 * a + eps, -0.5 * a + eps):
        S = similarity_transforms(a, b[None])[0]
        R = S / (np.linalg.norm(b) / np.linalg.norm(a))
        assert np.all(np.isfinite(S))
        np.testing.assert_allclose(S @ a, b, atol=1e-12)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(similarity_transforms(a, (3.0 * a)[None])[0], 3.0 * np.eye(3), atol=1e-15)


def test_similarity_low_dimensions_and_zero_displacement():
    # 2-D: a plane rotation; 1-D: signed ratio (a mirror when the goal flips side)
    S2 = similarity_transforms(np.array([1.0, 0.0]), np.array([[0.0, 1.0], [-1.0, 0.0]]))
    np.testing.assert_allclose(S2[0], [[0, -1], [1, 0]], atol=1e-15)
    np.testing.assert_allclose(S2[1], -np.eye(2), atol=1e-15)
    np.testing.assert_allclose(similarity_transforms(np.array([2.0]), np.array([[-1.0]])), [[[-0.5]]])
    # goal == start collapses the motion onto the start
    np.testing.assert_array_equal(similarity_transforms(np.ones(3), np.zeros((1, 3)))[0], np.zeros((3, 3)))


def test_per_axis_scaling_and_its_guard():
    a = np.array([0.3, 0.4, 0.0])
    S = per_axis_transforms(a, np.array([[0.6, -0.4, 0.0]]))[0]
    np.testing.assert_allclose(S, np.diag([2.0, -1.0, 1.0]))  # flat axis keeps scale 1
    with pytest.raises(ValidationError, match="goal"):
        per_axis_transforms(a, np.array([[0.6, -0.4, 0.1]]))


def test_transform_matrices_shapes(tdmp, demo):
    _, y = demo
    S = tdmp.transform_matrices(y[0], y[-1])
    np.testing.assert_allclose(S, np.eye(3), atol=1e-15)  # typical landmarks: identity
    starts = np.zeros((4, 3))
    goals = np.eye(4, 3) + 0.1
    assert tdmp.transform_matrices(starts, goals).shape == (4, 3, 3)
    assert tdmp.transform_matrices(np.zeros(3), goals).shape == (4, 3, 3)


# ----------------------------------------------------------------------------- refit identity


@settings(max_examples=30, deadline=None)
@given(start=points, goal=points)
def test_refit_equals_transformed_weights(tdmp, tdmp_forcing, start, goal):
    assume(_far_apart(start, goal))
    for model in (tdmp, tdmp_forcing):
        S = model.transform_matrices(start, goal)
        W = model.fit_weights(start, goal)
        SW = S @ model.typical_weights
        # measured ~1e-11 (trajectory fit: its pseudo-inverse has condition ~2e5), ~1e-14 (forcing)
        assert np.abs(W - SW).max() <= 1e-10 * np.abs(SW).max()


def test_refit_identity_per_axis(tdmp_axis, demo):
    _, y = demo
    start, goal = np.array([0.1, 0.2, 0.3]), np.array([0.9, -0.5, 0.4])
    S = tdmp_axis.transform_matrices(start, goal)
    np.testing.assert_allclose(np.diag(S), (goal - start) / (y[-1] - y[0]))
    W = tdmp_axis.fit_weights(start, goal)
    np.testing.assert_allclose(W, S @ tdmp_axis.typical_weights, rtol=0, atol=1e-10 * np.abs(W).max())


def test_refit_really_regresses(tdmp, demo):
    # The refit must equal a fresh DMP fit on the transformed trajectory.
    from dmpmanifold import DMP

    t, _ = demo
    start, goal = np.array([0.2, 0.5, 0.1]), np.array([1.0, 0.1, 0.6])
    Yp = tdmp.transformed_trajectory(start, goal)
    fresh = DMP(3).fit(t, Yp).weights_
    np.testing.assert_allclose(tdmp.fit_weights(start, goal), fresh, atol=1e-9 * np.abs(fresh).max())


# ----------------------------------------------------------------------------- motion


@pytest.mark.parametrize("which", ["tdmp", "tdmp_forcing", "tdmp_axis"])
def test_rollout_keeps_the_typical_shape(request, which, demo):
    # rollout - transformed typical = S (typical rollout - typical), so its RMS is at most
    # |S| times the typical reproduction error (<= 0.02 mm): bound = scale * 0.02 mm.
    model = request.getfixturevalue(which)
    _, y = demo
    start, goal = np.array([0.3, 0.1, 0.2]), np.array([0.9, -0.3, 0.5])
    r = model.rollout(start, goal, dt=0.001)
    S = model.transform_matrices(start, goal)
    bound = np.linalg.norm(S, 2) * REPRO_RMS
    assert rms(r.position - model.transformed_trajectory(start, goal)) <= bound
    np.testing.assert_allclose(r.position[0], start, atol=1e-12)
    # unlike a plain DMP at a new goal, the TDMP arrives: |x(tau) - g| <= |S| * 0.05 mm
    assert np.linalg.norm(r.position[-1] - goal) <= np.linalg.norm(S, 2) * 0.05 * MM


@settings(max_examples=15, deadline=None)
@given(n_batch=st.integers(1, 4), data=st.data())
def test_batch_equals_loop(tdmp, n_batch, data):
    starts = data.draw(arrays(np.float64, (n_batch, 3), elements=coord))
    goals = data.draw(arrays(np.float64, (n_batch, 3), elements=coord))
    assume(all(_far_apart(s, g) for s, g in zip(starts, goals)))
    S = tdmp.transform_matrices(starts, goals)
    W = tdmp.fit_weights(starts, goals)
    r = tdmp.rollout(starts, goals, dt=0.002)
    assert S.shape == (n_batch, 3, 3) and W.shape == (n_batch, 3, 30) and r.position.shape == (n_batch, 2501, 3)
    for i in range(n_batch):
        np.testing.assert_allclose(S[i], tdmp.transform_matrices(starts[i], goals[i]), atol=1e-15)
        # weights: BLAS blocks a batch differently, and the position regression's condition
        # number (~2e5) turns that round-off into ~1e-11 relative; the motion is insensitive
        w_one = tdmp.fit_weights(starts[i], goals[i])
        np.testing.assert_allclose(W[i], w_one, rtol=0, atol=1e-10 * np.abs(w_one).max())
        one = tdmp.rollout(starts[i], goals[i], dt=0.002)
        for name in ("position", "velocity", "acceleration"):
            ref = getattr(one, name)
            np.testing.assert_allclose(getattr(r, name)[i], ref, rtol=0, atol=1e-10 * max(np.abs(ref).max(), 1e-3))


def test_fast_path_equals_refit_rollout(tdmp, tdmp_forcing):
    rng = np.random.default_rng(3)
    starts = rng.uniform(-0.5, 0.5, (6, 3))
    goals = starts + rng.uniform(-1.0, 1.0, (6, 3))
    for model in (tdmp, tdmp_forcing):
        slow = model.rollout(starts, goals)
        fast = model.rollout_fast(starts, goals)
        for name in ("position", "velocity", "acceleration"):
            a, b = getattr(slow, name), getattr(fast, name)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(a).max())
    typ = tdmp.typical_rollout()
    assert typ is tdmp.typical_rollout()  # cached
    single = tdmp.rollout_fast(starts[0], goals[0])
    assert single.position.shape == (5001, 3)


@pytest.mark.parametrize("which", ["tdmp", "tdmp_forcing", "tdmp_axis"])
def test_adapt_gives_the_transform_weights_and_motion_of_one_pair(request, which):
    # one S for all three: the same arrays as the three separate calls, bit for bit
    model = request.getfixturevalue(which)
    rng = np.random.default_rng(7)
    for _ in range(5):
        start = rng.uniform(-0.5, 0.5, 3)
        goal = start + rng.uniform(-1.0, 1.0, 3)
        S, weights, motion = model.adapt(start, goal, dt=0.002, tau=0.8 * model.tau)
        np.testing.assert_array_equal(S, model.transform_matrices(start, goal))
        np.testing.assert_array_equal(weights, model.transform_matrices(start, goal) @ model.typical_weights)
        alone = model.rollout_fast(start, goal, dt=0.002, tau=0.8 * model.tau)
        for name in ("t", "position", "velocity", "acceleration"):
            np.testing.assert_array_equal(getattr(motion, name), getattr(alone, name))
        np.testing.assert_allclose(weights, model.fit_weights(start, goal), rtol=0, atol=1e-9 * np.abs(weights).max())
    with pytest.raises(ValidationError, match="one start and one goal"):
        model.adapt(np.zeros((2, 3)), np.ones((2, 3)))
    with pytest.raises(ValidationError, match="goal"):
        model.adapt(np.zeros(3), np.full(3, np.nan))


def test_typical_landmarks_reproduce_the_typical_trajectory(tdmp, demo):
    _, y = demo
    r = tdmp.rollout(y[0], y[-1])
    assert rms(r.position - y) <= REPRO_RMS
    np.testing.assert_allclose(r.position, tdmp.typical_rollout().position, atol=1e-12)


def test_tau_scales_time(demo):
    t, y = demo
    slow = TDMP(t, y, tau=10.0)
    fast = TDMP(t, y)
    start, goal = np.zeros(3), np.array([0.5, 0.5, 0.0])
    np.testing.assert_allclose(slow.rollout(start, goal).position[::2], fast.rollout(start, goal).position, atol=1e-10)


# ----------------------------------------------------------------------------- validation


def test_bad_input_is_refused(demo, tdmp):
    t, y = demo
    with pytest.raises(ValidationError, match="transform"):
        TDMP(t, y, transform="affine")
    with pytest.raises(ValidationError, match="typical_positions"):
        TDMP(t, np.vstack([y[:-1], y[:1]]))  # ends where it starts
    with pytest.raises(ValidationError, match="typical_positions"):
        TDMP(t[:10], y[:10])  # fewer samples than basis functions
    bad = y.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValidationError, match="typical_positions"):
        TDMP(t, bad)
    with pytest.raises(ValidationError, match="times"):
        TDMP(t[::-1], y)
    with pytest.raises(ValidationError, match="K"):
        TDMP(t, y, K=-1.0)
    with pytest.raises(ValidationError, match="goal"):
        tdmp.rollout(np.zeros(3), [1.0, np.inf, 0.0])
    with pytest.raises(ValidationError, match="start"):
        tdmp.rollout(np.zeros(2), np.ones(3))
    with pytest.raises(ValidationError, match="start"):
        tdmp.rollout(np.zeros((2, 3)), np.ones((3, 3)))
    with pytest.raises(ValidationError, match="dt"):
        tdmp.rollout(np.zeros(3), np.ones(3), dt=0.0)
    flat = y.copy()
    flat[:, 2] = 0.3  # the typical trajectory stays in a plane
    planar = TDMP(t, flat, transform="per_axis")
    with pytest.raises(ValidationError, match="goal"):
        planar.rollout(np.zeros(3), np.array([0.5, 0.5, 0.1]))


def test_save_load_round_trip(tmp_path, tdmp):
    path = tdmp.save(tmp_path / "tdmp")
    back = TDMP.load(path)
    start, goal = np.array([0.2, 0.2, 0.2]), np.array([0.7, 0.0, 0.9])
    np.testing.assert_array_equal(back.fit_weights(start, goal), tdmp.fit_weights(start, goal))
    assert back.transform == tdmp.transform
    record = json.loads((path / "model.json").read_text())
    record["meta"]["transform"] = "per_axis"
    (path / "model.json").write_text(json.dumps(record))
    with pytest.raises(ModelFileError):
        TDMP.load(path)


def test_rollout_fast_fields_dtype_out_give_the_default_numbers():
    from dmpmanifold.dmp import TDMP, minimum_jerk_arc

    t, y = minimum_jerk_arc(duration=2.0, dt=0.002)
    tdmp = TDMP(t, y, n_basis=20)
    rng = np.random.default_rng(3)
    starts = y[0] + rng.uniform(-0.1, 0.1, (5, 3))
    goals = y[-1] + rng.uniform(-0.3, 0.3, (5, 3))
    ref = tdmp.rollout_fast(starts, goals)
    r = tdmp.rollout_fast(starts, goals, fields=("acceleration", "position"))
    assert r.velocity is None and r.position.flags.c_contiguous
    for name in ("position", "acceleration"):
        got, want = getattr(r, name), getattr(ref, name)
        assert got.shape == want.shape
        assert np.abs(got - want).max() <= 8 * np.finfo(float).eps * np.abs(want).max()
    buf = np.empty(ref.velocity.shape, np.float32)
    r32 = tdmp.rollout_fast(starts, goals, fields=("velocity",), out=buf)
    assert r32.velocity is buf
    assert np.abs(buf - ref.velocity).max() <= 1e-6 * np.abs(ref.velocity).max()
    one = tdmp.rollout_fast(starts[0], goals[0], fields=("position",))
    assert one.position.shape == ref.position.shape[1:]
    assert np.abs(one.position - ref.position[0]).max() <= 8 * np.finfo(float).eps * np.abs(ref.position).max()
    with pytest.raises(ValidationError, match="shape"):
        tdmp.rollout_fast(starts, goals, fields=("position",), out=np.empty((5, 3, 3)))


# ------------------------------------------------------------- input-validation fixes


def test_nearly_closed_typical_trajectory_is_refused():
    # goal - start = [-2.4e-16, 0] of a 2 m circle: the transform would scale it by ~1e15
    t = np.linspace(0, 1, 201)
    circle = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t) - 1]
    for transform in ("similarity", "per_axis"):
        with pytest.raises(ValidationError, match=r"typical_positions must end away from where it starts.*"
                                                  r"1e-09 x the path's extent \(2 m\).*start-to-goal vector"):
            TDMP(t, circle, transform, n_basis=5)
    with pytest.raises(ValidationError, match="must end away from where it starts"):
        TDMP(t, np.ones((201, 2)), n_basis=5)  # constant
    # open by a little more than the tolerance: accepted, as before
    opened = circle.copy()
    opened[-1, 0] += 1e-8
    assert TDMP(t, opened, n_basis=5).rollout_fast([0, 0], [0.1, 0]).position.shape == (1001, 2)


@pytest.mark.parametrize("bad", [{"dt": None}, {"dt": 1j}, {"dt": "0.001"}, {"tau": "abc"}, {"tau": "1"},
                                 {"tau": True}, {"tau": np.bool_(True)}, {"dt": -0.001}])
def test_fast_paths_refuse_bad_dt_and_tau_warm_or_cold(demo, bad):
    t, y = demo
    tdmp = TDMP(t, y, n_basis=10)
    name = next(iter(bad))
    start, goal = np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.1, 0.9])
    for warm in (False, True):
        if warm:  # the cached entry of the default dt, tau (and tau=1, dt=0.001)
            tdmp.typical_rollout()
            tdmp.typical_rollout(0.001, 1.0)
        for call in (lambda: tdmp.rollout_fast(start, goal, **bad), lambda: tdmp.adapt(start, goal, **bad),
                     lambda: tdmp.typical_rollout(**bad)):
            with pytest.raises(ValidationError, match=rf"{name} must be"):
                call()
    with pytest.raises(ValidationError, match="t_end must be"):
        tdmp.rollout_fast(start, goal, t_end="5")
    # numpy floats and ints are still real numbers, and find the float's cache entry
    assert tdmp.typical_rollout(np.float64(0.001), 1) is tdmp.typical_rollout(0.001, 1.0)


def test_absolute_or_float32_times_give_the_same_tdmp(demo, tmp_path):
    t, y = demo
    ref = TDMP(t, y, n_basis=10)
    for times in (1.7e9 + t, t.astype(np.float32)):
        tdmp = TDMP(times, y, n_basis=10)
        np.testing.assert_array_equal(tdmp.typical_weights, ref.typical_weights)
        np.testing.assert_array_equal(tdmp.times, ref.times)  # the uniform grid they stand for
        r = tdmp.rollout_fast([0.1, 0.2, 0.3], [0.5, 0.1, 0.9])
        np.testing.assert_array_equal(r.position, ref.rollout_fast([0.1, 0.2, 0.3], [0.5, 0.1, 0.9]).position)
        tdmp.save(tmp_path / "m")  # and the saved copy loads
        np.testing.assert_array_equal(TDMP.load(tmp_path / "m").typical_weights, ref.typical_weights)


def test_absolute_or_float32_times_give_the_same_forcing_tdmp(demo, tdmp_forcing, tmp_path):
    # the forcing fit and its refits differentiate the times: absolute timestamps (spacing
    # 2.4e-7 s at 1.7e9 s) and float32 ones stand for the grid they round from, as they do
    # for the trajectory fit; before, their rounding put the weights 3e-8 (of the largest) off
    t, y = demo
    ref = tdmp_forcing
    start, goal = [0.1, 0.2, 0.3], [0.5, 0.1, 0.9]
    scale = np.abs(ref.typical_weights).max()
    for times in (1.7e9 + t, 1.7e9 + 0.123456789 + t, t.astype(np.float32)):
        model = TDMP(times, y, method="forcing")
        np.testing.assert_allclose(model.times, ref.times, rtol=0, atol=1e-15 * t[-1])
        np.testing.assert_allclose(model.typical_weights, ref.typical_weights, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(model.fit_weights(start, goal), ref.fit_weights(start, goal), rtol=0, atol=1e-12 * scale)
        # the refit differentiates the grid the fit used: the identity transform is a no-op
        np.testing.assert_allclose(model.fit_weights(y[0], y[-1]), model.typical_weights, rtol=0, atol=1e-12 * scale)
        model.save(tmp_path / "m")
        np.testing.assert_array_equal(TDMP.load(tmp_path / "m").typical_weights, model.typical_weights)


def test_forcing_tdmp_warns_once_of_times_too_coarse_for_its_fit(demo, tdmp_forcing):
    # float32 times at 1000 s: no grid to snap to, so the fit and every refit carry their
    # rounding (6 % of a step); the construction warns once, the refits add nothing
    from dmpmanifold.errors import TimePrecisionWarning

    t, y = demo
    with pytest.warns(TimePrecisionWarning, match=r"^times \(float32, 1000 s to 1005 s\) are stored only") as record:
        model = TDMP((1000.0 + t).astype(np.float32), y, method="forcing")
    # at the line that built the TDMP (it named the fit's line inside tdmp.py)
    assert len(record) == 1 and record[0].filename == __file__
    scale = np.abs(tdmp_forcing.typical_weights).max()
    assert np.abs(model.typical_weights - tdmp_forcing.typical_weights).max() > 5e-4 * scale


def test_rollout_fast_refuses_a_masked_out(tdmp):
    with pytest.raises(ValidationError, match=r"out for 'position' must be a plain numpy.ndarray.*MaskedArray"):
        tdmp.rollout_fast([0.1, 0.2, 0.3], [0.5, 0.1, 0.9], fields=("position",), out=np.ma.zeros((5001, 3)))
