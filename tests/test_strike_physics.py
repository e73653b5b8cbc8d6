"""The strike task's forward model against independent calculations.

- the slide against a numerical integration of the friction ODE (scipy solve_ivp, an event
  at speed ~0, events at the table edges);
- the impact against a numerically integrated spring-dashpot contact whose restitution is
  known in closed form, and against momentum/energy bookkeeping and the textbook limits;
- properties (hypothesis): distance ~ v^2, direction kept, rotation/translation invariance,
  the inverse helper round-trips;
- the DMP time scaling V ~ 1/tau on a real dmpmanifold.dmp.DMP roll-out;
- bad inputs raise ValidationError naming the argument.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from conftest import load_benchmark
from dmpmanifold.dmp import DMP, minimum_jerk_arc
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.strike import (
    StrikeParams,
    impact_velocities,
    slide,
    strike_outcome,
    strike_velocity_for_target,
    striker_centre_at_impact,
    task_parameters,
    tau_for_tool_speed,
    tool_speed_for_distance,
    tool_speed_for_tau,
)
from dmpmanifold.tasks.strike import constants as C

UNBOUNDED = StrikeParams(table_x_m=None, table_y_m=None)


# the references (integrations and draws) live in the benchmark that prints what these
# tests bound (``bench_strike.py --physics``)
_REF = load_benchmark("bench_strike")
random_strikes, integrate_slide, integrate_contact = _REF.random_strikes, _REF.integrate_slide, _REF.integrate_contact


# ----------------------------------------------------------------------------- the slide
def test_rest_points_match_numerical_integration():
    p = UNBOUNDED  # every slide to its end (the table test below checks the edges)
    p0, v = random_strikes(100, seed=3)
    res = strike_outcome(p0, v, p)
    errs, terrs = _REF.slide_differences(p0, res, p)
    assert len(errs) == len(terrs) == 100
    assert max(errs) < 1e-6, max(errs)
    assert max(terrs) < 1e-6, max(terrs)


def test_slide_function_matches_integration_and_zero_speed_stays():
    rest, d, t = slide([[0.2, -0.1], [1.0, 1.0]], [[0.6, -0.8], [0.0, 0.0]], UNBOUNDED)
    ref, t_ref, _ = integrate_slide(np.array([0.2, -0.1]), np.array([0.6, -0.8]), UNBOUNDED.mu_k * UNBOUNDED.gravity_mps2)
    assert np.linalg.norm(rest[0] - ref) < 1e-6 and abs(t[0] - t_ref) < 1e-6
    assert d[0] == pytest.approx(1.0 / (2 * UNBOUNDED.deceleration_mps2), rel=1e-12)
    np.testing.assert_array_equal(rest[1], [1.0, 1.0])
    assert d[1] == 0.0 and t[1] == 0.0


def test_table_edge_flag_matches_integration_with_edge_events():
    p = StrikeParams()
    rng = np.random.default_rng(11)
    n = 40
    p0 = np.column_stack([rng.uniform(0.4, 2.9, n), rng.uniform(-0.7, 0.7, n)])  # (n, 2)
    ang = rng.uniform(-math.pi, math.pi, n)
    v = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(0.5, 2.5, n)[:, None]  # (n, 2)
    res = strike_outcome(p0, v, p)
    assert 5 < int((~res.on_table).sum()) < n - 5  # the draw exercises both outcomes
    for i in range(n):
        v0 = res.puck_speed_mps[i] * np.array([math.cos(res.direction_rad[i]), math.sin(res.direction_rad[i])])
        _, _, left = integrate_slide(p0[i], v0, p.mu_k * p.gravity_mps2, (p.table_x_m, p.table_y_m))
        assert left == (not res.on_table[i]), i
    assert np.isnan(res.rest_point_m[~res.on_table]).all()
    assert np.isfinite(res.rest_point_m[res.on_table]).all()
    assert np.isfinite(res.free_rest_point_m).all()
    d, phi = res.task_parameters()
    assert np.isnan(d[~res.on_table]).all() and np.isfinite(phi[res.on_table]).all()


def test_closed_form_values():
    # V = 1 m/s central strike, e = 0.5, M = inf: v = 1.5 m/s, d = 2.25 / (2 * 0.25 * 9.80665)
    res = strike_outcome([[0.8, 0.0]], [[1.0, 0.0, 0.0]])
    assert res.puck_speed_mps[0] == pytest.approx(1.5, rel=1e-15)
    assert res.slide_distance_m[0] == pytest.approx(2.25 / (2 * 0.25 * 9.80665), rel=1e-14)
    assert res.slide_time_s[0] == pytest.approx(1.5 / (0.25 * 9.80665), rel=1e-14)
    np.testing.assert_allclose(res.rest_point_m[0], [0.8 + res.slide_distance_m[0], 0.0], atol=1e-15)


# ----------------------------------------------------------------------------- the impact
@pytest.mark.parametrize("e", [0.3, 0.5, 0.8, 1.0])
@pytest.mark.parametrize("M", [0.5, 5.0, math.inf])
def test_impact_matches_spring_dashpot_contact(e, M):
    p = StrikeParams(restitution=e, striker_mass_kg=M)
    V = 1.2
    puck, striker = impact_velocities([V], p)
    puck_ref, striker_ref = integrate_contact(V, M, p.puck_mass_kg, e)
    assert puck[0] == pytest.approx(puck_ref, rel=1e-6)
    assert striker[0] == pytest.approx(striker_ref, rel=1e-6)


@pytest.mark.parametrize("e", [0.0, 0.25, 0.5, 0.75, 1.0])
@pytest.mark.parametrize("M", [0.05, 0.163, 1.0, 30.0])
def test_impact_momentum_and_energy_bookkeeping(e, M):
    p = StrikeParams(restitution=e, striker_mass_kg=M)
    m = p.puck_mass_kg
    V = np.array([0.1, 0.7, 2.0])  # (3,)
    v, V_after = impact_velocities(V, p)
    np.testing.assert_allclose(M * V, M * V_after + m * v, rtol=1e-14)  # momentum
    np.testing.assert_allclose(v - V_after, e * V, rtol=1e-12, atol=1e-15)  # Newton's law
    ke_before = 0.5 * M * V**2
    ke_after = 0.5 * M * V_after**2 + 0.5 * m * v**2
    assert np.all(ke_after <= ke_before * (1 + 1e-14))  # energy never increases
    np.testing.assert_allclose(ke_before - ke_after, 0.5 * (1 - e**2) * M * m / (M + m) * V**2, rtol=1e-9, atol=1e-15)


def test_impact_limits():
    V = np.array([0.5, 1.0, 1.5])
    # e = 1, M >> m: v -> 2 V (elastic bounce off a wall moving at V)
    v, _ = impact_velocities(V, StrikeParams(restitution=1.0, striker_mass_kg=1e9))
    np.testing.assert_allclose(v, 2 * V, rtol=1e-9)
    v, after = impact_velocities(V, StrikeParams(restitution=1.0))  # M = inf
    np.testing.assert_array_equal(v, 2 * V)
    np.testing.assert_array_equal(after, V)
    # e = 0, M = inf: the puck moves off with the striker
    v, _ = impact_velocities(V, StrikeParams(restitution=0.0))
    np.testing.assert_array_equal(v, V)
    # equal masses, e = 1: the striker stops, the puck takes all (Newton's cradle)
    m = C.PUCK_MASS_KG
    v, after = impact_velocities(V, StrikeParams(restitution=1.0, striker_mass_kg=m))
    np.testing.assert_allclose(v, V, rtol=1e-14)
    np.testing.assert_allclose(after, 0.0, atol=1e-15)
    # infinite-mass energy bookkeeping in the striker's frame: the relative speed shrinks by e
    for e in (0.0, 0.4, 1.0):
        v, after = impact_velocities(V, StrikeParams(restitution=e))
        assert np.all(np.abs(v - after) <= np.abs(V) + 1e-15)


def test_off_centre_strike_transfers_only_the_normal_component():
    p = UNBOUNDED
    res = strike_outcome([[0.0, 0.0]], [[1.0, 0.5]], p, line_of_centres=[[2.0, 0.0]])
    assert res.tool_normal_speed_mps[0] == pytest.approx(1.0)
    assert res.puck_speed_mps[0] == pytest.approx(p.speed_gain * 1.0)
    assert res.direction_rad[0] == 0.0
    assert res.rest_point_m[0, 1] == 0.0
    # a line of centres at 60 deg to the tool velocity: V_n = |V| cos 60
    u = np.array([[math.cos(math.radians(60)), math.sin(math.radians(60))]])
    res = strike_outcome([[0.0, 0.0]], [[2.0, 0.0]], p, line_of_centres=u)
    assert res.tool_normal_speed_mps[0] == pytest.approx(1.0, rel=1e-12)
    assert res.direction_rad[0] == pytest.approx(math.radians(60), rel=1e-12)


def test_vertical_tool_velocity_is_ignored():
    a = strike_outcome([[0.8, 0.1]], [[0.9, 0.2, 0.0]])
    b = strike_outcome([[0.8, 0.1]], [[0.9, 0.2, -0.7]])
    c = strike_outcome([[0.8, 0.1]], [[0.9, 0.2]])
    np.testing.assert_array_equal(a.rest_point_m, b.rest_point_m)
    np.testing.assert_array_equal(a.rest_point_m, c.rest_point_m)


# ----------------------------------------------------------------------------- properties
speeds = st.floats(0.05, 3.0)
angles = st.floats(-math.pi, math.pi)
coords = st.floats(-2.0, 2.0)
restitutions = st.floats(0.0, 1.0)
frictions = st.floats(0.02, 1.0)
masses = st.one_of(st.just(math.inf), st.floats(0.05, 100.0))


@settings(max_examples=60, deadline=None)
@given(speeds, st.floats(0.1, 10.0), angles, restitutions, frictions, masses)
def test_distance_scales_as_speed_squared(v, k, psi, e, mu, M):
    p = StrikeParams(restitution=e, mu_k=mu, striker_mass_kg=M, table_x_m=None, table_y_m=None)
    u = np.array([[math.cos(psi), math.sin(psi)]])
    a = strike_outcome([[0.0, 0.0]], v * u, p)
    b = strike_outcome([[0.0, 0.0]], k * v * u, p)
    assert b.slide_distance_m[0] == pytest.approx(k**2 * a.slide_distance_m[0], rel=1e-12)
    assert b.slide_time_s[0] == pytest.approx(k * a.slide_time_s[0], rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(speeds, angles, coords, coords, restitutions)
@example(v=1.0, psi=-math.pi, x=0.0, y=1.0, e=0.0)  # found by hypothesis: atan2 says pi, the model -pi
def test_direction_is_preserved(v, psi, x, y, e):
    p = StrikeParams(restitution=e, table_x_m=None, table_y_m=None)
    res = strike_outcome([[x, y]], [[v * math.cos(psi), v * math.sin(psi), 0.3]], p)
    assert math.cos(res.direction_rad[0] - psi) == pytest.approx(1.0, abs=1e-12)
    step = res.rest_point_m[0] - [x, y]
    # the same direction: equal angles modulo 2 pi (pi and -pi are one direction)
    assert abs(math.remainder(math.atan2(step[1], step[0]) - res.direction_rad[0], 2 * math.pi)) <= 1e-9
    assert np.hypot(*step) == pytest.approx(res.slide_distance_m[0], rel=1e-9, abs=1e-15)


@settings(max_examples=60, deadline=None)
@given(speeds, angles, coords, coords, angles, coords, coords)
def test_invariant_under_rotation_and_translation(v, psi, x, y, theta, tx, ty):
    p = UNBOUNDED
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    t = np.array([tx, ty])
    p0 = np.array([[x, y]])
    vel = np.array([[v * math.cos(psi), v * math.sin(psi)]])
    a = strike_outcome(p0, vel, p)
    b = strike_outcome(p0 @ R.T + t, vel @ R.T, p)  # the whole set-up rotated, then moved
    np.testing.assert_allclose(b.rest_point_m, a.rest_point_m @ R.T + t, atol=1e-12)
    assert b.slide_distance_m[0] == pytest.approx(a.slide_distance_m[0], rel=1e-12)
    assert math.cos(b.direction_rad[0] - (a.direction_rad[0] + theta)) == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(coords, coords, st.floats(0.01, 2.0), angles, restitutions, frictions, masses)
def test_inverse_round_trip(x, y, d, phi, e, mu, M):
    p = StrikeParams(restitution=e, mu_k=mu, striker_mass_kg=M, table_x_m=None, table_y_m=None)
    target = np.array([[x + d * math.cos(phi), y + d * math.sin(phi)]])
    vel = strike_velocity_for_target([[x, y]], target, p)
    res = strike_outcome([[x, y]], vel, p)
    np.testing.assert_allclose(res.rest_point_m, target, atol=1e-12)
    assert tool_speed_for_distance([d], p)[0] == pytest.approx(np.hypot(*vel[0]), rel=1e-12)


def test_task_parameters_distance_and_bearing():
    d, phi = task_parameters([[1.0, 1.0], [0.0, -2.0], [np.nan, np.nan]], origin_m=[0.0, 0.0])
    np.testing.assert_allclose(d[:2], [math.sqrt(2), 2.0])
    np.testing.assert_allclose(phi[:2], [math.pi / 4, -math.pi / 2])
    assert np.isnan(d[2]) and np.isnan(phi[2])
    d, phi = task_parameters([[1.5, 0.5]], origin_m=[0.5, 0.5])
    assert d[0] == pytest.approx(1.0) and phi[0] == pytest.approx(0.0)


def test_striker_centre_sits_on_the_line_of_centres():
    c = striker_centre_at_impact([[0.8, 0.0]], [0.0, math.pi / 2], striker_radius_m=0.02)
    r = C.PUCK_RADIUS_M + 0.02
    np.testing.assert_allclose(c, [[0.8 - r, 0.0], [0.8, -r]], atol=1e-15)


# ----------------------------------------------------------------------------- tau scaling
def test_tool_speed_scales_as_one_over_tau_on_a_dmp_rollout():
    # a 1-s 3-D reach, fitted, replayed at tau and 2 tau: the same path, half the speed
    t, x = minimum_jerk_arc(duration=1.0, dt=0.001)
    dmp = DMP(3, n_basis=30).fit(t, x)
    fast = dmp.rollout(tau=1.0, dt=0.001)
    slow = dmp.rollout(tau=2.0, dt=0.001)
    peak_fast = np.linalg.norm(fast.velocity, axis=1).max()
    peak_slow = np.linalg.norm(slow.velocity, axis=1).max()
    assert peak_fast / peak_slow == pytest.approx(2.0, rel=1e-4)
    assert tool_speed_for_tau([2.0], peak_fast, 1.0)[0] == pytest.approx(peak_slow, rel=1e-4)
    # and the time axis is what scales: x(t; 2 tau) = x(t / 2; tau)
    np.testing.assert_allclose(slow.position[::2], fast.position, atol=1e-6)
    assert tau_for_tool_speed([peak_slow], peak_fast, 1.0)[0] == pytest.approx(2.0, rel=1e-4)


def test_tau_helpers_are_inverse():
    tau = np.array([0.5, 1.0, 1.7])
    v = tool_speed_for_tau(tau, 0.75, 1.0)
    np.testing.assert_allclose(v, 0.75 / tau)
    np.testing.assert_allclose(tau_for_tool_speed(v, 0.75, 1.0), tau)


# ----------------------------------------------------------------------------- batch and speed
def test_batch_equals_one_by_one_and_takes_100000_strikes_at_once():
    p0, v = random_strikes(200, seed=5)
    batch = strike_outcome(p0, v)
    for i in (0, 57, 199):
        one = strike_outcome(p0[i:i + 1], v[i:i + 1])
        np.testing.assert_array_equal(one.rest_point_m[0], batch.rest_point_m[i])
    # not timed: a timed assertion is a flaky test on a shared machine (the strike's batch cost
    # is not in benchmarks/ yet; ~10 ms for 100,000 when this bound was written)
    p0, v = random_strikes(100_000, seed=6)
    res = strike_outcome(p0, v)
    assert np.all(np.isfinite(res.rest_point_m[res.on_table]))
    assert res.rest_point_m.shape == (100_000, 2) and res.on_table.shape == (100_000,)


def test_shared_impact_point_broadcasts():
    v = np.array([[1.0, 0.0], [0.5, 0.5]])
    a = strike_outcome([[0.8, 0.0]], v)
    b = strike_outcome([[0.8, 0.0], [0.8, 0.0]], v)
    np.testing.assert_array_equal(a.rest_point_m, b.rest_point_m)


def test_empty_batch():
    res = strike_outcome(np.zeros((0, 2)), np.zeros((0, 3)))
    assert res.rest_point_m.shape == (0, 2) and res.puck_speed_mps.shape == (0,)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, name", [
    ({"puck_mass_kg": -0.1}, "puck_mass_kg"),
    ({"puck_mass_kg": 0.0}, "puck_mass_kg"),
    ({"puck_mass_kg": float("nan")}, "puck_mass_kg"),
    ({"puck_radius_m": -0.01}, "puck_radius_m"),
    ({"restitution": -0.1}, "restitution"),
    ({"restitution": 1.2}, "restitution"),
    ({"restitution": float("nan")}, "restitution"),
    ({"mu_k": 0.0}, "mu_k"),
    ({"mu_k": -0.3}, "mu_k"),
    ({"mu_k": "0.3"}, "mu_k"),
    ({"striker_mass_kg": 0.0}, "striker_mass_kg"),
    ({"striker_mass_kg": -math.inf}, "striker_mass_kg"),
    ({"striker_mass_kg": float("nan")}, "striker_mass_kg"),
    ({"gravity_mps2": 0.0}, "gravity_mps2"),
    ({"table_x_m": (2.0, 1.0)}, "table_x_m"),
    ({"table_x_m": (0.0, float("nan"))}, "table_x_m"),
    ({"table_x_m": (0.0, 1.0, 2.0)}, "table_x_m"),
    ({"table_y_m": None}, "table_x_m and table_y_m"),
])
def test_bad_params(kwargs, name):
    with pytest.raises(ValidationError, match=name):
        StrikeParams(**kwargs)


@pytest.mark.parametrize("kwargs, message", [
    ({"mu_k": 25}, "mu_k = 25 is outside its plausible range (0, 3]; is it a percentage? 25 % is 0.25"),
    ({"puck_mass_kg": 163}, "puck_mass_kg = 163 kg is outside its plausible range [0.001, 10] kg; is it in g? "
                            "163 g is 0.163 kg"),
    ({"puck_radius_m": 38.1}, "puck_radius_m = 38.1 m is outside its plausible range [0.005, 0.2] m; is it in mm? "
                              "38.1 mm is 0.0381 m"),
    ({"gravity_mps2": 981}, "gravity_mps2 = 981 m/s^2 is outside its plausible range [1, 30] m/s^2"),
    ({"table_x_m": (300, 3040)}, "table_x_m[0] = 300 m is outside its plausible range [-50, 50] m; is it in mm? "
                                 "300 mm is 0.3 m"),
])
def test_a_value_in_another_unit_is_refused_with_its_unit(kwargs, message):
    # each ran: mu_k 25 slid the puck 1 % as far, 163 "kg" made the puck heavier than most strikers
    with pytest.raises(ValidationError) as info:
        StrikeParams(**kwargs)
    assert str(info.value) == message


@pytest.mark.parametrize("args, kwargs, name", [
    (([[np.nan, 0.0]], [[1.0, 0.0]]), {}, "impact_point_m"),
    (([[0.8, 0.0]], [[1.0, np.inf]]), {}, "tool_velocity_mps"),
    (([0.8, 0.0], [[1.0, 0.0]]), {}, "impact_point_m"),
    (([[0.8, 0.0, 0.0]], [[1.0, 0.0]]), {}, "impact_point_m"),
    (([[0.8, 0.0]], [[1.0, 0.0, 0.0, 0.0]]), {}, "tool_velocity_mps"),
    (([[0.8, 0.0]], [1.0, 0.0]), {}, "tool_velocity_mps"),
    (([[0.8, 0.0], [0.9, 0.0]], [[1.0, 0.0]] * 3), {}, "impact_point_m"),
    (([[0.8, 0.0]], [[0.0, 0.0, 1.0]]), {}, "no horizontal speed"),
    (([[0.8, 0.0]], [["1", 0.0]]), {}, "tool_velocity_mps"),
    (([[-5.0, 0.0]], [[1.0, 0.0]]), {}, "off the table"),
    (([[0.8, 0.0]], [[-1.0, 0.0]]), {"line_of_centres": [[1.0, 0.0]]}, "towards the puck"),
    (([[0.8, 0.0]], [[1.0, 0.0]]), {"line_of_centres": [[0.0, 0.0]]}, "line_of_centres"),
    (([[0.8, 0.0]], [[1.0, 0.0]]), {"line_of_centres": [[1.0, 0.0], [1.0, 0.0]]}, "line_of_centres"),
    (([[0.8, 0.0]], [[1.0, 0.0]]), {"params": "default"}, "params"),
])
def test_bad_strike_inputs(args, kwargs, name):
    with pytest.raises(ValidationError, match=name):
        strike_outcome(*args, **kwargs)


def test_bad_helper_inputs():
    with pytest.raises(ValidationError, match="slide_distance_m"):
        tool_speed_for_distance([-0.1])
    with pytest.raises(ValidationError, match="slide_distance_m"):
        tool_speed_for_distance([[0.1]])
    with pytest.raises(ValidationError, match="tool_normal_speed_mps"):
        impact_velocities([-1.0])
    with pytest.raises(ValidationError, match="tau_s"):
        tool_speed_for_tau([0.0], 1.0, 1.0)
    with pytest.raises(ValidationError, match="v_typ_mps"):
        tool_speed_for_tau([1.0], -1.0, 1.0)
    with pytest.raises(ValidationError, match="tau_typ_s"):
        tau_for_tool_speed([1.0], 1.0, float("nan"))
    with pytest.raises(ValidationError, match="tool_speed_mps"):
        tau_for_tool_speed([0.0], 1.0, 1.0)
    with pytest.raises(ValidationError, match="target_point_m"):
        strike_velocity_for_target([[0.8, 0.0]], [[0.8, 0.0]])
    with pytest.raises(ValidationError, match="start_point_m"):
        slide([[0.0, 0.0]], [[1.0, 0.0], [1.0, 0.0]])
    with pytest.raises(ValidationError, match="rest_point_m"):
        task_parameters([[np.inf, 0.0]])
    with pytest.raises(ValidationError, match="origin_m"):
        task_parameters([[1.0, 0.0]], origin_m=[0.0])
    with pytest.raises(ValidationError, match="striker_radius_m"):
        striker_centre_at_impact([[0.8, 0.0]], [0.0], striker_radius_m=0.0)
