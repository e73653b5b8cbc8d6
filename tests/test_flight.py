"""Flight models against hand-derived physics and a high-accuracy reference."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from dmpmanifold.tasks.throw.constants import GRAVITY_MPS2, LANDING_HEIGHT_M
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.flight import (
    _drag_landing_one,
    attenuation_factor,
    ballistic_landing,
    drag_constant_per_kg,
    drag_landing,
    land_one,
)

G = GRAVITY_MPS2


def test_ballistic_horizontal_release_hand_derived():
    # released horizontally at 1 m/s from z = 1.026 m: falls 1.0 m to the landing plane,
    # t = sqrt(2 * 1.0 / g), x = 1.0 * t.
    p = np.array([[0.5, 0.0, LANDING_HEIGHT_M + 1.0]])
    v = np.array([[1.0, 0.0, 0.0]])
    land = ballistic_landing(p, v)
    t = np.sqrt(2.0 / G)
    assert land.time_s[0] == pytest.approx(t, rel=1e-12)
    np.testing.assert_allclose(land.position_m[0], [0.5 + t, 0.0, LANDING_HEIGHT_M], rtol=1e-12)
    np.testing.assert_allclose(land.velocity_mps[0], [1.0, 0.0, -G * t], rtol=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    z0=st.floats(0.1, 2.0), vx=st.floats(-3, 3), vy=st.floats(-3, 3), vz=st.floats(-2, 3)
)
def test_ballistic_lands_on_the_plane_and_conserves_energy(z0, vx, vy, vz):
    p = np.array([[0.3, -0.2, z0]])
    v = np.array([[vx, vy, vz]])
    land = ballistic_landing(p, v)
    t = land.time_s[0]
    assert t >= 0
    z_at_t = z0 + vz * t - 0.5 * G * t * t
    assert z_at_t == pytest.approx(LANDING_HEIGHT_M, abs=1e-9)
    e0 = 0.5 * (vx * vx + vy * vy + vz * vz) + G * z0
    e1 = 0.5 * np.sum(land.velocity_mps[0] ** 2) + G * LANDING_HEIGHT_M
    assert e1 == pytest.approx(e0, rel=1e-9, abs=1e-9)


def test_attenuation_factor_is_eq6():
    R = np.array([0.5, 0.6, 0.7])
    beta = np.deg2rad([-45.0, 0.0, 30.0])
    f = attenuation_factor(R, beta, R_max_m=0.7, c_w_m=0.020)
    expected = (1 + np.exp(-(0.7 - R) / 0.020)) * (1 + np.cos(beta))
    np.testing.assert_allclose(f, expected, rtol=1e-15)
    assert f[2] == pytest.approx(2 * (1 + np.cos(np.deg2rad(30))))


def test_attenuation_refuses_beta_beyond_90_deg():
    with pytest.raises(ValueError, match="beta"):
        attenuation_factor(np.array([0.6]), np.array([np.pi / 2]), 0.7)


def test_drag_matches_high_accuracy_reference():
    k = drag_constant_per_kg()
    p0 = np.array([0.45, 0.1, 0.9])
    v0 = np.array([1.5, 0.3, 1.2])
    t_ref, p_ref, _ = _tight_drag_landing(p0, v0, k)
    ours = drag_landing(p0[None], v0[None])
    assert ours.time_s[0] == pytest.approx(t_ref, abs=1e-9)
    np.testing.assert_allclose(ours.position_m[0], p_ref, atol=1e-8)


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0])
def test_drag_changes_the_range_well_under_one_percent(speed):
    d = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4)])
    p = np.array([[0.5, 0.0, 0.8]])
    v = speed * d[None]
    r_vac = np.linalg.norm(ballistic_landing(p, v).position_m[0, :2])
    r_air = np.linalg.norm(drag_landing(p, v).position_m[0, :2])
    change = (r_vac - r_air) / r_vac
    assert 0 < change < 0.005


def test_release_below_the_floor_is_refused():
    with pytest.raises(ValueError, match="below the landing plane"):
        ballistic_landing(np.array([[0, 0, 0.0]]), np.array([[1.0, 0, 0]]))


# ----------------------------------------------------------------------------- fast drag flight

LANDING_TOL_M = 1e-5  # the contract: 0.01 mm from a tight solve_ivp


def _tight_drag_landing(p0: np.ndarray, v0: np.ndarray, k: float) -> tuple[float, np.ndarray, np.ndarray]:
    def rhs(_, s):
        v = s[3:]
        a = -k * np.linalg.norm(v) * v
        a[2] -= G
        return np.concatenate([v, a])

    def hit(_, s):
        return s[2] - LANDING_HEIGHT_M

    hit.terminal, hit.direction = True, -1
    sol = solve_ivp(rhs, (0, 10), np.concatenate([p0, v0]), method="DOP853", events=hit, rtol=1e-12, atol=1e-13)
    return sol.t_events[0][0], sol.y_events[0][0][:3], sol.y_events[0][0][3:]


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(-1.0, 1.0), y=st.floats(-1.0, 1.0), z=st.floats(LANDING_HEIGHT_M + 0.05, 2.0),
    speed=st.floats(0.0, 6.0), elevation=st.floats(-1.5, 1.5), azimuth=st.floats(-np.pi, np.pi),
)
def test_drag_landing_equals_a_tight_solve_ivp(x, y, z, speed, elevation, azimuth):
    k = drag_constant_per_kg()
    p0 = np.array([x, y, z])
    v0 = speed * np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    t_ref, p_ref, v_ref = _tight_drag_landing(p0, v0, k)
    ours = drag_landing(p0[None], v0[None])
    assert np.linalg.norm(ours.position_m[0] - p_ref) <= LANDING_TOL_M
    assert abs(ours.time_s[0] - t_ref) <= 1e-6
    np.testing.assert_allclose(ours.velocity_mps[0], v_ref, atol=1e-5)


def test_drag_landing_at_the_meta_box_corners_equals_a_tight_solve_ivp():
    import itertools

    from dmpmanifold.tasks.throw.throw import default_task, endpoint_position

    task = default_task()
    box = task.config.box
    corners = np.array(list(itertools.product(box["R_m"], np.deg2rad(box["beta_deg"]), box["h_m"])))  # (8, 3)
    rng = np.random.default_rng(7)
    inside = np.column_stack([rng.uniform(*box["R_m"], 12), np.deg2rad(rng.uniform(*box["beta_deg"], 12)),
                              rng.uniform(*box["h_m"], 12)])
    meta = np.vstack([corners, inside])
    rel = task.release_from_transforms(task.transforms_to(endpoint_position(meta[:, 0], meta[:, 1], meta[:, 2])))
    ours = drag_landing(rel.position_m, rel.velocity_mps)
    k = drag_constant_per_kg()
    for i in range(len(meta)):
        _, p_ref, _ = _tight_drag_landing(rel.position_m[i], rel.velocity_mps[i], k)
        assert np.linalg.norm(ours.position_m[i] - p_ref) <= LANDING_TOL_M, f"throw {i} (meta {meta[i]})"


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 40))
def test_a_throw_lands_the_same_alone_and_in_any_batch(seed, n):
    # each throw has its own step: its landing cannot depend on its batch neighbours
    rng = np.random.default_rng(seed)
    p = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(0.1, 2.0, n)])
    v = rng.uniform(-4, 4, (n, 3))
    batch = drag_landing(p, v)
    i = int(rng.integers(n))
    alone = drag_landing(p[i : i + 1], v[i : i + 1])
    np.testing.assert_array_equal(alone.position_m[0], batch.position_m[i])
    np.testing.assert_array_equal(alone.time_s[0], batch.time_s[i])


@settings(max_examples=30, deadline=None)
@given(z0=st.floats(LANDING_HEIGHT_M, 2.0), vx=st.floats(-3, 3), vy=st.floats(-3, 3), vz=st.floats(-3, 3))
def test_drag_integrator_without_drag_is_the_closed_form_flight(z0, vx, vy, vz):
    p = np.array([[0.3, -0.2, z0]])
    v = np.array([[vx, vy, vz]])
    vac = ballistic_landing(p, v)
    ours = drag_landing(p, v, k_per_kg=0.0)
    # RK4 and the Hermite interpolant are exact for the gravity parabola: round-off only
    np.testing.assert_allclose(ours.position_m, vac.position_m, atol=1e-9)
    np.testing.assert_allclose(ours.time_s, vac.time_s, atol=1e-9)


def test_drag_landing_refuses_a_flight_longer_than_max_time():
    with pytest.raises(ValueError, match="did not land within max_time_s"):
        drag_landing(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 50.0]]), np.zeros((2, 3)), max_time_s=1.0)


def test_drag_landing_of_no_throws_is_empty():
    land = drag_landing(np.zeros((0, 3)), np.zeros((0, 3)))
    assert land.position_m.shape == (0, 3) and land.time_s.shape == (0,)


def test_one_throw_on_floats_lands_where_the_batched_integrator_lands_bit_for_bit():
    """The run-time path of one drag throw (Python floats) repeats the batched RK4 steps, the
    crossing root and the interpolant operation for operation."""
    rng = np.random.default_rng(4)
    n = 400
    p = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(LANDING_HEIGHT_M, 1.5, n)])
    v = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-3, 6, n)])
    p[:3, 2] = LANDING_HEIGHT_M  # on the plane, moving down, level and up
    v[:3, 2] = [-1.0, 0.0, 1.0]
    batch = drag_landing(p, v).position_m
    k = drag_constant_per_kg()
    one = np.array([_drag_landing_one(tuple(pi), tuple(vi), k) for pi, vi in zip(p.tolist(), v.tolist())])
    np.testing.assert_array_equal(one, batch)
    # land_one's drag models take that path
    _, q = land_one("drag", tuple(p[5]), tuple(v[5]), 0.6, 0.0, 0.7)
    np.testing.assert_array_equal(q, batch[5])


def test_one_throw_still_in_the_air_or_too_fast_is_refused_by_name():
    with pytest.raises(ValidationError, match="did not land within max_time_s"):
        _drag_landing_one((0.0, 0.0, 1.0), (0.0, 0.0, 200.0), drag_constant_per_kg(), max_time_s=0.5)
    with pytest.raises(ValidationError, match="release velocity"):  # beyond the supported magnitude
        land_one("drag", (0.0, 0.0, 1.0), (1e7, 0.0, 0.0), 0.6, 0.0, 0.7)
