"""Behaviour of the DMP motion core: accuracy, exactness of the roll-out operator, invariants,
input validation and persistence."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.integrate import solve_ivp

from dmpmanifold import DMP, ModelFileError, Rollout, ValidationError
from dmpmanifold.dmp.basis import DEFAULT_EPS, basis_centres, basis_widths, forcing_features, phase
from dmpmanifold.dmp.demos import minimum_jerk_arc
from dmpmanifold.dmp.operator import build_rollout_operator, rollout_operator, time_grid

MM = 1e-3  # m


def rms(err: np.ndarray) -> float:
    """RMS of the Euclidean error over samples, for (n_steps, n_dims) arrays."""
    return float(np.sqrt(np.mean(np.sum(err**2, axis=-1))))


@pytest.fixture(scope="module")
def demo():
    return minimum_jerk_arc(duration=5.0, dt=0.001, return_derivatives=True)


@pytest.fixture(scope="module")
def fitted(demo):
    t, y, _, _ = demo
    return DMP(3, n_basis=30, K=150.0, D=24.9).fit(t, y)


# ----------------------------------------------------------------------------- demo itself


def test_demo_is_at_rest_at_both_ends(demo):
    t, y, v, a = demo
    assert t[0] == 0.0 and t[-1] == pytest.approx(5.0) and y.shape == (5001, 3)
    np.testing.assert_allclose(v[[0, -1]], 0.0, atol=1e-15)
    np.testing.assert_allclose(a[[0, -1]], 0.0, atol=1e-15)
    # the analytic derivatives are the derivatives of the positions
    np.testing.assert_allclose(np.gradient(y, t, axis=0, edge_order=2), v, atol=1e-6)
    # it rises in an arc: 0.2 m above the straight minimum-jerk reach at mid-time
    straight_mid = 0.5 * (y[0, 2] + y[-1, 2])
    assert y[2500, 2] - straight_mid == pytest.approx(0.2)


# ----------------------------------------------------------------------------- accuracy


@pytest.mark.parametrize("method", ["trajectory", "forcing"])
def test_reproduces_demo_within_0p02_mm(demo, method):
    # Measured: trajectory 0.0018 mm, forcing 0.0041 mm RMS (movement_primitives 0.9.1 on
    # the same demo: 0.167 mm with RK4). The requirement is 0.02 mm.
    t, y, _, _ = demo
    dmp = DMP(3, n_basis=30, K=150.0, D=24.9, tau=5.0, method=method).fit(t, y)
    r = dmp.rollout(dt=0.001)
    assert r.position.shape == y.shape
    assert rms(r.position - y) <= 0.02 * MM
    assert rms(r.position - y) <= (0.0025 if method == "trajectory" else 0.005) * MM


def test_default_method_is_the_more_accurate_one(demo):
    t, y, _, _ = demo
    errs = {m: rms(DMP(3, method=m).fit(t, y).rollout().position - y) for m in ("trajectory", "forcing")}
    assert DMP(3).method == "trajectory"
    assert errs["trajectory"] < errs["forcing"]


def test_velocity_and_acceleration_follow_the_demo(demo, fitted):
    _, y, v, a = demo
    r = fitted.rollout()
    assert rms(r.velocity - v) < 1e-4  # m/s; peak speed is 0.26 m/s (measured 6.5e-5)
    assert rms(r.acceleration - a) < 5e-3  # m/s^2 (measured 1.9e-3)


def test_forcing_fit_with_exact_derivatives_matches_finite_differences(demo):
    t, y, v, a = demo
    w_fd = DMP(3, method="forcing").fit(t, y).weights_
    w_exact = DMP(3, method="forcing").fit(t, y, v, a).weights_
    np.testing.assert_allclose(w_fd, w_exact, atol=1e-3 * np.abs(w_exact).max())


def test_rollout_matches_solve_ivp(fitted):
    # Reference: the same ODE with the same weights, DOP853 at rtol=1e-10, atol=1e-12.
    # Measured max errors: position 1.3e-11 m, velocity 4.5e-11 m/s, acceleration 1.5e-10 m/s^2
    # (mostly the reference's own error; against rtol=1e-12 the position error is 3e-12 m).
    x0, g = np.array([0.3, 0.0, 0.2]), np.array([0.8, 0.4, 0.5])
    r = fitted.rollout(x0, g, dt=0.001)
    K, D, tau, eps, W = fitted.K, fitted.D, fitted.tau, fitted.eps, fitted.weights_

    def rhs(t, z):
        x, v = z[:3], z[3:]
        s = np.exp(-eps * t / tau)
        f = forcing_features(np.array([s]), fitted.centres, fitted.widths)[0] @ W.T
        return np.r_[v / tau, (K * (g - x) - D * v - K * (g - x0) * s + K * f) / tau]

    sol = solve_ivp(rhs, (0.0, tau), np.r_[x0, np.zeros(3)], method="DOP853", rtol=1e-10, atol=1e-12, t_eval=r.t)
    assert sol.success
    acc = np.array([rhs(tt, z)[3:] / tau for tt, z in zip(sol.t, sol.y.T)])
    assert np.abs(r.position - sol.y[:3].T).max() < 1e-10
    assert np.abs(r.velocity - sol.y[3:].T / tau).max() < 5e-10
    assert np.abs(r.acceleration - acc).max() < 2e-9


def test_acceleration_is_the_derivative_of_velocity(fitted):
    r = fitted.rollout(goal=[0.5, 0.5, 0.5])
    fd = np.gradient(r.velocity, r.t, axis=0, edge_order=2)
    np.testing.assert_allclose(r.acceleration, fd, atol=1e-5)  # O(dt^2) difference error
    fd_v = np.gradient(r.position, r.t, axis=0, edge_order=2)
    np.testing.assert_allclose(r.velocity, fd_v, atol=1e-6)


def test_agrees_with_movement_primitives_at_new_goal(demo):
    # Peer configured as the same equation: alpha_y = D, beta_y = K / D (alpha_y * beta_y = K), smooth scaling.
    # Measured RMS difference ~0.18-0.19 mm over four goals (the peer's own reproduction error
    # is 0.167 mm); the requirement is 1 mm.
    pytest.importorskip("movement_primitives.dmp")
    from movement_primitives.dmp import DMP as MPDMP

    t, y, _, _ = demo
    K, D = 150.0, 24.9
    peer = MPDMP(n_dims=3, execution_time=5.0, dt=0.001, n_weights_per_dim=30, smooth_scaling=True, int_dt=0.001)
    peer.alpha_y = np.full(3, D)
    peer.beta_y = np.full(3, K / D)
    peer.imitate(t, y)
    ours = DMP(3, n_basis=30, K=K, D=D, tau=5.0).fit(t, y)
    for goal in ([0.8, 0.4, 0.5], [-0.1, 0.1, 0.4]):
        peer.configure(goal_y=np.array(goal))
        _, p = peer.open_loop()
        r = ours.rollout(goal=goal, dt=0.001)
        assert p.shape == r.position.shape
        assert rms(p - r.position) < 1.0 * MM


# ----------------------------------------------------------------------------- goal, time


def test_goal_convergence_at_and_after_tau(demo, fitted):
    _, y, _, _ = demo
    # Demo goal: x(tau) is the demo's end to the reproduction accuracy (measured 0.020 mm);
    # afterwards the 1 % of forcing left at s(tau) = 0.01 moves it by <= 0.44 % of the span.
    r = fitted.rollout(t_end=20.0)
    k_tau = int(np.searchsorted(r.t, 5.0 - 1e-9))
    span = np.linalg.norm(y[-1] - y[0])
    err = np.linalg.norm(r.position - y[-1], axis=1)
    assert err[k_tau] < 0.05 * MM
    assert err[k_tau:].max() < 0.01 * span
    # New goals: the same 1 % phase at tau leaves <= 3.7 % of the span (measured, far goal);
    # it then decays with the phase: < 1e-3 span after 2 tau, < 1e-5 span after 3 tau.
    for goal in ([0.8, 0.4, 0.5], [-0.1, 0.1, 0.4]):
        g = np.array(goal)
        r = fitted.rollout(goal=g, t_end=20.0)
        span = np.linalg.norm(g - y[0])
        err = np.linalg.norm(r.position - g, axis=1)
        assert err[k_tau] < 0.05 * span
        assert err[r.t >= 10.0 - 1e-9].max() < 1e-3 * span
        assert err[r.t >= 15.0 - 1e-9].max() < 1e-5 * span
        assert np.linalg.norm(r.velocity[-1]) < 1e-6


def test_doubling_tau_gives_same_path_in_twice_the_time(fitted):
    g = np.array([0.6, 0.1, 0.7])
    r5 = fitted.rollout(goal=g, dt=0.001, tau=5.0)
    r10 = fitted.rollout(goal=g, dt=0.001, tau=10.0)
    assert r10.n_steps == 2 * r5.n_steps - 1 and r10.t[-1] == pytest.approx(10.0)
    np.testing.assert_allclose(r10.position[::2], r5.position, atol=1e-11)
    np.testing.assert_allclose(2.0 * r10.velocity[::2], r5.velocity, atol=1e-11)
    np.testing.assert_allclose(4.0 * r10.acceleration[::2], r5.acceleration, atol=1e-10)


def test_tau_defaults_to_demo_duration(demo):
    t, y, _, _ = demo
    short = DMP(3).fit(t[:2001], y[:2001])  # a 2 s demo
    assert short.tau == pytest.approx(2.0) and short.demo_duration_ == pytest.approx(2.0)
    assert DMP(3).tau == 5.0  # unfitted: the paper's tau
    fixed = DMP(3, tau=5.0).fit(t[:2001], y[:2001])
    assert fixed.tau == 5.0 and fixed.rollout().t[-1] == pytest.approx(5.0)


def test_time_shifted_demo_gives_same_weights(demo):
    t, y, _, _ = demo
    a = DMP(3).fit(t, y).weights_
    b = DMP(3).fit(t + 12.5, y).weights_
    np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-9)


# ----------------------------------------------------------------------------- operator


def test_operator_x0_and_goal_columns_sum_to_one():
    c = basis_centres(30)
    op = build_rollout_operator(0.001, 5.0, 150.0, 24.9, DEFAULT_EPS, c, basis_widths(c))
    assert op.P_pos.shape == (5001, 32)
    np.testing.assert_allclose(op.P_pos[:, 0] + op.P_pos[:, 1], 1.0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(op.P_vel[:, 0] + op.P_vel[:, 1], 0.0, atol=1e-13)
    np.testing.assert_allclose(op.P_acc[:, 0] + op.P_acc[:, 1], 0.0, atol=1e-12)
    # initial state: x(0) = x0, v(0) = 0
    np.testing.assert_array_equal(op.P_pos[0], np.r_[1.0, np.zeros(31)])
    np.testing.assert_array_equal(op.P_vel[0], 0.0)


def test_start_equal_goal_zero_weights_stays_put(fitted):
    c = np.array([0.1, -0.4, 2.0])
    r = fitted.rollout(c, c, weights=np.zeros((3, 30)), t_end=8.0)
    np.testing.assert_allclose(r.position, np.broadcast_to(c, r.position.shape), atol=1e-12)
    np.testing.assert_allclose(r.velocity, 0.0, atol=1e-12)
    np.testing.assert_allclose(r.acceleration, 0.0, atol=1e-11)


@pytest.mark.parametrize(("K", "D"), [(100.0, 20.0), (100.0, 5.0), (150.0, 24.9)])
def test_operator_exact_for_critical_under_and_over_damping(K, D):
    # Critically damped (defective) and underdamped (complex) gains use the same Schur path.
    c = basis_centres(10)
    b = basis_widths(c)
    op = build_rollout_operator(0.002, 2.0, K, D, DEFAULT_EPS, c, b)
    w = np.linspace(-0.5, 0.5, 10)
    x0, g = 0.1, 0.6

    def rhs(t, z):
        s = np.exp(-DEFAULT_EPS * t / 2.0)
        f = forcing_features(np.array([s]), c, b)[0] @ w
        return [z[1] / 2.0, (K * (g - z[0]) - D * z[1] - K * (g - x0) * s + K * f) / 2.0]

    sol = solve_ivp(rhs, (0.0, 2.0), [x0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=op.t)
    assert np.abs(op.P_pos @ np.r_[x0, g, w] - sol.y[0]).max() < 1e-10


def test_operator_is_cached_and_read_only(fitted):
    a = fitted.rollout_operator(0.001)
    assert fitted.rollout_operator(0.001) is a
    with pytest.raises(ValueError):
        a.P_pos[0, 0] = 2.0


def test_batch_rollout_is_one_product_through_operator(fitted):
    rng = np.random.default_rng(0)
    starts = rng.uniform(-1, 1, (5, 3))
    goals = rng.uniform(-1, 1, (5, 3))
    op = fitted.rollout_operator(0.001)
    r = fitted.rollout(starts, goals)
    theta = np.concatenate([starts[:, :, None], goals[:, :, None], np.broadcast_to(fitted.weights_, (5, 3, 30))], axis=2)
    np.testing.assert_allclose(r.position, np.einsum("tc,bdc->btd", op.P_pos, theta), atol=1e-12)


def test_time_grid_includes_end():
    t = time_grid(0.001, 5.0)
    assert t.shape == (5001,) and t[-1] == pytest.approx(5.0)
    assert time_grid(0.3, 1.0)[-1] == pytest.approx(0.9)  # not a multiple: stops before


def test_rollout_extends_beyond_tau(fitted):
    r = fitted.rollout(t_end=7.5)
    assert r.t[-1] == pytest.approx(7.5) and r.position.shape == (7501, 3)
    np.testing.assert_allclose(r.position[:5001], fitted.rollout().position, atol=1e-12)


# ----------------------------------------------------------------------------- invariants

coord = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
points = arrays(np.float64, (3,), elements=coord)


@settings(max_examples=25, deadline=None)
@given(n_batch=st.integers(1, 4), data=st.data())
def test_batch_equals_loop(fitted, n_batch, data):
    starts = data.draw(arrays(np.float64, (n_batch, 3), elements=coord))
    goals = data.draw(arrays(np.float64, (n_batch, 3), elements=coord))
    batch = fitted.rollout(starts, goals, dt=0.002)
    assert batch.position.shape == (n_batch, 2501, 3)
    for i in range(n_batch):
        one = fitted.rollout(starts[i], goals[i], dt=0.002)
        for name in ("position", "velocity", "acceleration"):
            np.testing.assert_allclose(getattr(batch, name)[i], getattr(one, name), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(batch[i].position, one.position, atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(start=points, goal=points, shift=points)
def test_translation_invariance(fitted, start, goal, shift):
    a = fitted.rollout(start, goal, dt=0.002)
    b = fitted.rollout(start + shift, goal + shift, dt=0.002)
    np.testing.assert_allclose(b.position, a.position + shift, atol=1e-11)
    np.testing.assert_allclose(b.velocity, a.velocity, atol=1e-11)


@settings(max_examples=25, deadline=None)
@given(start=points, goal=points, k=st.floats(-3.0, 3.0))
def test_linearity_in_meta_and_shape_parameters(fitted, start, goal, k):
    a = fitted.rollout(start, goal, dt=0.002)
    b = fitted.rollout(k * start, k * goal, dt=0.002, weights=k * fitted.weights_)
    np.testing.assert_allclose(b.position, k * a.position, atol=1e-10)


def test_single_start_broadcasts_against_batch_of_goals(fitted):
    goals = np.array([[0.5, 0.5, 0.5], [0.2, 0.1, 0.0]])
    r = fitted.rollout(np.zeros(3), goals)
    assert r.is_batch and len(r) == 2 and r.position.shape == (2, 5001, 3)
    np.testing.assert_allclose(r.position[1], fitted.rollout(np.zeros(3), goals[1]).position, atol=1e-12)
    rw = fitted.rollout(weights=np.stack([fitted.weights_, 2 * fitted.weights_]))
    assert rw.position.shape == (2, 5001, 3)


# ----------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_dims": 0}, "n_dims"),
        ({"n_dims": 2.5}, "n_dims"),
        ({"n_dims": 3, "n_basis": 0}, "n_basis"),
        ({"n_dims": 3, "K": 0.0}, "K"),
        ({"n_dims": 3, "D": -1.0}, "D"),
        ({"n_dims": 3, "tau": 0.0}, "tau"),
        ({"n_dims": 3, "tau": float("nan")}, "tau"),
        ({"n_dims": 3, "eps": float("inf")}, "eps"),
        ({"n_dims": 3, "ridge": -1.0}, "ridge"),
        ({"n_dims": 3, "method": "euler"}, "method"),
        ({"n_dims": 3, "overlap": 1.0}, "overlap"),
    ],
)
def test_bad_configuration_is_refused(kwargs, name):
    with pytest.raises(ValueError, match=name):
        DMP(**kwargs)


def test_bad_fit_input_is_refused(demo):
    t, y, v, _ = demo
    dmp = DMP(3)
    bad_y = y.copy()
    bad_y[10, 1] = np.nan
    with pytest.raises(ValidationError, match="positions"):
        dmp.fit(t, bad_y)
    bad_t = t.copy()
    bad_t[3] = np.inf
    with pytest.raises(ValidationError, match="times"):
        dmp.fit(bad_t, y)
    with pytest.raises(ValidationError, match="positions"):
        dmp.fit(t, y[:, :2])
    with pytest.raises(ValidationError, match="positions"):
        dmp.fit(t, y[:, 0])
    with pytest.raises(ValidationError, match="times"):
        dmp.fit(t[:-1], y)
    with pytest.raises(ValidationError, match="positions"):
        dmp.fit(t[:20], y[:20])  # fewer samples than 30 basis functions
    with pytest.raises(ValidationError, match="times"):
        dmp.fit(t[::-1], y)
    dup = t.copy()
    dup[5] = dup[4]
    with pytest.raises(ValidationError, match="times"):
        dmp.fit(dup, y)
    with pytest.raises(ValidationError, match="velocities"):
        dmp.fit(t, y, velocities=v[:-1], method="forcing")
    with pytest.raises(ValidationError, match="method"):
        dmp.fit(t, y, method="ls")


def test_non_uniform_times(demo):
    t, y, _, _ = demo
    idx = np.unique(np.r_[np.arange(0, 2500, 2), np.arange(2500, 5001)])  # 500 Hz then 1 kHz
    with pytest.raises(ValidationError, match="times"):
        DMP(3).fit(t[idx], y[idx])
    dmp = DMP(3, method="forcing").fit(t[idx], y[idx])
    assert rms(dmp.rollout().position - y) < 0.01 * MM


def test_bad_rollout_input_is_refused(fitted):
    for dt in (0.0, -0.001, float("nan")):
        with pytest.raises(ValidationError, match="dt"):
            fitted.rollout(dt=dt)
    with pytest.raises(ValidationError, match="dt"):
        fitted.rollout(dt=6.0)
    with pytest.raises(ValidationError, match="tau"):
        fitted.rollout(tau=-5.0)
    with pytest.raises(ValidationError, match="start"):
        fitted.rollout(start=[0.0, 0.0])
    with pytest.raises(ValidationError, match="goal"):
        fitted.rollout(goal=[0.0, np.nan, 0.0])
    with pytest.raises(ValidationError, match="goal"):
        fitted.rollout(goal=np.zeros((2, 2, 3)))
    with pytest.raises(ValidationError, match="weights"):
        fitted.rollout(weights=np.zeros((3, 29)))
    with pytest.raises(ValidationError, match="start"):
        fitted.rollout(start=np.zeros((2, 3)), goal=np.zeros((3, 3)))
    with pytest.raises(ValidationError, match="start"):
        DMP(3).rollout()  # unfitted: start and goal are required


# ----------------------------------------------------------------------------- persistence


def test_save_load_round_trip(tmp_path, fitted):
    path = fitted.save(tmp_path / "dmp")
    back = DMP.load(path)
    np.testing.assert_array_equal(back.weights_, fitted.weights_)
    np.testing.assert_array_equal(back.start_, fitted.start_)
    np.testing.assert_array_equal(back.goal_, fitted.goal_)
    np.testing.assert_array_equal(back.centres, fitted.centres)
    assert (back.K, back.D, back.eps, back.tau, back.method) == (fitted.K, fitted.D, fitted.eps, fitted.tau, fitted.method)
    np.testing.assert_array_equal(back.rollout(goal=[0.1, 0.2, 0.3]).position, fitted.rollout(goal=[0.1, 0.2, 0.3]).position)
    unfitted = DMP.load(DMP(2, n_basis=5, tau=3.0).save(tmp_path / "u"))
    assert not unfitted.is_fitted and unfitted.tau == 3.0


def test_edited_or_foreign_file_is_refused(tmp_path, fitted):
    path = fitted.save(tmp_path / "dmp")
    record = json.loads((path / "model.json").read_text())
    record["meta"]["K"] = 151.0
    (path / "model.json").write_text(json.dumps(record))
    with pytest.raises(ModelFileError, match="checksum"):
        DMP.load(path)
    path = fitted.save(tmp_path / "dmp2")
    record = json.loads((path / "model.json").read_text())
    record["format_version"] = 2
    (path / "model.json").write_text(json.dumps(record))
    with pytest.raises(ModelFileError, match="format_version"):
        DMP.load(path)
    with pytest.raises(ModelFileError):
        DMP.load(tmp_path / "missing")


# ----------------------------------------------------------------------------- inspection


def test_parameters_are_inspectable(fitted, demo):
    _, y, _, _ = demo
    meta = fitted.meta_parameters
    assert set(meta) == {"start", "goal", "tau", "K", "D", "eps"}
    np.testing.assert_array_equal(meta["start"], y[0])
    assert meta["eps"] == pytest.approx(np.log(100.0))
    assert fitted.phase(fitted.tau) == pytest.approx(0.01)  # s(tau) = 0.01 by default
    assert fitted.shape_parameters.shape == (3, 30)
    c, b = fitted.centres, fitted.widths
    assert c[0] == 1.0 and c[-1] == pytest.approx(0.01) and np.all(np.diff(c) < 0)
    # neighbours overlap at 0.8: psi_i(c_{i+1}) = 0.8
    np.testing.assert_allclose(np.exp(-b[:-1] * (c[1:] - c[:-1]) ** 2), 0.8)
    f = fitted.forcing(phase(np.array([0.0, 2.5]), 5.0))
    assert f.shape == (2, 3)
    assert isinstance(fitted.rollout(), Rollout)


def test_cached_operator_shared_across_instances(demo):
    t, y, _, _ = demo
    a, b = DMP(3).fit(t, y), DMP(3).fit(t, y)
    assert a.rollout_operator() is b.rollout_operator()
    c = basis_centres(30)
    assert rollout_operator(0.001, 5.0, 150.0, 24.9, DEFAULT_EPS, c, basis_widths(c)) is a.rollout_operator()


@pytest.mark.parametrize("method", ["trajectory", "forcing"])
def test_ridge_shrinks_the_weights(demo, method):
    t, y, _, _ = demo
    plain = DMP(3, method=method).fit(t, y)
    ridged = DMP(3, method=method, ridge=1e-3).fit(t, y)
    assert np.linalg.norm(ridged.weights_) < 0.8 * np.linalg.norm(plain.weights_)
    assert rms(ridged.rollout().position - y) < 1.0 * MM  # still close, less exact


def test_oversampling_changes_nothing_at_1khz_and_helps_coarse_steps():
    c = basis_centres(30)
    b = basis_widths(c)
    th = np.r_[0.1, 0.6, np.linspace(-1.0, 1.0, 30)]
    one = build_rollout_operator(0.001, 5.0, 150.0, 24.9, DEFAULT_EPS, c, b, oversample=1)
    four = build_rollout_operator(0.001, 5.0, 150.0, 24.9, DEFAULT_EPS, c, b, oversample=4)
    np.testing.assert_allclose(one.P_pos @ th, four.P_pos @ th, atol=1e-12)
    # a 20 ms step is still within 1e-9 m of the fine result with the cubic hold (6e-11 measured)
    coarse = build_rollout_operator(0.02, 5.0, 150.0, 24.9, DEFAULT_EPS, c, b)
    np.testing.assert_allclose(coarse.P_pos @ th, (one.P_pos @ th)[::20], atol=1e-9)


# ----------------------------------------------------------------------------- fields, dtype, out=


def _batch_goals(fitted, n=7, seed=0):
    rng = np.random.default_rng(seed)
    return fitted.goal_ + rng.uniform(-0.3, 0.3, (n, 3))


def _close(a, b, rtol):
    # round-off of a differently ordered GEMM (float64) or the float32 result: relative to the scale
    scale = float(np.abs(b).max())
    assert float(np.abs(a - b).max()) <= rtol * scale


@pytest.mark.parametrize("field", ["position", "velocity", "acceleration"])
def test_fields_give_the_default_numbers(fitted, field):
    goals = _batch_goals(fitted)
    ref = getattr(fitted.rollout(goal=goals), field)
    r = fitted.rollout(goal=goals, fields=(field,))
    others = [f for f in ("position", "velocity", "acceleration") if f != field]
    assert all(getattr(r, f) is None for f in others)
    got = getattr(r, field)
    assert got.shape == ref.shape and got.dtype == np.float64 and got.flags.c_contiguous
    _close(got, ref, 8 * np.finfo(np.float64).eps)
    np.testing.assert_array_equal(r.t, fitted.rollout().t)


def test_float32_rollout_is_the_default_rounded_to_float32(fitted):
    goals = _batch_goals(fitted)
    ref = fitted.rollout(goal=goals)
    r = fitted.rollout(goal=goals, fields=("acceleration", "position"), dtype=np.float32)
    assert r.position.dtype == np.float32 and r.acceleration.dtype == np.float32 and r.velocity is None
    _close(r.position, ref.position, 1e-6)
    _close(r.acceleration, ref.acceleration, 1e-6)
    # a micrometre-scale check on the metre-sized motion: float32 is fine for positions
    assert float(np.abs(r.position - ref.position).max()) < 1e-6


def test_fields_with_per_member_weights_and_single_rollout(fitted):
    rng = np.random.default_rng(1)
    goals = _batch_goals(fitted, n=4)
    W = fitted.weights_ + rng.normal(0.0, 5.0, (4, 3, fitted.n_basis))
    ref = fitted.rollout(goal=goals, weights=W)
    r = fitted.rollout(goal=goals, weights=W, fields=("velocity",))
    _close(r.velocity, ref.velocity, 8 * np.finfo(np.float64).eps)
    one = fitted.rollout(fields=["position"])  # unbatched: (n_steps, n_dims)
    assert one.position.shape == fitted.rollout().position.shape and not one.is_batch
    _close(one.position, fitted.rollout().position, 8 * np.finfo(np.float64).eps)


def test_out_is_written_in_place_and_returned(fitted):
    goals = _batch_goals(fitted)
    n_steps = fitted.rollout().n_steps
    pos = np.full((len(goals), n_steps, 3), np.nan, dtype=np.float32)
    acc = np.full((len(goals), n_steps, 3), np.nan, dtype=np.float32)
    r = fitted.rollout(goal=goals, fields=("position", "acceleration"), out=(pos, acc))
    assert r.position is pos and r.acceleration is acc and r.velocity is None
    ref = fitted.rollout(goal=goals)
    _close(pos, ref.position, 1e-6)
    _close(acc, ref.acceleration, 1e-6)
    # a single field takes a bare array; reusing the buffer overwrites it
    r2 = fitted.rollout(goal=goals[::-1], fields=("position",), out=pos)
    assert r2.position is pos
    _close(pos, ref.position[::-1], 1e-6)
    # the batch member of a fields-only roll-out keeps None for the rest
    assert r[2].velocity is None and r[2].position.shape == (n_steps, 3) and len(r) == len(goals)


@pytest.mark.parametrize(
    "make_out, match",
    [
        (lambda s: np.empty(s[:-1] + (2,)), "shape"),
        (lambda s: np.empty(s, dtype=np.int64), "dtype"),
        (lambda s: np.empty(s, dtype=np.float16), "dtype"),
        (lambda s: np.empty(s[:1] + s[2:] + s[1:2]).swapaxes(1, 2), "C-contiguous"),
        (lambda s: np.broadcast_to(np.empty(s[1:]), s), "C-contiguous|read-only"),
        (lambda s: [np.empty(s), np.empty(s)], "one array per requested field"),
        (lambda s: [list(s)], "numpy array"),
    ],
)
def test_bad_out_is_refused_with_a_clear_message(fitted, make_out, match):
    goals = _batch_goals(fitted, n=3)
    shape = (3, fitted.rollout().n_steps, 3)
    with pytest.raises(ValidationError, match=match):
        fitted.rollout(goal=goals, fields=("position",), out=make_out(shape))


def test_out_refuses_a_dtype_other_than_asked_and_overlapping_buffers(fitted):
    goals = _batch_goals(fitted, n=3)
    shape = (3, fitted.rollout().n_steps, 3)
    with pytest.raises(ValidationError, match="computed in float32"):
        fitted.rollout(goal=goals, fields=("position",), dtype=np.float32, out=np.empty(shape))
    buf = np.empty(shape)
    with pytest.raises(ValidationError, match="overlap"):
        fitted.rollout(goal=goals, fields=("position", "velocity"), out=(buf, buf))
    ro = np.empty(shape)
    ro.setflags(write=False)
    with pytest.raises(ValidationError, match="read-only"):
        fitted.rollout(goal=goals, fields=("position",), out=ro)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fields": ("position", "jerk")}, "unknown"),
        ({"fields": ()}, "at least one"),
        ({"fields": ("position", "position")}, "twice"),
        ({"fields": 3}, "tuple of names"),
        ({"dtype": np.int32}, "dtype must be"),
        ({"dtype": "complex128"}, "dtype must be"),
    ],
)
def test_bad_fields_and_dtype_are_refused(fitted, kwargs, match):
    with pytest.raises(ValidationError, match=match):
        fitted.rollout(**kwargs)


def test_default_rollout_is_unchanged_by_the_new_options(fitted):
    # the historical call keeps its layout (transposed views of one product), all three fields
    r = fitted.rollout(goal=_batch_goals(fitted))
    assert r.position is not None and r.velocity is not None and r.acceleration is not None
    assert r.position.dtype == np.float64 and not r.position.flags.c_contiguous


@pytest.mark.parametrize("n_dims", [1, 3])
def test_fit_leaves_the_demo_untouched(n_dims):
    t = np.linspace(0.0, 1.0, 201)
    y = np.column_stack([np.sin(t + d) for d in range(n_dims)])
    before = y.copy()
    DMP(n_dims, n_basis=10).fit(t, y)
    np.testing.assert_array_equal(y, before)


def test_fields_refuse_batches_that_do_not_broadcast(fitted):
    with pytest.raises(ValidationError, match="do not broadcast"):
        fitted.rollout(start=np.zeros((2, 3)), goal=np.ones((3, 3)), fields=("position",))


# ------------------------------------------------------------- input-validation fixes


def _sine_demo(n: int = 5001) -> np.ndarray:
    return np.c_[np.sin(np.linspace(0.0, 1.0, n)), np.linspace(0.0, 1.0, n)]  # (n, 2)


def test_absolute_timestamps_and_float32_times_fit_like_times_from_zero():
    # uniform to the precision of their dtype: 1.7e9 s in float64 has a spacing of 2.4e-7 s
    # (2.4e-4 of a 1 ms step), float32 near 5 s one of 4.8e-7 s
    y = _sine_demo()
    ref = DMP(2).fit(np.arange(5001) * 0.001, y)
    for t in (1.7e9 + np.arange(5001) * 0.001, np.linspace(0, 5, 5001, dtype=np.float32)):
        d = DMP(2).fit(t, y)
        assert d.demo_duration_ == 5.0  # dt = duration / (n - 1), from t - t[0] in float64
        np.testing.assert_array_equal(d.weights_, ref.weights_)  # only duration and n enter the fit


def test_uniformity_refusal_names_the_float_precision_when_it_is_the_cause():
    y = _sine_demo()
    # float32 near 1000 s is resolved to 6e-5 s, 6 % of the step: too coarse to show uniformity
    coarse = np.linspace(1000.0, 1005.0, 5001).astype(np.float32)
    with pytest.raises(ValidationError, match=r"uniformly sampled.*float precision.*float64 and from 0"):
        DMP(2).fit(coarse, y)
    from dmpmanifold.errors import TimePrecisionWarning

    with pytest.warns(TimePrecisionWarning, match="stored only to about"):  # ... carrying their rounding
        DMP(2, method="forcing").fit(coarse, y)  # the forcing fit takes any increasing times
    # a genuine change of rate gets no such hint
    jump = np.r_[np.arange(2500) * 0.001, 2.5 + np.arange(2501) * 0.0011]
    with pytest.raises(ValidationError, match=r"uniformly sampled for method='trajectory': a step differs") as err:
        DMP(2).fit(jump, y)
    assert "float precision" not in str(err.value)


def _forcing_error(t: np.ndarray, y: np.ndarray, ref: np.ndarray, n_basis: int = 30) -> float:
    """max |w - ref| / max |ref| of a forcing fit to ``(t, y)``."""
    w = DMP(y.shape[1], n_basis, method="forcing").fit(t, y).weights_
    return float(np.abs(w - ref).max() / np.abs(ref).max())


def test_forcing_fit_of_absolute_timestamps_equals_the_fit_from_zero():
    # the forcing fit differentiates the times: stored at 1.7e9 s their steps jitter by the
    # float spacing 2.4e-7 s (2.4e-4 of a step), which gave weights 8e-8 (largest) to 5e-4
    # (some weight) off the same demo timed from 0; float32 times from 0: 1e-6
    t0, y = minimum_jerk_arc()
    ref = DMP(3, method="forcing").fit(t0, y).weights_
    for t in (1.7e9 + t0, 1.7e9 + 0.123456789 + t0, t0.astype(np.float32)):
        assert _forcing_error(t, y, ref) <= 1e-12
    # with given derivatives only the phase sees the times: it is the one of the grid too
    _, _, v, a = minimum_jerk_arc(return_derivatives=True)
    exact = DMP(3, method="forcing").fit(t0, y, v, a).weights_
    np.testing.assert_allclose(DMP(3, method="forcing").fit(1.7e9 + t0, y, v, a).weights_, exact,
                               rtol=0, atol=1e-12 * np.abs(exact).max())


_SHORT_DEMO = minimum_jerk_arc(duration=2.0, dt=0.002)  # 1001 samples: quick fits
_SHORT_REF = DMP(3, 30, method="forcing").fit(*_SHORT_DEMO).weights_


@settings(max_examples=40, deadline=None)
@given(offset=st.one_of(st.floats(-4e9, 4e9), st.sampled_from([1.7e9, -1.7e9, 3.9e9, 1e-300, -1.0, -2.0])))
def test_forcing_fit_is_invariant_to_shifting_the_times(offset):
    # Property: shifting uniform times by any offset leaves the forcing weights those of the
    # times from 0 to the round-off of the fit itself (measured <= 5e-11 of the largest
    # weight: a last-bit change of the times moves the twice-differenced demo by ~1e-13).
    # Before the snap to the grid the error grew as the offset's float spacing over the step
    # (eps |offset| / dt): 2e-9 at 2.6e5 s, 6e-8 at 4.4e6 s, 1.4e-5 at 2.6e9 s.
    t0, y = _SHORT_DEMO
    assert _forcing_error(t0 + offset, y, _SHORT_REF) <= 1e-9


@settings(max_examples=60, deadline=None)
@given(steps=arrays(np.float64, st.integers(1, 40), elements=st.floats(1e-6, 1e3)), uniform=st.booleans())
def test_times_from_zero_in_float64_are_used_as_they_are(steps, uniform):
    # Property: float64 times that start at 0 (uniform or not) are never replaced by a grid,
    # so the fits of such demos are what they always were, to the bit
    from dmpmanifold.dmp.dmp import demo_times_from_zero

    if uniform:
        steps = np.full_like(steps, steps[0])
    t = np.r_[0.0, np.cumsum(steps)]
    d = t[1:] - t[:-1]
    if not d.min() > 0.0:  # a step lost to rounding next to a huge time: not a valid demo
        return
    out = demo_times_from_zero(t, t, float(d.min()), float(d.max()))
    assert out.tobytes() == (t - t[0]).tobytes() and out is not t


def test_absolute_times_snap_to_the_grid_only_when_uniform_to_their_precision():
    from dmpmanifold.dmp.dmp import demo_times_from_zero

    def times_from_zero(times):
        t = np.asarray(times, dtype=np.float64)  # as fit converts them; the dtype is read off times
        d = t[1:] - t[:-1]
        return demo_times_from_zero(times, t, float(d.min()), float(d.max()))

    grid = np.linspace(0.0, 5.0, 5001)
    t = 1.7e9 + np.arange(5001) * 0.001  # steps 1 ms +- 2.4e-7 s: rounding alone
    np.testing.assert_array_equal(times_from_zero(t), grid)
    np.testing.assert_array_equal(times_from_zero(grid.astype(np.float32)), grid)  # 4.8e-7 s near 5 s
    # real jitter (1e-5 s, 40 float spacings) is the demo's: kept, measured from t[0]
    jitter = t + np.random.default_rng(0).uniform(-1e-5, 1e-5, t.shape)
    np.testing.assert_array_equal(times_from_zero(jitter), jitter - jitter[0])
    # a change of rate likewise
    jump = 1.7e9 + np.r_[np.arange(2500) * 0.001, 2.5 + np.arange(2501) * 0.0011]
    np.testing.assert_array_equal(times_from_zero(jump), jump - jump[0])


def test_forcing_fit_warns_when_the_rounding_of_the_times_enters_the_weights():
    # float32 times at 1000 s are stored to 6e-5 s, 6 % of a 1 ms step: too coarse to show the
    # demo uniform (no grid to snap to), so the finite differences carry their rounding; the
    # weights were 9e-4 of the largest (one 2.6 % of itself) off the fit timed from 0, silently
    import warnings

    from dmpmanifold.errors import TimePrecisionWarning

    t0, y, v, a = minimum_jerk_arc(return_derivatives=True)
    t32 = (1000.0 + np.arange(5001) * 1e-3).astype(np.float32)
    ref = DMP(3, method="forcing").fit(t0, y).weights_
    with pytest.warns(TimePrecisionWarning, match=r"^times \(float32, 1000 s to 1005 s\) are stored only to about "
                                                  r"0.00012 s, 0.12 of their smallest step 0.000977 s \(more than "
                                                  r"0.001\): .*pass the times from 0 in float64") as record:
        w = DMP(3, method="forcing").fit(t32, y).weights_
    assert len(record) == 1 and record[0].filename == __file__  # at the caller's line
    assert np.abs(w - ref).max() > 5e-4 * np.abs(ref).max()  # the imprecision it warns of
    with pytest.warns(TimePrecisionWarning):  # one derivative differentiated still sees the times
        DMP(3, method="forcing").fit(t32, y, v)
    # the same path, for an orientation track
    from dmpmanifold.dmp.orientation import OrientationDMP

    ang = np.linspace(0.0, 1.0, t32.size)
    q = np.column_stack([np.cos(ang / 2), np.sin(ang / 2), np.zeros_like(ang), np.zeros_like(ang)])
    with pytest.warns(TimePrecisionWarning, match=r"^times \(float32, 1000 s to 1005 s\)") as record:
        OrientationDMP().fit(t32, q)
    assert len(record) == 1 and record[0].filename == __file__
    # silent where the times are precise enough, or snapped to their grid, or not differentiated
    rng = np.random.default_rng(0)
    jitter = t0 + rng.uniform(-1e-5, 1e-5, t0.shape)  # 1.7e9 s: rounding 3.8e-4 of a step
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for t in (t0, t0.astype(np.float32), 1.7e9 + t0, 1.7e9 + jitter, (100.0 + t0).astype(np.float32)):
            DMP(3, method="forcing").fit(t, y)
        DMP(3, method="forcing").fit(t32, y, v, a)  # given both derivatives only the phase sees the times
        OrientationDMP().fit(t0, q)


@pytest.mark.parametrize("kwargs, name", [({"K": 10**400}, "K"), ({"tau": 10**400}, "tau"),
                                          ({"D": -(10**400)}, "D"), ({"K": 10**5000}, "K")])
def test_huge_python_ints_are_refused_not_overflowed(kwargs, name):
    with pytest.raises(ValidationError, match=rf"{name} must be a finite number.*too large for a float"):
        DMP(1, **kwargs)


def test_huge_python_ints_in_a_demo_are_refused():
    t = np.arange(50.0)
    with pytest.raises(ValidationError, match=r"positions holds 1000.*too large for a float"):
        DMP(1, n_basis=10).fit(t, [[10**400]] * 50)
    with pytest.raises(ValidationError, match=r"times holds 1000.*too large for a float"):
        DMP(1, n_basis=10).fit([0.0] * 49 + [10**400], np.zeros((50, 1)))
    # exact Python ints that fit a float still work, as before
    d = DMP(1, n_basis=10).fit(list(range(50)), [[k] for k in range(50)])
    np.testing.assert_array_equal(d.weights_, DMP(1, n_basis=10).fit(t, t[:, None]).weights_)


@pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")
def test_out_refuses_array_subclasses_that_change_the_products(fitted):
    ref = fitted.rollout(fields=["position"]).position
    with pytest.raises(ValidationError, match=r"out for 'position' must be a plain numpy.ndarray.*MaskedArray"):
        fitted.rollout(fields=["position"], out=np.ma.zeros(ref.shape))
    # np.matrix already received the plain array's numbers: it stays accepted
    m = np.matrix(np.zeros(ref.shape))
    assert fitted.rollout(fields=["position"], out=m).position is m
    np.testing.assert_array_equal(np.asarray(m), ref)


def test_save_refuses_what_load_would_refuse(tmp_path):
    d = DMP(2, n_basis=10)
    d.weights_ = np.zeros((3, 10))
    with pytest.raises(ValidationError, match=r"array 'weights' has shape \(3, 10\), expected \(2, 10\).*not saved"):
        d.save(tmp_path / "m")
    assert not (tmp_path / "m").exists()  # nothing written
    d.weights_ = np.zeros((2, 10))
    d.start_ = np.zeros(2)  # "fitted" without goal_ and demo_duration_
    with pytest.raises(ValidationError, match="demo_duration.*not saved"):
        d.save(tmp_path / "m")
    assert not (tmp_path / "m").exists()
    d.goal_, d.demo_duration_ = np.ones(2), 1.0
    d.save(tmp_path / "m")
    back = DMP.load(tmp_path / "m")
    np.testing.assert_array_equal(back.goal_, d.goal_)
