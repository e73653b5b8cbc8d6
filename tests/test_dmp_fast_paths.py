"""The fast paths of one fit + roll-out: same numbers (to round-off) and same errors as the general code."""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold._validation import as_float_array, as_float_array_fast, finite_within, positive_float_fast
from dmpmanifold.dmp import DMP, TDMP, minimum_jerk_arc
from dmpmanifold.dmp.dmp import MAX_COORDINATE, _residual_rows, trajectory_residual
from dmpmanifold.dmp.operator import apply_operator, matvec_rows, stack_parameters
from dmpmanifold.errors import ValidationError

EPS = np.finfo(np.float64).eps


@pytest.fixture(scope="module")
def demo():
    return minimum_jerk_arc(duration=5.0, dt=0.001)


def _outcome(fn, *args, **kwargs):
    try:
        return ("ok", fn(*args, **kwargs))
    except ValidationError as exc:
        return ("error", str(exc))


BIG = MAX_COORDINATE
CASES = [
    np.zeros((4, 3)),
    np.arange(12.0).reshape(4, 3),
    np.array([[np.nan, 0.0, 0.0]] * 3),
    np.array([[np.inf, 0.0, 0.0]] * 3),
    np.array([[-np.inf, 0.0, 0.0]] * 3),
    np.full((3, 3), BIG),  # at the limit: the sum of squares is above it, so the full check decides
    np.full((3, 3), BIG * (1 + 4 * EPS)),  # just above
    np.full((3, 3), 1e200),  # squares overflow
    np.full((3, 3), 1e-200),  # squares underflow
    np.arange(12.0).reshape(3, 4),  # wrong last dimension
    np.arange(12.0).reshape(4, 3).T.copy().T,  # F-ordered
    np.arange(12, dtype=np.int64).reshape(4, 3),
    np.arange(12, dtype=np.float32).reshape(4, 3),
    [[1.0, 2.0, 3.0]] * 3,
    np.zeros(3),  # wrong ndim
    np.zeros((1, 3)),  # too short
    np.zeros((0, 3)),
]


@pytest.mark.parametrize("value", CASES, ids=range(len(CASES)))
def test_fast_array_check_gives_the_general_result_and_message(value):
    kw = dict(ndim=2, last_dim=3, min_len=2, max_abs=MAX_COORDINATE)
    fast = _outcome(as_float_array_fast, value, "positions", **kw)
    full = _outcome(as_float_array, value, "positions", **kw)
    assert fast[0] == full[0]
    if fast[0] == "ok":
        assert fast[1].dtype == np.float64 and np.array_equal(fast[1], full[1])
    else:
        assert fast[1] == full[1]


def test_finite_within_never_passes_a_bad_array():
    rng = np.random.default_rng(0)
    for n in (1, 7, 8192, 8193, 20_000):  # below, at and above one dot-product chunk
        a = rng.standard_normal(n)
        assert finite_within(a, 1e3)
        for bad in (np.nan, np.inf, -np.inf, 1e3 * (1 + 2 * EPS), -2e3):
            b = a.copy()
            b[rng.integers(n)] = bad
            assert not finite_within(b, 1e3)
    assert not finite_within(np.ones(4, dtype=np.float32))
    assert not finite_within(np.ones((4, 4))[:, ::2])  # not contiguous: the caller checks in full


@pytest.mark.parametrize("value", [1.5, 1, True, "1.0", float("nan"), float("inf"), -1.0, 0.0, np.float64(2.0)])
def test_fast_positive_float_gives_the_general_result_and_message(value):
    from dmpmanifold._validation import positive_float

    assert _outcome(positive_float_fast, value, "K") == _outcome(positive_float, value, "K")


@pytest.mark.parametrize("n_rows", [1, 2, 3, 4])
def test_matrix_vector_roll_out_agrees_with_the_gemm_to_a_few_ulps(demo, n_rows):
    t, y = demo
    d = DMP(3, 30, 150.0, 24.9, tau=5.0).fit(t, y)
    op = d.rollout_operator(0.001)
    rng = np.random.default_rng(n_rows)
    theta = rng.standard_normal((n_rows, op.n_columns))
    ref = np.matmul(theta[None], op.PT)  # (3, n_rows, n_steps)
    got = matvec_rows(theta, op.PT)
    scale = np.abs(ref).max(axis=(1, 2), keepdims=True)
    assert np.all(np.abs(got - ref) <= 8 * EPS * scale)
    r = apply_operator(op, theta.reshape(n_rows, 1, -1) if n_rows > 1 else theta)
    pos = r.position.reshape(-1, op.n_steps) if n_rows > 1 else r.position.T
    assert np.all(np.abs(pos - ref[0]) <= 8 * EPS * scale[0])


def test_default_roll_out_agrees_with_the_stacked_gemm(demo):
    t, y = demo
    d = DMP(3, 30, 150.0, 24.9, tau=5.0).fit(t, y)
    op = d.rollout_operator(0.001)
    ref = np.matmul(stack_parameters(d.start_, d.goal_, d.weights_)[None], op.PT)  # (3, n_dims, n_steps)
    r = d.rollout(dt=0.001)
    for k, q in enumerate((r.position, r.velocity, r.acceleration)):
        assert q.shape == (op.n_steps, 3) and not q.flags.c_contiguous  # the historical layout
        assert float(np.abs(q.T - ref[k]).max()) <= 8 * EPS * float(np.abs(ref[k]).max())


@pytest.mark.parametrize("shift", [0.0, 100.0])
def test_the_fits_residual_is_the_documented_trajectory_residual(demo, shift):
    t, y = demo
    y = y + shift
    d = DMP(3, 30, 150.0, 24.9, tau=5.0)
    op = d._demo_operator(t - t[0])
    rows = _residual_rows(op, y, y[0], y[-1])
    assert rows.shape == (3, len(t)) and rows.flags.c_contiguous
    assert np.array_equal(rows, trajectory_residual(op, y, y[0], y[-1]).T)  # the same floats


@pytest.mark.parametrize("shift", [0.0, 100.0])
def test_fitted_weights_are_exact_to_round_off(demo, shift):
    # reference: L (y - x0 - P_g (g - x0)) (the documented residual) in extended precision
    t, y = demo
    y = y + shift
    d = DMP(3, 30, 150.0, 24.9, tau=5.0).fit(t, y)
    op = d._demo_operator(t - t[0])
    L = d._cached_solver(op)
    ld = np.longdouble
    x0, g = y[0].astype(ld), y[-1].astype(ld)
    r = (y.T.astype(ld) - x0[:, None]) - np.multiply.outer(g - x0, op.PT[0, 1].astype(ld))  # (n_dims, n)
    ref = r @ L.T.astype(ld)  # (n_dims, n_basis)
    # the round-off of one float64 sum of L_ij r_j: eps * sum_j |L_ij| |r_j|
    roundoff = EPS * (np.abs(r.astype(np.float64)) @ np.abs(L).T)
    assert np.all(np.abs(d.weights_ - ref) <= 2 * roundoff)


def test_fit_refuses_bad_times_with_the_same_messages(demo):
    t, y = demo
    d = DMP(3, 30)
    bad = t.copy()
    bad[10] = bad[9]
    with pytest.raises(ValidationError, match="strictly increasing"):
        d.fit(bad, y)
    jitter = t.copy()
    jitter[100] += 1e-5  # 1 % of a step
    with pytest.raises(ValidationError, match="uniformly sampled"):
        d.fit(jitter, y)
    DMP(3, 30, method="forcing").fit(jitter, y)  # the forcing fit takes it
    nan = y.copy()
    nan[3, 1] = np.nan
    with pytest.raises(ValidationError, match="positions contains 1 NaN"):
        d.fit(t, nan)
    with pytest.raises(ValidationError, match="above the supported"):
        d.fit(t, y * 1e151)


def test_uniformity_from_the_extreme_steps_is_the_elementwise_test():
    # max |step - dt| == max(max step - dt, dt - min step), exactly, for any steps
    rng = np.random.default_rng(3)
    for _ in range(200):
        dt = float(10.0 ** rng.uniform(-4, 1))
        steps = dt * (1.0 + rng.uniform(-1e-6, 1e-6, 50) * rng.choice([0.0, 1.0, 3.0]))
        assert float(np.max(np.abs(steps - dt))) == max(float(steps.max()) - dt, dt - float(steps.min()))


def test_fresh_dmps_share_the_cached_operator_but_booleans_are_still_refused(demo):
    t, y = demo
    a = DMP(3, 30, 150.0, 24.9, tau=5.0).fit(t, y)
    b = DMP(3, 30, 150.0, 24.9, tau=5.0)
    assert a.rollout_operator(0.001) is b.rollout_operator(0.001)
    a.rollout(dt=1.0, t_end=5.0)
    with pytest.raises(ValidationError, match="dt"):
        a.rollout(dt=True, t_end=5.0)


def test_tdmp_still_reproduces_its_demo(demo):
    t, y = demo
    tdmp = TDMP(t, y, n_basis=30, K=150.0, D=24.9, tau=5.0)
    r = tdmp.rollout(y[0], y[-1], dt=0.001)
    assert float(np.abs(r.position - y).max()) < 2e-5


def test_uniformity_tolerance_widens_only_by_the_rounding_of_the_times():
    from dmpmanifold.dmp.dmp import _time_precision, _uniform_step

    eps32, eps64 = float(np.finfo(np.float32).eps), float(np.finfo(np.float64).eps)
    t32 = np.linspace(0.0, 5.0, 11, dtype=np.float32)
    assert _time_precision(t32, t32.astype(np.float64)) == 4 * eps32 * 5.0
    assert _time_precision(list(1e3 + np.arange(3.0)), 1e3 + np.arange(3.0)) == 4 * eps64 * 1002.0
    dt = 1e-3
    # without an allowance: the old test, 1e-6 relative
    assert _uniform_step(1.0, 1001, dt * (1 - 0.9e-6), dt * (1 + 0.9e-6)) == 1.0 / 1000
    with pytest.raises(ValidationError, match="uniformly sampled"):
        _uniform_step(1.0, 1001, dt, dt * (1 + 2e-6))
    assert _uniform_step(1.0, 1001, dt, dt * (1 + 2e-6), precision=1.5e-9) == 1.0 / 1000
    # the allowance is capped at 1 % of the step
    with pytest.raises(ValidationError, match="float precision"):
        _uniform_step(1.0, 1001, dt, dt * 1.02, precision=1.0)


def test_warm_typical_rollout_cache_still_refuses_what_the_cold_path_refuses(demo):
    t, y = demo
    tdmp = TDMP(t, y, n_basis=30)
    first = tdmp.typical_rollout(0.001, 5.0)
    assert tdmp.typical_rollout(0.001, 5.0) is first  # a plain float finds the entry
    for kwargs in ({"tau": "5.0"}, {"tau": True}, {"dt": None}, {"dt": "0.001"}):
        with pytest.raises(ValidationError, match=f"{next(iter(kwargs))} must be a real number"):
            tdmp.typical_rollout(**kwargs)
