"""Online DMP stepping (dmp/online.py) and coupling terms (dmp/coupling.py)."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpmanifold.dmp import DMP, minimum_jerk_arc
from dmpmanifold.dmp.coupling import (
    hoffmann_steering,
    point_obstacle_avoidance,
    sphere_avoidance,
    sphere_clearance,
)
from dmpmanifold.dmp.online import (
    OnlineDMP,
    goal_filter_acceleration_bound,
    initial_state,
    online_parameters,
    online_step,
)
from dmpmanifold.errors import CoarseStepWarning, ValidationError

TAU = 5.0


@pytest.fixture(scope="module")
def arc_dmp() -> DMP:
    t, y = minimum_jerk_arc(duration=TAU, dt=0.001)  # 0.58 m reach with a 0.2 m arc
    return DMP(3, 30).fit(t, y)


@pytest.fixture(scope="module")
def straight_dmp() -> DMP:
    t, y = minimum_jerk_arc(duration=TAU, dt=0.001, arc_height=0.0)
    return DMP(3, 30).fit(t, y)


# --------------------------------------------------------------------------- fixed goal


def test_fixed_goal_exact_integrator_matches_operator(arc_dmp):
    # same discretisation as the operator: agreement to round-off (measured 2.3e-14 m)
    exact = arc_dmp.rollout(dt=0.001)
    online = OnlineDMP(arc_dmp).run(0.001, until=TAU)
    assert online.n_steps == exact.n_steps
    np.testing.assert_allclose(online.t, exact.t, atol=1e-9)
    assert np.abs(online.position - exact.position).max() < 1e-11
    assert np.abs(online.velocity - exact.velocity).max() < 1e-11
    assert np.abs(online.acceleration - exact.acceleration).max() < 1e-11


def test_fixed_goal_converges_as_dt_shrinks(arc_dmp):
    reference = arc_dmp.rollout(dt=0.001)
    errors = {}
    for integ in ("euler", "exact"):
        for dt in (0.004, 0.002):
            r = OnlineDMP(arc_dmp, integrator=integ).run(dt, until=TAU)
            ref = reference.position[:: int(round(dt / 0.001))]
            errors[integ, dt] = np.abs(r.position - ref).max()
    # semi-implicit Euler: first order (measured 2.47e-4 m, 1.23e-4 m)
    assert errors["euler", 0.004] < 4e-4
    assert 1.8 < errors["euler", 0.004] / errors["euler", 0.002] < 2.2
    # exact hold: O(dt^4) against the 1 kHz operator (measured 4.8e-13 m, 4.2e-14 m)
    assert errors["exact", 0.004] < 1e-11
    assert errors["exact", 0.002] < errors["exact", 0.004]


def test_euler_at_1khz_within_stated_tolerance(arc_dmp):
    exact = arc_dmp.rollout(dt=0.001)
    r = OnlineDMP(arc_dmp, integrator="euler").run(0.001, n_steps=5000)
    assert np.abs(r.position - exact.position).max() < 1e-4  # measured 6.2e-5 m


def test_step_returns_state_and_pure_functions_agree(arc_dmp):
    online = OnlineDMP(arc_dmp)
    s1 = online.step(0.001)
    p = online_parameters(arc_dmp)
    s1b = online_step(p, initial_state(p, arc_dmp.start_, arc_dmp.goal_), 0.001)
    np.testing.assert_array_equal(s1.position, s1b.position)
    assert s1.t == pytest.approx(0.001)
    assert s1.phase == pytest.approx(math.exp(-arc_dmp.eps * 0.001 / TAU))
    online.reset()
    assert online.state.t == 0.0 and np.array_equal(online.state.position, arc_dmp.start_)


# --------------------------------------------------------------------------- moving goal


def _goal_change(dmp, alpha_g, k=2000, delta=(0.1, -0.15, 0.05), until=15.0):
    new_goal = dmp.goal_ + np.asarray(delta)
    return new_goal, OnlineDMP(dmp, alpha_g=alpha_g).run(0.001, until=until, goals={k: new_goal})


def test_mid_motion_goal_change_ends_at_new_goal_with_bounded_acceleration(arc_dmp):
    nominal = OnlineDMP(arc_dmp).run(0.001, until=15.0)
    new_goal, filt = _goal_change(arc_dmp, 10.0)
    _, jump = _goal_change(arc_dmp, math.inf)
    delta = float(np.linalg.norm(new_goal - arc_dmp.goal_))
    # ends at the new goal, at rest (measured 1.4e-6 m, 1.3e-6 m/s at 3 tau)
    assert np.linalg.norm(filt.position[-1] - new_goal) < 1e-5
    assert np.linalg.norm(filt.velocity[-1]) < 1e-5
    assert np.linalg.norm(jump.position[-1] - new_goal) < 1e-5
    # acceleration the change adds, against the derived bound |Delta| alpha_g / tau max h
    bound = goal_filter_acceleration_bound(delta, TAU, arc_dmp.K, arc_dmp.D, 10.0)  # 0.3335 m/s^2
    added = np.linalg.norm(filt.acceleration - nominal.acceleration, axis=1)
    assert added.max() <= bound  # measured 0.198
    # unfiltered: the acceleration jumps by K (1 - s) |Delta| / tau^2 in one cycle
    s = math.exp(-arc_dmp.eps * 2.0 / TAU)
    predicted_jump = arc_dmp.K * (1.0 - s) * delta / TAU**2  # 0.945 m/s^2
    steps_jump = np.linalg.norm(np.diff(jump.acceleration, axis=0), axis=1)
    steps_filt = np.linalg.norm(np.diff(filt.acceleration, axis=0), axis=1)
    assert steps_jump.max() == pytest.approx(predicted_jump, rel=0.01)
    assert steps_jump.max() > 100 * steps_filt.max()  # measured 0.94 vs 1.9e-3 m/s^2 per cycle
    assert np.abs(jump.acceleration).max() > 3 * np.abs(filt.acceleration).max()  # 0.708 vs 0.211


def test_goal_change_to_same_goal_changes_nothing(arc_dmp):
    a = OnlineDMP(arc_dmp).run(0.001, n_steps=3000)
    b = OnlineDMP(arc_dmp).run(0.001, n_steps=3000, goals={1000: arc_dmp.goal_.copy(), 2000: arc_dmp.goal_.copy()})
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.acceleration, b.acceleration)


@settings(max_examples=12, deadline=None)
@given(
    changes=st.lists(
        st.tuples(st.integers(0, 150), st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3)),
        min_size=1, max_size=3,
    ),
    alpha_g=st.sampled_from([2.0, 10.0, 50.0, math.inf]),
)
def test_any_goal_changes_end_at_the_last_goal(arc_dmp, changes, alpha_g):
    # tau = 1 s at 100 Hz keeps each example short; after the last change wait 5 tau for
    # the DMP plus 15 tau / alpha_g for the goal system (exp(-15) ~ 3e-7)
    online = OnlineDMP(arc_dmp, tau=1.0, alpha_g=alpha_g)
    goals = {k: arc_dmp.goal_ + np.asarray(d) for k, d in changes}
    last = goals[max(goals)]
    wait = 5.0 + (0.0 if math.isinf(alpha_g) else 15.0 / alpha_g)  # [s], tau = 1 s
    r = online.run(0.01, n_steps=max(goals) + int(wait / 0.01), goals=goals)
    assert np.linalg.norm(r.position[-1] - last) < 1e-5
    assert np.linalg.norm(r.velocity[-1]) < 1e-4


# --------------------------------------------------------------------------- coupling


R_SPHERE, CLEARANCE = 0.06, 0.02


@pytest.mark.parametrize("offset", [0.0, 0.015, -0.03])
def test_sphere_avoidance_keeps_clearance_and_reaches_goal(straight_dmp, offset):
    free = straight_dmp.rollout(dt=0.001, t_end=15.0)
    centre = free.position[1500] + np.array([0.0, 0.0, offset])  # on (or near) the straight path
    assert sphere_clearance(free.position, centre, R_SPHERE).min() < -0.03  # goes through the sphere
    coupled = OnlineDMP(straight_dmp, couplings=[sphere_avoidance(centre, R_SPHERE, CLEARANCE)])
    r = coupled.run(0.001, until=15.0)
    clearance = sphere_clearance(r.position, centre, R_SPHERE)
    assert clearance.min() >= CLEARANCE  # measured 0.0233, 0.0263, 0.0215 m
    assert np.linalg.norm(r.position[-1] - straight_dmp.goal_) < 1e-5
    assert np.linalg.norm(r.velocity[-1]) < 1e-5


def test_sphere_avoidance_batched_over_obstacles(straight_dmp):
    free = straight_dmp.rollout(dt=0.001, t_end=15.0)
    centres = np.stack([free.position[1200] + [0, 0, 0.01], free.position[3200] - [0, 0, 0.01]])
    radii = np.array([0.05, 0.04])
    r = OnlineDMP(straight_dmp, couplings=[sphere_avoidance(centres, radii, 0.01)]).run(0.001, until=15.0)
    assert sphere_clearance(free.position, centres, radii).min() < 0
    assert sphere_clearance(r.position, centres, radii).min() >= 0.01
    assert np.linalg.norm(r.position[-1] - straight_dmp.goal_) < 1e-5


def test_hoffmann_steering_turns_away_and_is_perpendicular():
    x = np.zeros(3)
    v = np.array([1.0, 0.0, 0.0])
    obs = np.array([[1.0, 0.1, 0.0]])  # ahead, slightly to +y
    c = hoffmann_steering(x, v, obs, 100.0, 20.0 / np.pi)
    assert c[1] < 0.0  # pushed to -y, away from the obstacle
    assert abs(c @ v) < 1e-12  # a pure turn: no braking or speeding up
    # obstacle behind: phi ~ pi - 0.1, exp(-beta phi) makes it ~2e-7 of the term ahead
    behind = hoffmann_steering(x, v, -obs, 100.0, 20.0 / np.pi)
    assert np.linalg.norm(behind) < 1e-6 * np.linalg.norm(c)
    # summed over obstacles, symmetric pair cancels
    both = np.array([[1.0, 0.1, 0.0], [1.0, -0.1, 0.0]])
    assert np.linalg.norm(hoffmann_steering(x, v, both, 100.0, 20.0 / np.pi)) < 1e-12


def test_point_obstacle_coupling_bends_path(straight_dmp):
    free = straight_dmp.rollout(dt=0.001)
    obstacle = free.position[2000] + np.array([0.0, 0.0, 0.01])
    r = OnlineDMP(straight_dmp, couplings=[point_obstacle_avoidance(obstacle)]).run(0.001, until=TAU)
    d_free = np.linalg.norm(free.position - obstacle, axis=1).min()
    d_coupled = np.linalg.norm(r.position - obstacle, axis=1).min()
    assert d_coupled > 3 * d_free


# --------------------------------------------------------------------------- bad inputs


def test_bad_inputs_refused(arc_dmp):
    online = OnlineDMP(arc_dmp)
    with pytest.raises(ValidationError):
        online.set_goal([np.nan, 0.0, 0.0])
    with pytest.raises(ValidationError):
        online.set_goal([0.1, 0.2])
    with pytest.raises(ValidationError):
        online.reset([0.0, 0.0, 0.0], [np.inf, 0.0, 0.0])
    for dt in (0.0, -0.001, np.nan, math.inf, "0.001", True):
        with pytest.raises(ValidationError):
            online.step(dt)
    with pytest.raises(ValidationError):
        online.run(0.001)  # neither n_steps nor until
    with pytest.raises(ValidationError):
        OnlineDMP(arc_dmp, alpha_g=0.0)
    with pytest.raises(ValidationError):
        OnlineDMP(arc_dmp, alpha_g=-1.0)
    with pytest.raises(ValidationError):
        OnlineDMP(arc_dmp, integrator="rk45")
    with pytest.raises(ValidationError):
        OnlineDMP(arc_dmp, couplings=[42])
    unfitted = OnlineDMP(DMP(3))  # no default start/goal: no state yet
    with pytest.raises(ValidationError):
        unfitted.step(0.001)
    with pytest.raises(ValidationError):
        unfitted.reset()
    unfitted.reset([0.0, 0.0, 0.0], [0.1, 0.0, 0.0])
    assert unfitted.step(0.001).t == pytest.approx(0.001)


@pytest.mark.parametrize("bad", [
    lambda s: np.zeros(2),
    lambda s: np.zeros((3, 1)),
    lambda s: np.array([np.nan, 0.0, 0.0]),
    lambda s: np.array([0.0, np.inf, 0.0]),
    lambda s: np.array(["a", "b", "c"]),
])
def test_bad_coupling_refused(arc_dmp, bad):
    with pytest.raises(ValidationError, match="coupling 0"):
        OnlineDMP(arc_dmp, couplings=[bad])  # evaluated at the initial state already
    online = OnlineDMP(arc_dmp)
    with pytest.raises(ValidationError, match="coupling 0"):
        online.set_couplings([bad])


def test_coupling_returning_a_bool_among_numbers_is_refused(arc_dmp):
    # np.asarray([True, 0.0, 0.0]) is a float array: only the list shows the bool
    for bad in ([True, 0.0, 0.0], (0.0, 0.0, np.False_)):
        with pytest.raises(ValidationError, match=r"^coupling 0's acceleration must be real numbers, got a bool"):
            OnlineDMP(arc_dmp, couplings=[lambda s, bad=bad: bad])
    # a list of numbers is a real acceleration, as an array is
    listed = OnlineDMP(arc_dmp, couplings=[lambda s: [0.0, 0.0, 0.0]]).step(0.001)
    plain = OnlineDMP(arc_dmp).step(0.001)
    np.testing.assert_array_equal(listed.position, plain.position)


def test_coupling_refused_at_a_later_step(arc_dmp):
    def late(state):
        return np.zeros(3) if state.t < 0.0025 else np.full(3, np.nan)

    online = OnlineDMP(arc_dmp, couplings=[late])
    online.step(0.001)
    with pytest.raises(ValidationError, match="coupling 0"):
        for _ in range(5):
            online.step(0.001)


def test_sphere_avoidance_bad_arguments():
    with pytest.raises(ValidationError):
        sphere_avoidance([0.0, 0.0], 0.1)
    with pytest.raises(ValidationError):
        sphere_avoidance([0.0, 0.0, 0.0], -0.1)
    with pytest.raises(ValidationError):
        sphere_avoidance([0.0, 0.0, 0.0], 0.1, clearance=-0.01)
    with pytest.raises(ValidationError):
        sphere_avoidance([0.0, 0.0, 0.0], 0.1, beta=0.5)
    with pytest.raises(ValidationError):
        point_obstacle_avoidance([[0.0, np.nan, 0.0]])


def test_goal_filter_bound_refuses_underdamped_gains():
    with pytest.raises(ValidationError):
        goal_filter_acceleration_bound(0.1, 5.0, 150.0, 10.0, 10.0)


# ------------------------------------------------------------- input-validation fixes


def test_radii_must_be_one_or_one_per_obstacle():
    centres = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]
    with pytest.raises(ValidationError, match=r"radii has 3 values for 2 obstacle\(s\)"):
        sphere_avoidance(centres, [0.1, 0.2, 0.3])
    with pytest.raises(ValidationError, match=r"radii has 3 values for 2 obstacle\(s\)"):
        sphere_clearance([[0.0, 0.0, 0.5]], centres, [0.1, 0.2, 0.3])
    # one radius, a length-1 list or one per obstacle: as before
    for radii in (0.1, [0.1], [0.1, 0.1]):
        np.testing.assert_array_equal(sphere_avoidance(centres, radii).radii, [0.1, 0.1])
        np.testing.assert_allclose(sphere_clearance([[0.0, 0.0, 0.5]], centres, radii), [0.4])


def test_online_dmp_refuses_what_is_not_a_dmp():
    with pytest.raises(ValidationError, match=r"dmp must be a fitted dmpmanifold.DMP, got NoneType"):
        OnlineDMP(None)
    with pytest.raises(ValidationError, match="got dict"):
        online_parameters({"K": 150.0})


def test_a_single_coupling_is_one_term(arc_dmp):
    avoid = sphere_avoidance([0.55, 0.0, 0.55], 0.05, 0.01)
    single = OnlineDMP(arc_dmp, couplings=avoid)
    assert single.couplings == (avoid,)
    listed = OnlineDMP(arc_dmp, couplings=[avoid])
    np.testing.assert_array_equal(single.run(0.01, n_steps=100).position, listed.run(0.01, n_steps=100).position)
    assert listed.set_couplings(avoid) is listed.state and listed.couplings == (avoid,)
    with pytest.raises(ValidationError, match="couplings must be a callable .* or an iterable of them, got 3"):
        OnlineDMP(arc_dmp, couplings=3)


def test_run_checks_the_goal_schedule_before_stepping(arc_dmp):
    online = OnlineDMP(arc_dmp)
    with pytest.raises(ValidationError, match=r"goals must be a dict \{step: goal\}.*got list"):
        online.run(0.01, n_steps=10, goals=[[5.0, 5.0, 5.0]])
    with pytest.raises(ValidationError, match=r"goals: step 50 is outside this run of n_steps = 10 \(steps 0..9\)"):
        online.run(0.01, n_steps=10, goals={50: [5.0, 5.0, 5.0]})
    with pytest.raises(ValidationError, match="goals: step -1 is outside"):
        online.run(0.01, n_steps=10, goals={-1: [5.0, 5.0, 5.0]})
    with pytest.raises(ValidationError, match="goals: key '3' must be an integer step index"):
        online.run(0.01, n_steps=10, goals={"3": [5.0, 5.0, 5.0]})
    with pytest.raises(ValidationError, match=r"goals\[9\] must have last dimension 3"):
        online.run(0.01, n_steps=10, goals={2: [5.0, 5.0, 5.0], 9: [5.0, 5.0]})
    assert online.state.t == 0.0  # no step was taken by the refused runs
    # a valid schedule: the same motion as set_goal by hand
    moved = online.run(0.01, n_steps=10, goals={np.int64(3): [0.6, 0.3, 0.5]})
    by_hand = OnlineDMP(arc_dmp)
    positions = [by_hand.state.position]
    for k in range(10):
        if k == 3:
            by_hand.set_goal([0.6, 0.3, 0.5])
        positions.append(by_hand.step(0.01).position)
    np.testing.assert_array_equal(moved.position, np.array(positions))


def test_diverging_euler_is_refused_long_before_it_overflows(arc_dmp):
    # dt = 10 s at tau = 5 s: used to return positions of 2.4e209 m without an error
    with pytest.raises(ValidationError, match=r"online step diverged at t = \d+ s \(dt = 10 s too large for euler\?\)"), \
            pytest.warns(CoarseStepWarning, match="unstable"):
        OnlineDMP(arc_dmp, integrator="euler").run(10.0, n_steps=50)
    # stable Euler steps are never checked against the bound: a coarse but stable dt runs on
    r = OnlineDMP(arc_dmp, integrator="euler").run(0.2, n_steps=100)
    assert np.abs(r.position).max() < 2.0
    # the exact integrator is stable for any dt
    r = OnlineDMP(arc_dmp).run(10.0, n_steps=50)
    np.testing.assert_allclose(r.position[-1], arc_dmp.goal_, atol=1e-9)


def test_an_unstable_euler_step_warns_with_the_longest_stable_period(arc_dmp):
    """dt = 0.5 s at tau = 5 s (K = 150, D = 24.9) amplifies Euler's free motion 2.6-fold a
    step: the roll-out reached 103 m for a 0.58 m reach, below the divergence bound, silently."""
    with pytest.warns(CoarseStepWarning) as caught:
        r = OnlineDMP(arc_dmp, integrator="euler").run(0.5, n_steps=10)
    assert np.abs(r.position).max() > 50.0  # what the warning is about
    message = str(caught[0].message)
    assert message.startswith("dt = 0.5 s makes the semi-implicit Euler step unstable for K = 150, D = 24.9, tau = 5 s")
    assert caught[0].filename == __file__  # the caller's line, not the library's
    limit = float(re.search(r"or dt < ([0-9.]+) s$", message).group(1))
    assert 0.3 < limit < 0.5
    with warnings.catch_warnings():
        warnings.simplefilter("error", CoarseStepWarning)
        OnlineDMP(arc_dmp, integrator="euler").run(0.99 * limit, n_steps=10)  # stable: no warning
        OnlineDMP(arc_dmp).run(0.5, n_steps=10)  # the exact integrator is stable for any dt
    with pytest.warns(CoarseStepWarning, match=r"^dt = 0\.4 s"):  # online_step itself, called directly
        online = OnlineDMP(arc_dmp, integrator="euler")
        online_step(online.params, online.state, 0.4)


def test_goal_filter_bound_refuses_a_non_number_delta():
    with pytest.raises(ValidationError, match="delta must be a real number"):
        goal_filter_acceleration_bound("0.1", 5.0, 150.0, 24.9, 10.0)
