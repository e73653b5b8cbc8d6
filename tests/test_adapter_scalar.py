"""The scalar path of Adapter.plan against the vectorised one (plan_many), its reference.

plan() plans a plain target on Python floats and leaves everything else (arrays, refine,
refusals, a check within round-off of its bound) to plan_many. These tests hold the two to
the same plans (to round-off) and the same refusals (type and message), for every flight
model, a map without the kernel's scalar prediction, and a typical throw that leaves the
x-z plane; and the scalar building blocks to their vectorised counterparts.
"""

import math

import numpy as np
import pytest

from dmpmanifold.core.support import TrainingSupport
from dmpmanifold.dmp.tdmp import _similarity_one_3d_floats, similarity_transforms
from dmpmanifold.errors import OutOfManifoldError, ValidationError
from dmpmanifold.estimators.kernel import KernelEstimator
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.flight import FLIGHT_MODELS, land, land_one, release_velocity
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.tasks.throw.throw import ThrowConfig, ThrowingTask, default_task, endpoint_position

FIELDS = ("R_m", "beta_rad", "h_m", "weights", "release_time_s", "release_position_m", "release_velocity_mps",
          "predicted_r_m", "predicted_alpha_rad", "predicted_landing_m")


@pytest.fixture(scope="module")
def data():
    train, meta = simulate_dataset("factorial", "ballistic", q=5)
    test, _ = simulate_dataset("uniform", "ballistic", n=150, seed=11)
    return train, meta, test


@pytest.fixture(scope="module")
def model(data):
    train, meta, _ = data
    return TaskMetaMap("kernel").fit(train, info={"data_metadata": meta})


def _targets(test):
    return test.r_m.to_numpy(), np.deg2rad(test.alpha_deg.to_numpy()), test.h_m.to_numpy()


class Spy:
    """Counts the plans that fell back to plan_many."""

    def __init__(self, adapter):
        self.adapter, self.calls = adapter, 0
        self._orig = adapter._plan_batched

    def __call__(self, *args, **kwargs):
        self.calls += 1
        return self._orig(*args, **kwargs)


def _assert_same_plan(p, ref, rtol=1e-12, atol=1e-12):
    for name in FIELDS:
        np.testing.assert_allclose(getattr(p, name), getattr(ref, name), rtol=rtol, atol=atol, err_msg=name)
    for name in ("position", "velocity", "acceleration"):
        np.testing.assert_allclose(getattr(p.trajectory, name), getattr(ref.trajectory, name), rtol=rtol, atol=atol,
                                   err_msg=name)
    np.testing.assert_array_equal(p.trajectory.t, ref.trajectory.t)
    assert p.trajectory.position.shape == ref.trajectory.position.shape
    assert p.target == ref.target and p.flight == ref.flight
    assert (p.extrapolated, p.reasons, p.refine_iterations) == (ref.extrapolated, ref.reasons, ref.refine_iterations)


def _accepted(adapter, r, a, h):
    batch = adapter.plan_many(r, a, h, on_refusal="flag")
    ok = ~batch.refused
    return r[ok], a[ok], None if h is None else h[ok], batch, ok


@pytest.mark.parametrize("flight", FLIGHT_MODELS)
def test_scalar_plans_equal_plan_many_for_every_flight(flight, monkeypatch):
    train, meta = simulate_dataset("factorial", flight, q=5)
    test, _ = simulate_dataset("uniform", flight, n=80, seed=11)
    adapter = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}), flight=flight)
    r, a, h, batch, ok = _accepted(adapter, *_targets(test))
    assert len(r) > 20
    spy = Spy(adapter)
    monkeypatch.setattr(adapter, "_plan_batched", spy)
    idx = np.flatnonzero(ok)
    for k in range(len(r)):
        p = adapter.plan(float(r[k]), float(a[k]), float(h[k]))
        _assert_same_plan(p, spy._orig(float(r[k]), float(a[k]), float(h[k])))
        # and the batch of all targets, member by member
        i = idx[k]
        assert p.R_m == pytest.approx(batch.R_m[i], rel=1e-13)
        np.testing.assert_allclose(p.weights, batch.weights[i], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(p.predicted_landing_m, batch.predicted_landing_m[i], rtol=1e-12, atol=1e-12)
    # every accepted target well inside its bounds took the scalar path
    assert spy.calls == 0


def test_training_targets_on_the_edge_decide_like_plan_many(model, monkeypatch):
    """The training targets include refused ones (the map's endpoint just outside the box, a
    landing beyond the tolerance): each is accepted or refused exactly as plan_many decides."""
    adapter = Adapter(model)
    X = adapter.support.inputs
    r, a, h = X[:, 0], np.deg2rad(X[:, 1]), X[:, 2]
    batch = adapter.plan_many(r, a, h, on_refusal="flag")
    assert batch.refused.any() and not batch.refused.all()
    spy = Spy(adapter)
    monkeypatch.setattr(adapter, "_plan_batched", spy)
    for i in range(len(r)):
        args = (float(r[i]), float(a[i]), float(h[i]))
        calls = spy.calls
        if batch.refused[i]:
            # the scalar path does not word refusals: plan_many does, so they are its own
            with pytest.raises(ValueError):
                adapter.plan(*args)
            assert spy.calls == calls + 1
        else:
            p = adapter.plan(*args)
            assert spy.calls == calls  # accepted on the scalar path
            _assert_same_plan(p, spy._orig(*args))


def test_a_target_at_a_bound_goes_to_plan_many(model, monkeypatch):
    """A check passed by less than the scalar path's margin is left to plan_many."""
    adapter = Adapter(model)
    r, a, h, _, _ = _accepted(adapter, *_targets(simulate_dataset("uniform", "ballistic", n=40, seed=3)[0]))
    args = (float(r[0]), float(a[0]), float(h[0]))
    spy = Spy(adapter)
    monkeypatch.setattr(adapter, "_plan_batched", spy)
    p = adapter.plan(*args)
    assert spy.calls == 0
    # a box whose upper R bound sits at this plan's R: within the margin, so plan_many decides
    # (and accepts: the box test's own round-off widening of 1e-9)
    bounds = list(adapter._box_bounds)
    bounds[1] = p.R_m + 5e-13
    monkeypatch.setattr(adapter, "_box_bounds", tuple(bounds))
    _assert_same_plan(adapter.plan(*args), p)
    assert spy.calls == 1


@pytest.mark.parametrize("args, kwargs", [
    ((np.nan, 0.1, 0.9), {}), ((0.9, np.inf, 0.9), {}), ((0.9, 0.1, np.nan), {}), ((0.9, 1e301, 0.9), {}),
    ((-0.9, 0.1, 0.9), {}), ((0.0, 0.1, 0.9), {}), ((0.9, 0.1), {}), (("0.9", 0.1, 0.9), {}), ((True, 0.1, 0.9), {}),
    ((0.9 + 0j, 0.1, 0.9), {}), ((0.9, 0.1, [0.9, 1.0]), {}), (([1.0, 1.1], 0.1, 0.9), {}), ((None, 0.1, 0.9), {}),
    ((3.0, 0.0, 0.9), {}), ((0.9, np.deg2rad(85), 0.9), {}), ((0.9, 0.0, 2.5), {}), ((1e300, 0.0, 0.9), {}),
    ((1.0, 0.1, 0.9), {"refine": -1}), ((1.0, 0.1, 0.9), {"refine": 1.5}), ((1.0, 0.1, 0.9), {"refine": 99}),
])
def test_refusals_are_those_of_plan_many(model, args, kwargs, monkeypatch):
    adapter = Adapter(model)
    spy = Spy(adapter)
    monkeypatch.setattr(adapter, "_plan_batched", spy)
    with pytest.raises(ValueError):  # ValidationError and OutOfManifoldError both are
        adapter.plan(*args, **kwargs)
    # the scalar path let it through to plan_many, which words the refusal
    assert spy.calls == 1


def test_numbers_of_other_types_plan_the_same(model, data):
    adapter = Adapter(model)
    r, a, h, _, _ = _accepted(adapter, *_targets(data[2]))
    ref = adapter._plan_batched(float(r[0]), float(a[0]), float(h[0]))
    spy = Spy(adapter)
    adapter._plan_batched = spy
    try:
        for conv in (np.float64, np.float32, lambda v: np.array([v]), lambda v: [v], lambda v: np.array(v)):
            args = tuple(conv(v) for v in (r[0], a[0], h[0]))
            calls = spy.calls
            p = adapter.plan(*args)
            # np.float64 is a float and takes the scalar path; the others go to plan_many
            assert spy.calls == calls + (conv is not np.float64)
            _assert_same_plan(p, spy._orig(*args))
            if conv is np.float64:
                _assert_same_plan(p, ref)
    finally:
        del adapter._plan_batched
    # whole numbers (ints) are plain numbers too
    spy = Spy(adapter)
    adapter._plan_batched = spy
    try:
        p = adapter.plan(1, 0, 0.9)
    finally:
        del adapter._plan_batched
    assert spy.calls == 0
    _assert_same_plan(p, adapter._plan_batched(1.0, 0.0, 0.9))


def test_extrapolation_takes_plan_many(model, monkeypatch):
    adapter = Adapter(model)
    spy = Spy(adapter)
    monkeypatch.setattr(adapter, "_plan_batched", spy)
    far = adapter.plan(1.9, 0.0, 0.9, allow_extrapolation=True, check_arm=False)
    assert spy.calls == 1 and far.extrapolated and far.reasons


@pytest.mark.parametrize("flight", FLIGHT_MODELS)
def test_refined_scalar_plans_equal_plan_many_for_every_flight(flight, monkeypatch):
    """refine's Newton steps on floats (the 2 x 2 step by Cramer's rule, not LAPACK) converge
    to plan_many's endpoint; a target whose batched refinement fails fails the same way."""
    train, meta = simulate_dataset("factorial", flight, q=5)
    test, _ = simulate_dataset("uniform", flight, n=30, seed=11)
    adapter = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}), flight=flight)
    r, a, h, _, _ = _accepted(adapter, *_targets(test))
    spy = Spy(adapter)
    monkeypatch.setattr(adapter, "_plan_batched", spy)
    scalar = 0
    for k in range(len(r)):
        args = (float(r[k]), float(a[k]), float(h[k]))
        try:
            ref = spy._orig(*args, refine=3)
        except ValueError as exc:  # plan_many refuses (or cannot land a step): so does plan()
            with pytest.raises(type(exc)):
                adapter.plan(*args, refine=3)
            continue
        calls = spy.calls
        p = adapter.plan(*args, refine=3)
        scalar += spy.calls == calls
        assert p.refine_iterations == 3
        _assert_same_plan(p, ref, rtol=1e-10, atol=1e-10)
        # converged: the planned throw lands on the target
        assert abs(p.predicted_r_m - args[0]) < 1e-9 and abs(p.predicted_alpha_rad - args[1]) < 1e-9
    assert scalar >= len(r) // 2  # the refined plans of accepted targets take the scalar path


def test_check_arm_on_the_scalar_path(model, data, monkeypatch):
    adapter = Adapter(model)
    r, a, h, _, _ = _accepted(adapter, *_targets(data[2]))
    seen = []
    monkeypatch.setattr(adapter, "_check_arm", lambda plan: seen.append(plan))
    adapter.plan(float(r[0]), float(a[0]), float(h[0]))
    assert not seen  # inside the verified box: no check by default
    p = adapter.plan(float(r[0]), float(a[0]), float(h[0]), check_arm=True)
    assert seen == [p]


def test_a_map_without_scalar_prediction(data, monkeypatch):
    train, meta, test = data
    adapter = Adapter(TaskMetaMap("gp").fit(train, info={"data_metadata": meta}))
    assert not hasattr(adapter.model.estimator, "predict_floats")
    r, a, h, _, _ = _accepted(adapter, *_targets(test))
    assert len(r) > 5
    spy = Spy(adapter)
    monkeypatch.setattr(adapter, "_plan_batched", spy)
    for k in range(5):
        args = (float(r[k]), float(a[k]), float(h[k]))
        _assert_same_plan(adapter.plan(*args), spy._orig(*args))
    assert spy.calls == 0  # the scalar path, with the map's own predict


def test_a_typical_throw_out_of_the_plane_keeps_every_row(model, data, monkeypatch):
    """The shipped throw never leaves y = 0 (its row is dropped from the product); another
    design's is kept, and the motion is still the TDMP's."""
    assert Adapter(model)._moving == (0, 2)
    task = ThrowingTask(ThrowConfig(control1_m=(1.363, 0.05, 0.535)))
    adapter = Adapter(model, task=task)
    assert adapter._moving == (0, 1, 2)
    r, a, h, _, _ = _accepted(adapter, *_targets(data[2]))
    args = (float(r[0]), float(a[0]), float(h[0]))
    spy = Spy(adapter)
    monkeypatch.setattr(adapter, "_plan_batched", spy)
    p = adapter.plan(*args, check_arm=False)
    assert spy.calls == 0
    _assert_same_plan(p, spy._orig(*args, check_arm=False))
    full = task.motion(p.R_m, p.beta_rad, p.h_m)[0]
    assert np.ptp(full.position[:, 1]) > 1e-3  # it really leaves the plane
    np.testing.assert_allclose(p.trajectory.position, full.position, atol=1e-9)
    np.testing.assert_allclose(p.trajectory.velocity, full.velocity, atol=1e-8)


# ------------------------------------------------------------------ the building blocks
def test_degree_factors_are_numpys():
    """The scalar path's target row and endpoint are plan_many's floats bit for bit."""
    from dmpmanifold.tasks.throw.map import _DEG2RAD, _RAD2DEG

    x = np.random.default_rng(8).uniform(-4.0, 4.0, 100_000)
    np.testing.assert_array_equal(np.array([v * _RAD2DEG for v in x.tolist()]), np.rad2deg(x))
    np.testing.assert_array_equal(np.array([v * _DEG2RAD for v in (100 * x).tolist()]), np.deg2rad(100 * x))


def test_target_row_is_the_checked_input_row(model):
    X, r, a, h = model.target_inputs(1.1, 0.2, 0.9)
    assert model.target_row(1.1, 0.2, 0.9) == X[0].tolist()
    assert model.target_row(1, 0, 1) == model.target_inputs(1, 0, 1)[0][0].tolist()
    for bad in [(np.nan, 0.2, 0.9), (1.1, 1e307, 0.9), (0.0, 0.2, 0.9), (1.1, 0.2, None), (1.1, 0.2, np.inf),
                (True, 0.2, 0.9), (np.float32(1.1), 0.2, 0.9), (np.array([1.1]), 0.2, 0.9), (2**60, 0.2, 0.9)]:
        assert model.target_row(*bad) is None, bad


def test_every_finite_number_of_degrees_reaches_the_range_check(model):
    """MAX_ALPHA_RAD is the first azimuth in radians whose degrees overflow: below it every value
    converts, and every finite number of degrees lies below it once in radians -- so a target
    typed in degrees (``adapt --alpha-deg 1e308``) is refused as out of range, in degrees, and
    only a radian value that has no degrees at all is refused naming alpha_rad."""
    from dmpmanifold.tasks.throw.map import MAX_ALPHA_RAD

    biggest = np.finfo(np.float64).max
    with np.errstate(over="raise"):
        assert np.deg2rad(biggest) < MAX_ALPHA_RAD and np.isfinite(np.rad2deg(np.nextafter(MAX_ALPHA_RAD, 0)))
    with np.errstate(over="ignore"):
        assert np.isinf(np.rad2deg(MAX_ALPHA_RAD))
    for deg in (1e301, 1e308, biggest, -biggest):
        row = model.target_row(1.1, float(np.deg2rad(deg)), 0.9)
        assert row is not None and row[1] == pytest.approx(deg, rel=1e-15)
        with pytest.raises(OutOfManifoldError, match="alpha_deg .* outside") as info:
            Adapter(model).plan(1.1, float(np.deg2rad(deg)), 0.9)
        assert "alpha_rad" not in str(info.value)
    with pytest.raises(ValidationError, match=r"alpha_rad has \|value\| 1e\+307, at least 3.138e\+306: its "
                                              "conversion to degrees overflows"):
        model.target_inputs(1.1, 1e307, 0.9)


@pytest.mark.parametrize("b", [(0.3, 0.2, 0.7), (0.143, 0.0, 0.72), (-0.143, 0.0, -0.72), (0.0, 0.0, 0.0),
                               (1e-14, 0.3, -0.2), (0.5, -0.4, 0.1)])
def test_similarity_floats_equal_the_batched_transform(b):
    a = default_task()._typical_delta
    S = np.array(_similarity_one_3d_floats(*a.tolist(), *b)).reshape(3, 3)
    # the batched formula (two rows, so not its own one-pair shortcut)
    ref = similarity_transforms(a, np.array([b, b]))[0]
    np.testing.assert_allclose(S, ref, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(S @ a, b, atol=1e-14)


def test_transform_and_release_one_equal_the_batched_ones():
    task = default_task()
    rng = np.random.default_rng(5)
    for R, beta, h in zip(rng.uniform(0.5, 0.7, 20), rng.uniform(-0.8, 0.8, 20), rng.uniform(0.4, 1.4, 20)):
        S = task.transform_one(float(R), float(beta), float(h))
        ref = task.transforms_to(endpoint_position(np.array([R]), np.array([beta]), np.array([h])))
        np.testing.assert_array_equal(np.array(S).reshape(3, 3), ref[0])
        t, p, v = task.release_one(S)
        rel = task.release_from_transforms(ref)
        assert t == rel.time_s[0]
        np.testing.assert_allclose(p, rel.position_m[0], rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(v, rel.velocity_mps[0], rtol=1e-14, atol=1e-15)
        for flight in FLIGHT_MODELS:
            vb, q = land_one(flight, p, v, float(R), float(beta), task.R_max_m)
            v_ref = release_velocity(flight, rel.velocity_mps, np.array([R]), np.array([beta]), task.R_max_m)
            np.testing.assert_allclose(vb, v_ref[0], rtol=1e-14, atol=1e-15)
            q_ref = land(flight, rel.position_m, v_ref).position_m[0]
            np.testing.assert_allclose(q, q_ref, rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("params", [{}, {"n_kernels": [2, 3]}, {"n_kernels": 4}, {"n_kernels": 2},
                                    {"input_groups": [[0, 2], [1, 2]], "n_kernels": 4},
                                    {"input_groups": [[0, 2], [1]], "n_kernels": 3},
                                    {"warp": "validate", "output_warp": "validate", "input_groups": "auto"}])
def test_predict_floats_equals_predict_one(data, params):
    train = data[0]
    X, y = train[["r_m", "alpha_deg", "h_m"]].to_numpy(), train[["R_m", "beta_deg"]].to_numpy()
    est = KernelEstimator(**params).fit(X, y)
    rng = np.random.default_rng(2)
    Q = X.min(0) + rng.uniform(-0.3, 1.3, (200, 3)) * (X.max(0) - X.min(0))
    got = np.array([est.predict_floats(q.tolist()) for q in Q])
    ref = np.array([est.predict_one(q) for q in Q])
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-13 * np.abs(ref).max())
    # 64 kernels per output: handed to predict_one; fewer: scalar arithmetic
    assert (est._float_plan is None) == (params.get("n_kernels") == 4 and "input_groups" not in params)


def test_predict_floats_refuses_bad_queries(data):
    train = data[0]
    est = KernelEstimator().fit(train[["r_m", "alpha_deg", "h_m"]].to_numpy(), train[["R_m", "beta_deg"]].to_numpy())
    with pytest.raises(ValidationError, match="3 numbers"):
        est.predict_floats([1.0, 2.0])
    with pytest.raises(ValidationError, match="NaN"):
        est.predict_floats([1.0, math.nan, 0.9])


def test_hull_excess_agrees_with_in_hull():
    rng = np.random.default_rng(4)
    pts = rng.standard_normal((60, 3)) * [1.0, 10.0, 0.1] + [0.0, 5.0, 1.0]
    sup = TrainingSupport(pts, ("a", "b", "c"))
    Q = pts.min(0) + rng.uniform(-0.3, 1.3, (500, 3)) * (pts.max(0) - pts.min(0))
    ex = np.array([sup.hull_excess(q.tolist()) for q in Q])
    inside = sup.in_hull(Q)
    clear = np.abs(ex) > 1e-12
    assert 20 < inside.sum() < 480
    np.testing.assert_array_equal(ex[clear] <= 0, inside[clear])
    # a degenerate hull (one constant input): the range test
    flat = pts.copy()
    flat[:, 2] = 1.0
    sup = TrainingSupport(flat, ("a", "b", "c"))
    assert sup.facets is None
    ex = np.array([sup.hull_excess(q.tolist()) for q in Q])
    np.testing.assert_array_equal(ex <= 0, sup.in_range(Q))
