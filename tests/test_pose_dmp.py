"""Orientation DMP on unit quaternions and the pose DMP (Ude et al. 2014, Hoffmann gains).

scipy's Rotation (scalar-last quaternions) and solve_ivp are the independent references.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import dmpmanifold as dm
from dmpmanifold.dmp import quaternion as Q
from dmpmanifold.dmp.demos import minimum_jerk_arc
from dmpmanifold.dmp.orientation import OrientationDMP, inverse_left_jacobian
from dmpmanifold.dmp.pose import PoseDMP, landmark_rotation, transform_pose
from dmpmanifold.dmp.tdmp import similarity_transforms
from conftest import load_benchmark
from dmpmanifold.errors import ValidationError

TAU, K, D = 5.0, 150.0, 24.9


def scipy_rot(q: np.ndarray) -> Rotation:
    """Rotation of w-first quaternions (scipy is scalar-last)."""
    q = np.asarray(q)
    return Rotation.from_quat(np.concatenate((q[..., 1:], q[..., :1]), axis=-1))


def orientation_demo(duration: float = TAU, dt: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """Rest-to-rest orientation track: a minimum-jerk turn plus a bump about another axis."""
    t = np.arange(0.0, duration + 0.5 * dt, dt)  # (T,)
    r = t / duration
    m = 10 * r**3 - 15 * r**4 + 6 * r**5
    bump = 64 * r**3 * (1 - r) ** 3
    rv = np.stack((0.8 * m, 0.5 * bump, -0.6 * m + 0.3 * bump), axis=1)  # (T, 3)
    q0 = Q.from_rotation_vector(np.array([0.1, 0.2, 0.3]))
    return t, Q.multiply(Q.from_rotation_vector(rv), q0)  # (T, 4)


@pytest.fixture(scope="module")
def demo() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t, y = minimum_jerk_arc(duration=TAU, dt=0.001)
    _, q = orientation_demo()
    return t, y, q


@pytest.fixture(scope="module")
def pose(demo) -> PoseDMP:
    t, y, q = demo
    return dm.PoseDMP(n_basis=30, K=150.0, D=24.9, tau=5.0).fit(t, y, q)


def random_quaternion(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return Q.normalize(rng.normal(size=4))


# --------------------------------------------------------------------------- quaternion maps


def test_quaternion_maps_match_scipy():
    rng = np.random.default_rng(0)
    p = Q.normalize(rng.normal(size=(50, 4)))
    q = Q.normalize(rng.normal(size=(50, 4)))
    # product: scipy composes (a * b) = apply b first, as p ⊗ q
    ref = (scipy_rot(p) * scipy_rot(q)).as_matrix()
    assert np.allclose(Q.to_matrix(Q.multiply(p, q)), ref, atol=1e-12)
    assert np.allclose(Q.to_matrix(q), scipy_rot(q).as_matrix(), atol=1e-12)
    # from_matrix returns w >= 0 and the same rotation
    back = Q.from_matrix(Q.to_matrix(q))
    assert np.all(back[:, 0] >= 0) and np.allclose(back, Q.canonical(q), atol=1e-12)
    # rotation vectors, the short way
    assert np.allclose(Q.rotation_vector(q), scipy_rot(q).as_rotvec(), atol=1e-12)
    rv = rng.uniform(-1.0, 1.0, (50, 3)) * 1.7
    assert np.allclose(Q.to_matrix(Q.from_rotation_vector(rv)), Rotation.from_rotvec(rv).as_matrix(), atol=1e-12)
    # error turns q onto the goal in the world frame, same for -goal
    e = Q.quaternion_error(p, q)
    assert np.allclose(e, (scipy_rot(p) * scipy_rot(q).inv()).as_rotvec(), atol=1e-12)
    assert np.allclose(Q.quaternion_error(-p, q), e, atol=1e-15)
    assert np.allclose(Q.angular_distance(p, q), np.linalg.norm(e, axis=1), atol=1e-12)
    # exp/log inverse, also at 0
    assert np.allclose(Q.log(Q.exp(rv / 2)), rv / 2, atol=1e-12)
    assert np.array_equal(Q.log(np.array([1.0, 0, 0, 0])), np.zeros(3))


def test_inverse_left_jacobian_is_the_rotation_vector_rate():
    rng = np.random.default_rng(1)
    u = rng.normal(size=(20, 3))
    u *= (rng.uniform(1e-4, 3.0, 20) / np.linalg.norm(u, axis=1))[:, None]
    w = rng.normal(size=(20, 3))
    h = 1e-6
    # exp((u + h du)/2) = exp(h w / 2) ⊗ exp(u / 2) to first order: central differences
    qp = Q.multiply(Q.from_rotation_vector(h * w), Q.from_rotation_vector(u))
    qm = Q.multiply(Q.from_rotation_vector(-h * w), Q.from_rotation_vector(u))
    du = (Q.rotation_vector(qp) - Q.rotation_vector(qm)) / (2 * h)
    assert np.allclose(inverse_left_jacobian(u, w), du, atol=1e-7)


# --------------------------------------------------------------------------- orientation DMP


def test_reproduces_the_demo(pose, demo):
    t, y, q = demo
    r = pose.rollout(dt=0.001)
    assert np.array_equal(r.t, t)
    pos_rms = np.sqrt(np.mean(np.sum((r.position - y) ** 2, axis=1)))
    ang = Q.angular_distance(r.orientation, q)
    assert pos_rms < 2e-5  # 0.02 mm, as the position DMP
    assert np.sqrt(np.mean(ang**2)) < 3e-5  # measured 1.5e-5 rad
    assert ang.max() < 1.5e-4  # measured 7.2e-5 rad
    assert np.allclose(r.orientation[0], q[0], atol=1e-15)


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 2**31 - 1))
def test_reaches_a_new_goal_and_stays_unit(pose, seed_start, seed_goal):
    start, goal = random_quaternion(seed_start), random_quaternion(seed_goal)
    r = pose.orientation_dmp.rollout(start, goal, dt=0.005, t_end=3 * TAU)
    norms = np.linalg.norm(r.orientation, axis=1)
    assert np.max(np.abs(norms - 1.0)) < 1e-12
    assert np.allclose(r.orientation[0], start, atol=1e-14)
    # |x(3 tau) - g| < 1e-5 of the reach for the position DMP; the angle here is <= pi
    assert Q.angular_distance(r.orientation[-1], goal) < 1e-3
    assert np.all(np.sum(r.orientation[1:] * r.orientation[:-1], axis=1) > 0)  # sign-continuous


def test_goal_sign_does_not_change_the_motion(pose):
    start, goal = random_quaternion(3), random_quaternion(4)
    a = pose.orientation_dmp.rollout(start, goal)
    b = pose.orientation_dmp.rollout(start, -goal)
    assert np.allclose(a.orientation, b.orientation, atol=1e-15, rtol=0)
    assert np.allclose(a.angular_velocity, b.angular_velocity, atol=1e-15, rtol=0)
    c = pose.orientation_dmp.rollout(-start, goal)  # -start: the same motion, the other sign
    assert np.allclose(c.orientation, -a.orientation, atol=1e-15, rtol=0)


def test_demo_with_sign_flips_is_the_same_demo(demo):
    t, _, q = demo
    flipped = q.copy()
    flipped[2000:] *= -1.0  # the track jumps to -q midway
    flipped = np.where(np.arange(len(q))[:, None] % 7 == 3, -flipped, flipped)  # and sample-wise
    a = OrientationDMP(30, K, D, TAU).fit(t, q)
    b = OrientationDMP(30, K, D, TAU).fit(t, flipped)
    assert np.allclose(a.weights_, b.weights_, atol=1e-9)
    # a w >= 0 sensor convention on a track that crosses w = 0
    t2 = np.linspace(0, TAU, 2001)
    r = t2 / TAU
    ang = 1.0 + 3.0 * (10 * r**3 - 15 * r**4 + 6 * r**5)  # a 3 rad turn passing pi rad (w = 0)
    track = Q.from_rotation_vector(ang[:, None] * np.array([0.0, 0.6, 0.8]))
    canon = Q.canonical(track)
    assert np.any(np.sum(canon[1:] * canon[:-1], axis=1) < 0)  # the flip is really there
    c = OrientationDMP(30, K, D, TAU).fit(t2, track)
    d = OrientationDMP(30, K, D, TAU).fit(t2, canon)
    assert np.allclose(c.weights_, d.weights_, atol=1e-9)
    roll = d.rollout(dt=0.0025)
    assert Q.angular_distance(roll.orientation, track).max() < 2e-4


def test_demo_more_than_a_half_turn_from_its_goal_is_refused():
    t = np.linspace(0, TAU, 1001)
    r = t / TAU
    ang = 3.6 * (10 * r**3 - 15 * r**4 + 6 * r**5)  # 206 degrees about z
    track = Q.from_rotation_vector(ang[:, None] * np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValidationError, match="half turn"):
        OrientationDMP(30).fit(t, track)


# the independent reference (solve_ivp on q in R^4, scipy's Rotation for the error)
independent_rollout = load_benchmark("bench_pose_dmp").independent_rollout


def test_agrees_with_an_independent_integration(pose):
    d = pose.orientation_dmp
    start = Q.from_rotation_vector(np.array([0.3, -0.2, 0.1]))
    goal = Q.from_rotation_vector(np.array([-0.5, 0.9, 0.4]))
    r = d.rollout(start, goal, dt=0.001)
    qi, wi = independent_rollout(d, start, goal, r.t)
    # measured: 4.4e-12 rad and 1.5e-11 rad/s (RK4 at 1 ms vs DOP853 at rtol 1e-11)
    assert Q.angular_distance(qi, r.orientation).max() < 1e-9
    assert np.abs(wi - r.angular_velocity).max() < 1e-8
    # coarser output: dt = 10 ms is integrated in 2 substeps of 5 ms
    r2 = d.rollout(start, goal, dt=0.01)
    assert Q.angular_distance(qi[::10], r2.orientation).max() < 1e-8


def test_angular_velocity_matches_finite_differences(pose):
    start, goal = random_quaternion(11), random_quaternion(12)
    r = pose.orientation_dmp.rollout(start, goal, dt=0.001)
    w_fd = Q.angular_velocity(r.t, r.orientation)
    scale = np.abs(r.angular_velocity).max()
    # O(dt^2) differences: measured ~1e-7 of the peak rate
    assert np.abs(w_fd - r.angular_velocity).max() < 1e-5 * scale
    dw_fd = np.gradient(r.angular_velocity, r.t, axis=0, edge_order=2)
    assert np.abs(dw_fd - r.angular_acceleration).max() < 1e-4 * np.abs(r.angular_acceleration).max()


def test_batched_rollout_equals_single_ones(pose):
    starts = np.stack([random_quaternion(s) for s in (21, 22, 23)])
    goal = random_quaternion(24)
    rb = pose.orientation_dmp.rollout(starts, goal, dt=0.01)
    assert rb.orientation.shape == (3, rb.n_steps, 4) and rb.is_batch
    for i in range(3):
        ri = pose.orientation_dmp.rollout(starts[i], goal, dt=0.01)
        assert np.array_equal(rb.orientation[i], ri.orientation)


# --------------------------------------------------------------------------- pose DMP


def test_pose_dmp_api_and_shared_phase(pose, demo):
    t, y, q = demo
    assert isinstance(pose, dm.PoseDMP)
    assert np.array_equal(pose.position_dmp.centres, pose.orientation_dmp.centres)
    assert pose.position_dmp.eps == pose.orientation_dmp.eps and pose.position_dmp.tau == pose.orientation_dmp.tau
    goal_q = Q.multiply(Q.from_rotation_vector(np.array([0.0, 0.0, 0.5])), q[-1])
    r = pose.rollout(start_position=y[0], start_quaternion=q[0], goal_position=y[-1] + 0.1,
                     goal_quaternion=goal_q, dt=0.002)
    assert r.position.shape == (r.n_steps, 3) and r.orientation.shape == (r.n_steps, 4)
    assert r.velocity.shape == r.angular_velocity.shape == (r.n_steps, 3)
    assert np.array_equal(r.t, pose.position_dmp.rollout(dt=0.002).t)
    # batched positions against one orientation pair broadcast
    goals = y[-1] + np.array([[0.0, 0, 0], [0.1, 0, 0]])
    rb = pose.rollout(goal_position=goals, dt=0.01)
    assert rb.is_batch and rb.position.shape[0] == rb.orientation.shape[0] == 2
    assert np.array_equal(rb.orientation[0], rb.orientation[1])
    # time scaling: tau = 2.5 s replays the path twice as fast
    fast = pose.rollout(dt=0.001, tau=2.5)
    assert Q.angular_distance(fast.orientation, q[::2]).max() < 2e-4


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("q", "nonunit", "unit quaternions"),
        ("q", "nan", "NaN"),
        ("q", "shape", "last dimension 4"),
        ("q", "short", "samples, positions has"),
        ("y", "shape", "last dimension 3"),
        ("t", "decreasing", "strictly increasing"),
        ("t", "length", "samples"),
    ],
)
def test_bad_fit_input_is_refused(demo, field, value, match):
    t, y, q = (a.copy() for a in demo)
    if field == "q":
        q = {"nonunit": q * 1.01, "nan": np.where(np.arange(len(q))[:, None] == 5, np.nan, q),
             "shape": q[:, :3], "short": q[:-1]}[value]
    elif field == "y":
        y = y[:, :2]
    else:
        t = {"decreasing": t[::-1].copy(), "length": t[:-3]}[value]
    with pytest.raises(ValidationError, match=match):
        PoseDMP(30, tau=TAU).fit(t, y, q)


def test_bad_rollout_input_is_refused(pose):
    with pytest.raises(ValidationError, match="start_quaternion|start"):
        pose.rollout(start_quaternion=[1.0, 0.1, 0.0, 0.0])
    with pytest.raises(ValidationError, match="NaN"):
        pose.rollout(goal_quaternion=[np.nan, 0, 0, 1.0])
    with pytest.raises(ValidationError, match="last dimension 4"):
        pose.rollout(goal_quaternion=[1.0, 0.0, 0.0])
    with pytest.raises(ValidationError, match="batch sizes"):
        pose.rollout(goal_position=np.zeros((2, 3)), goal_quaternion=np.tile([1.0, 0, 0, 0], (3, 1)), dt=0.05)
    with pytest.raises(ValidationError, match="not been fitted"):
        OrientationDMP(5).rollout()


def test_pose_transform_rotates_orientation_with_the_path(demo):
    t, y, q = demo
    start, goal = np.array([0.2, 0.3, 0.1]), np.array([-0.3, 0.6, 0.5])
    y2, q2, q_R = transform_pose(y, q, start, goal)
    S = similarity_transforms(y[-1] - y[0], (goal - start)[None])[0]
    k = np.linalg.norm(goal - start) / np.linalg.norm(y[-1] - y[0])
    R = Q.to_matrix(q_R)
    assert np.allclose(R, S / k, atol=1e-12) and np.allclose(landmark_rotation(S), q_R)
    assert np.allclose(y2[0], start) and np.allclose(y2[-1], goal)
    # the tool's z axis in the world turns with the path: its angle to the displacement is kept
    axis, axis2 = Q.to_matrix(q)[:, :, 2], Q.to_matrix(q2)[:, :, 2]  # (T, 3)
    assert np.allclose(axis2, axis @ R.T, atol=1e-12)
    d1, d2 = y[1:] - y[0], y2[1:] - start
    cos1 = np.sum(axis[1:] * d1, 1) / np.linalg.norm(d1, axis=1)
    cos2 = np.sum(axis2[1:] * d2, 1) / np.linalg.norm(d2, axis=1)
    assert np.allclose(cos1, cos2, atol=1e-9)
    # refit to the transformed pose and roll out: starts at q_R ⊗ q0 and tracks q2
    p = PoseDMP(30, tau=TAU).fit_transformed(t, y, q, start, goal)
    r = p.rollout(dt=0.001)
    assert np.allclose(r.orientation[0], Q.multiply(q_R, q[0]), atol=1e-14)
    assert Q.angular_distance(r.orientation, q2).max() < 2e-4
    assert np.sqrt(np.mean(np.sum((r.position - y2) ** 2, axis=1))) < 2e-5


@pytest.mark.parametrize("off", [0.0, 1e-9, 5e-7])
def test_pose_fit_checks_the_quaternions_once_and_fits_orientation_dmps_weights(demo, monkeypatch, off):
    """PoseDMP.fit checked (and renormalised) the quaternions, then OrientationDMP's fit did
    it again: the second q / |q| moved them by an ulp, which the finite differences of omega
    amplify -- the weights differed from OrientationDMP().fit's on the same input by 3e-12
    (a unit demo) to 1.4e-9 (norms off by 1e-9, well within the accepted 1e-6). Now one
    check, and the orientation part is OrientationDMP's bit for bit."""
    from dmpmanifold.dmp import orientation as orientation_module
    from dmpmanifold.dmp import pose as pose_module

    t, y, q = demo
    q = q * (1.0 + off * np.random.default_rng(4).uniform(-1.0, 1.0, size=(len(q), 1)))  # norms off 1 by up to off
    calls = []

    def counted(value, name, **kwargs):
        calls.append(name)
        return Q.check_quaternions(value, name, **kwargs)

    monkeypatch.setattr(pose_module, "check_quaternions", counted)
    monkeypatch.setattr(orientation_module, "check_quaternions", counted)
    pose = PoseDMP(30, K, D, TAU).fit(t, y, q)
    assert calls == ["quaternions"]
    ref = OrientationDMP(30, K, D, TAU).fit(t, q)
    assert np.array_equal(pose.orientation_dmp.weights_, ref.weights_)
    assert np.array_equal(pose.orientation_dmp.start_, ref.start_)
    assert np.array_equal(pose.orientation_dmp.goal_, ref.goal_)
    assert pose.orientation_dmp.demo_duration_ == ref.demo_duration_
    np.testing.assert_array_equal(pose.rollout(dt=0.01).orientation, ref.rollout(dt=0.01).orientation)
    # the transformed fit too: its orientation part is OrientationDMP's fit to the turned track
    start, goal = y[0] + np.array([0.1, 0.0, 0.0]), 1.2 * y[-1]
    _, q2, _ = transform_pose(y, q, start, goal)
    moved = PoseDMP(30, K, D, TAU).fit_transformed(t, y, q, start, goal)
    assert np.array_equal(moved.orientation_dmp.weights_, OrientationDMP(30, K, D, TAU).fit(t, q2).weights_)
    # and the check still refuses for both parts at once, leaving the pose as it was
    before = pose.orientation_dmp
    with pytest.raises(ValidationError, match=r"quaternions must be unit quaternions"):
        pose.fit(t, y, 2.0 * q)
    with pytest.raises(ValidationError, match=r"quaternions must be real numbers, got booleans"):
        pose.fit(t, y, np.ones(q.shape, dtype=bool))
    assert pose.orientation_dmp is before


def test_passing_a_half_turn_from_the_goal_agrees_with_an_independent_integration():
    # weights that push a start 2.8 rad from the goal on past pi: the short-way error jumps
    d = OrientationDMP(30, K, D, TAU)
    d.weights_ = np.zeros((3, 30))
    d.weights_[2, :8] = 3.0
    goal, start = np.array([1.0, 0, 0, 0]), Q.from_rotation_vector(np.array([0.0, 0.0, 2.8]))
    r = d.rollout(start, goal, dt=0.001)
    dist = Q.angular_distance(r.orientation, goal)
    assert dist.max() > np.pi - 1e-3  # it does reach the half turn (then goes the short way)
    assert np.all(np.sum(r.orientation[1:] * r.orientation[:-1], axis=1) > 0)
    qi, wi = independent_rollout(d, start, goal, r.t)
    # measured 2.6e-9 rad, 8.5e-9 rad/s by bench_pose_dmp.py --agreement (the crossing is located to 1e-13 in the step)
    assert Q.angular_distance(qi, r.orientation).max() < 1e-7
    assert np.abs(wi - r.angular_velocity).max() < 1e-6


# ------------------------------------------------------------- input-validation fixes


def test_transform_pose_refuses_a_nearly_closed_path(demo):
    t, y, q = demo
    closed = y.copy()
    closed[-1] = closed[0] + 1e-12  # 1e-12 m against a 0.58 m reach: round-off, not a direction
    with pytest.raises(ValidationError, match=r"positions must end away from where it starts.*start-to-goal vector"):
        transform_pose(closed, q, y[0], y[-1])
    with pytest.raises(ValidationError, match="must end away from where it starts"):
        PoseDMP().fit_transformed(t, closed, q, y[0], y[-1])


def test_pose_fit_takes_absolute_timestamps(demo, pose):
    t, y, q = demo
    shifted = dm.PoseDMP(n_basis=30, K=150.0, D=24.9, tau=5.0).fit(1.7e9 + t, y, q)
    np.testing.assert_array_equal(shifted.position_dmp.weights_, pose.position_dmp.weights_)
    assert shifted.position_dmp.demo_duration_ == pose.position_dmp.demo_duration_
    # the orientation part differentiates the times (omega, d omega/dt): it works on the grid
    # that the timestamps round from, not on their 2.4e-7 s rounding (which put the weights
    # 9e-8 of the largest off)
    w_ref = pose.orientation_dmp.weights_
    scale = np.abs(w_ref).max()
    np.testing.assert_allclose(shifted.orientation_dmp.weights_, w_ref, rtol=0, atol=1e-12 * scale)
    for times in (1.7e9 + 0.123456789 + t, t.astype(np.float32)):
        o = dm.OrientationDMP(30, 150.0, 24.9, 5.0).fit(times, q)
        np.testing.assert_allclose(o.weights_, w_ref, rtol=0, atol=1e-12 * scale)
        assert o.demo_duration_ == pytest.approx(5.0, abs=1e-6)


@pytest.mark.parametrize("how", ["fit", "fit_transformed"])
def test_pose_fit_warns_once_at_the_callers_line_of_times_too_coarse(demo, how):
    # float32 times at 1000 s (rounding 0.12 of a step) enter both parts' weights: one warning,
    # at this line; it came twice, from the orientation and the position fit's lines in pose.py
    import warnings

    from dmpmanifold.errors import TimePrecisionWarning

    t, y, q = demo
    t32 = (1000.0 + np.arange(t.size) * 1e-3).astype(np.float32)
    args = (t32, y, q) if how == "fit" else (t32, y, q, y[0], y[-1])
    with pytest.warns(TimePrecisionWarning, match=r"^times \(float32, 1000 s to 1005 s\) are stored only") as record:
        pose = getattr(PoseDMP(method="forcing"), how)(*args)
    assert [(w.category, w.filename) for w in record] == [(TimePrecisionWarning, __file__)]
    # the position fit, now silent, still differentiates the times as given: its weights are
    # those of a DMP's own (warning) fit
    y_fit = y if how == "fit" else transform_pose(y, q, y[0], y[-1])[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TimePrecisionWarning)
        np.testing.assert_array_equal(pose.position_dmp.weights_, dm.DMP(3, method="forcing").fit(t32, y_fit).weights_)
