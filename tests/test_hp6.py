"""Tests of the Motoman HP6 robot model (dmpmanifold.robots.hp6), with the throw's holder law
(dmpmanifold.tasks.throw.holder) as the orientation where a test needs one."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from dmpmanifold.errors import ValidationError
from dmpmanifold.robots import hp6 as A
from dmpmanifold.tasks.throw import holder as H

SRC = Path(__file__).resolve().parents[1] / "src"
L = H.HOLDER_ORIENTATION  # the throw's orientation law

HP6 = A.DEFAULT_HP6
Q0 = HP6.q0
GAMMA = np.arctan2(-HP6.d4, HP6.a3)  # fixed angle of the U-to-wrist link from x3


def cylindrical(R, beta, h):
    return np.stack(np.broadcast_arrays(R * np.cos(beta), R * np.sin(beta), h), axis=-1)


def box_grid(n_R=5, n_beta=7, n_h=11):
    R, b, h = np.meshgrid(
        np.linspace(0.5, 0.7, n_R), np.radians(np.linspace(-45, 45, n_beta)), np.linspace(0.4, 1.4, n_h),
        indexing="ij",
    )
    return cylindrical(R, b, h)  # (n_R, n_beta, n_h, 3)


def min_jerk_line(start, goal, duration, n=501, t=None):
    """Minimum-jerk straight line reaching ``goal`` at ``duration`` (held after it on ``t``)."""
    t = np.linspace(0.0, duration, n) if t is None else t
    u = np.clip(t / duration, 0.0, 1.0)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    return t, np.asarray(start) + (np.asarray(goal) - np.asarray(start)) * s[:, None]


# ------------------------------------------------------------------------------ FK


def test_fk_mastering_pose_matches_hand_computation():
    # By hand from the DH table at q0 = [0, -pi/2, 0, 0, -pi/2, 0], frame 0 at the L axis:
    #   joint 1: L axis a1 = 0.150 forward of the S axis      -> (0.150, 0, 0)
    #   joint 2: theta = -pi/2 points the upper arm straight up -> U axis at (0.150, 0, 0.570)
    #   joint 3: a3 = 0.155 further up along the arm            -> (0.150, 0, 0.725)
    #            z3 points backward (-x), d4 = -0.635 along it   -> wrist centre (0.785, 0, 0.725)
    #   joint 5: theta = -pi/2 turns z5 up; d6 = -0.095 along z5 -> flange (0.785, 0, 0.630),
    #            and alpha6 = pi flips z6 to face down (-z); x6 = +x, y6 = -y.
    #   tool:    0.06 along z6 (down)                            -> ball (0.785, 0, 0.570)
    #   world:   + base_height 0.45 in z.
    tool = A.forward_kinematics(Q0)
    np.testing.assert_allclose(tool[:3, 3], [0.785, 0.0, 1.02], atol=1e-12)
    np.testing.assert_allclose(tool[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    np.testing.assert_allclose(A.forward_kinematics(Q0, frame="flange")[:3, 3], [0.785, 0, 1.08], atol=1e-12)
    np.testing.assert_allclose(A.forward_kinematics(Q0, frame="wrist")[:3, 3], [0.785, 0, 1.175], atol=1e-12)
    np.testing.assert_allclose(tool[3], [0, 0, 0, 1])


def test_fk_L_forward_rotates_whole_arm_about_L_axis():
    # L = +90 deg (q2 = 0) tilts the upper arm forward to horizontal: every point of the
    # mastering pose turns about the L axis (x = 0.15, z = 0.45): (dx, dz) -> (dz, -dx).
    # Ball at q0 is (dx, dz) = (0.635, 0.570) from the L axis -> (0.570, -0.635).
    q = Q0 + np.array([0, np.pi / 2, 0, 0, 0, 0])
    p = A.forward_kinematics(q)[:3, 3]
    np.testing.assert_allclose(p, [0.15 + 0.570, 0.0, 0.45 - 0.635], atol=1e-12)
    assert A.to_controller(q)[1] == pytest.approx(np.pi / 2)  # L positive = forward


def test_fk_S_positive_turns_to_plus_y():
    q = Q0 + np.array([0.3, 0, 0, 0, 0, 0])
    p = A.forward_kinematics(q)[:3, 3]
    assert np.arctan2(p[1], p[0]) == pytest.approx(0.3)
    assert np.hypot(p[0], p[1]) == pytest.approx(0.785)


def test_link_frames_shape_and_consistency():
    q = np.tile(Q0, (3, 2, 1))
    frames = A.link_frames(q)
    assert frames.shape == (3, 2, 8, 4, 4)
    np.testing.assert_allclose(frames[..., 7, :, :], A.forward_kinematics(q))
    np.testing.assert_allclose(frames[0, 0, 0, :3, 3], [0, 0, HP6.base_height])
    rng = np.random.default_rng(2)
    qs = rng.uniform(-np.pi, np.pi, (3, 4, 6))
    batch = A.forward_kinematics(qs)
    for idx in np.ndindex(3, 4):
        np.testing.assert_array_equal(batch[idx], A.forward_kinematics(qs[idx]))


# ------------------------------------------------------------------------------ IK

angles = st.floats(-np.pi, np.pi, allow_nan=False)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    st.tuples(
        st.floats(np.radians(-170), np.radians(170)),
        st.floats(-np.pi / 2 - np.radians(90), -np.pi / 2 + np.radians(155)),
        st.floats(GAMMA - np.pi + 0.05, GAMMA - 0.05),  # elbow up, not stretched/folded
        st.floats(np.radians(-179), np.radians(179)),  # R strictly inside its +-180 deg range
        st.floats(np.radians(-135), np.radians(135)),
        angles,
    )
)
def test_fk_ik_round_trip(qt):
    q = np.array(qt)
    assume(abs(np.sin(q[4])) > 0.05)
    pose = A.forward_kinematics(q)
    wrist = A.forward_kinematics(q, frame="wrist")[:3, 3]
    # front branch: the wrist centre lies on the q1 side of the S axis
    assume(wrist[0] * np.cos(q[0]) + wrist[1] * np.sin(q[0]) > 0.05)
    q_ik, ok = A.inverse_kinematics(pose[:3, 3], pose[:3, :3], q_ref=q)
    assert ok
    back = A.forward_kinematics(q_ik)
    np.testing.assert_allclose(back[:3, 3], pose[:3, 3], atol=1e-9)
    np.testing.assert_allclose(back[:3, :3], pose[:3, :3], atol=1e-9)
    # with q as reference the branch, flip and wraps are q's own
    np.testing.assert_allclose(q_ik, q, atol=1e-7)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(0.3, 0.75),
    st.floats(-np.pi / 4, np.pi / 4),
    st.floats(0.1, 1.5),
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
)
def test_fk_ik_round_trip_perturbed_throw_orientation(R, beta, h, tilt, roll):
    # Orientations off the throwing convention (out-of-plane tilt and roll): R and T nonzero.
    p = cylindrical(np.float64(R), np.float64(beta), np.float64(h))
    rot = H.throw_orientation(p) @ A.rot_y(np.float64(tilt)) @ A.rot_z(np.float64(roll))
    q, ok = A.inverse_kinematics(p, rot)
    assume(ok)
    pose = A.forward_kinematics(q)
    np.testing.assert_allclose(pose[:3, 3], p, atol=1e-9)
    np.testing.assert_allclose(pose[:3, :3], rot, atol=1e-9)


def test_ik_batch_equals_loop():
    rng = np.random.default_rng(1)
    p = cylindrical(rng.uniform(0.4, 0.8, (4, 5)), rng.uniform(-1, 1, (4, 5)), rng.uniform(0.2, 1.4, (4, 5)))
    rot = H.throw_orientation(p) @ A.rot_z(rng.uniform(-1, 1, (4, 5)))
    ref = Q0 + rng.normal(0, 0.3, (4, 5, 6))
    q, ok = A.inverse_kinematics(p, rot, q_ref=ref)
    assert q.shape == (4, 5, 6) and ok.shape == (4, 5)
    for i in range(4):
        for j in range(5):
            qi, oki = A.inverse_kinematics(p[i, j], rot[i, j], q_ref=ref[i, j])
            assert oki == ok[i, j]
            np.testing.assert_array_equal(qi, q[i, j])
    # broadcasting one rotation over many positions
    q_b, _ = A.inverse_kinematics(p, rot[0, 0])
    q_l, _ = A.inverse_kinematics(p[2, 3], rot[0, 0])
    np.testing.assert_array_equal(q_b[2, 3], q_l)


def test_ik_mastering_pose_and_reference_picks_wrist_flip():
    pose = A.forward_kinematics(Q0)
    q, ok = A.inverse_kinematics(pose[:3, 3], pose[:3, :3])
    assert ok
    np.testing.assert_allclose(q, Q0, atol=1e-12)
    flipped = Q0 + np.array([0, 0, 0, np.pi, 0, np.pi])
    flipped[4] = -Q0[4]
    q_f, ok = A.inverse_kinematics(pose[:3, 3], pose[:3, :3], q_ref=flipped)
    np.testing.assert_allclose(A.forward_kinematics(q_f), pose, atol=1e-12)
    assert q_f[4] == pytest.approx(np.pi / 2)
    assert abs(abs(q_f[3]) - np.pi) < 1e-12


def test_ik_wrist_singularity_still_exact():
    # Straight wrist (q5 = 0): q4 + q6 is all that is defined; FK must still match.
    q = np.array([0.2, -1.2, -0.3, 0.7, 0.0, -0.4])
    pose = A.forward_kinematics(q)
    q_ik, ok = A.inverse_kinematics(pose[:3, 3], pose[:3, :3])
    assert ok
    np.testing.assert_allclose(A.forward_kinematics(q_ik), pose, atol=1e-9)


def test_unreachable_points_flagged_not_raised():
    rot = np.diag([1.0, -1.0, -1.0])  # facing down, as at q0
    p = np.array(
        [
            [2.0, 0.0, 1.0],  # beyond the 1.37 m reach
            [0.785, 0.0, 1.02],  # the mastering pose: reachable
            [0.15, 0.0, 0.45 - 0.155],  # wrist centre on the L axis: inside the folded-elbow hole
        ]
    )
    q, ok = A.inverse_kinematics(p, rot)
    np.testing.assert_array_equal(ok, [False, True, False])
    assert np.all(np.isnan(q[~ok])) and np.all(np.isfinite(q[ok]))
    r = A.reach_check(p, rot)
    np.testing.assert_array_equal(r.ok, [False, True, False])


# ------------------------------------------------------------------------------ conventions


def test_controller_mapping():
    np.testing.assert_allclose(A.to_controller(Q0), np.zeros(6))
    straight = Q0.copy()
    straight[4] = 0.0
    assert np.degrees(A.to_controller(straight)[4]) == pytest.approx(90.0)  # B centre of +225/-45
    q = np.random.default_rng(0).normal(size=(7, 6))
    np.testing.assert_allclose(A.from_controller(A.to_controller(q)), q)
    mirrored = A.HP6(joint_signs=(1, -1, 1, 1, 1, 1))
    np.testing.assert_allclose(A.from_controller(A.to_controller(q, arm=mirrored), arm=mirrored), q)
    np.testing.assert_allclose(mirrored.dh_upper_limits[1], Q0[1] + np.radians(90))


def test_joint_limit_margin_signs():
    margin = A.joint_limit_margin(Q0)
    np.testing.assert_allclose(np.degrees(margin), [170, 90, 175, 180, 45, 360])
    q = Q0 + np.radians([175, 0, 0, 0, 0, 0])
    assert np.degrees(A.joint_limit_margin(q)[0]) == pytest.approx(-5.0)


def test_throw_orientation_convention():
    p = box_grid(3, 5, 6).reshape(-1, 3)
    rot = H.throw_orientation(p)
    eye = np.broadcast_to(np.eye(3), rot.shape)
    np.testing.assert_allclose(np.swapaxes(rot, -1, -2) @ rot, eye, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rot), 1.0)
    beta = np.arctan2(p[:, 1], p[:, 0])
    # 0 deg at 0.5 m, +100 deg per metre: -10 deg at h = 0.4 m, straight up at 1.4 m
    elevation = np.radians(0.0 + 100.0 * (p[:, 2] - 0.5))
    ce, se = np.cos(elevation), np.sin(elevation)
    expected = np.stack([ce * np.cos(beta), ce * np.sin(beta), se], -1)
    np.testing.assert_allclose(rot[:, :, 2], expected, atol=1e-12)
    np.testing.assert_allclose(H.approach_elevation(p[:, 2]), elevation, atol=1e-12)
    assert H.approach_elevation(3.0) == pytest.approx(np.pi / 2)  # clipped: never past vertical
    q, ok = A.inverse_kinematics(p, rot)
    assert ok.all()
    np.testing.assert_allclose(q[:, 0], beta, atol=1e-12)  # S = azimuth
    np.testing.assert_allclose(q[:, [3, 5]], 0.0, atol=1e-9)  # R = T = 0: wrist only bends


# ------------------------------------------------------------------------------ workspace


def test_whole_meta_box_reachable_with_margins():
    r = A.reach_check(box_grid(11, 19, 21), L)
    assert r.ok.all()
    assert np.degrees(r.limit_margin.min()) > 35.0
    assert r.wrist_sin.min() > 0.7  # q5 stays in ~[50, 83] deg
    assert r.elbow_sin.min() > 0.25  # most folded at the low, close corner (R 0.5, h 0.4)
    # L and U stay far from their stops: the verdict holds with their signs mirrored
    assert A.reach_check(box_grid(11, 19, 21), L, arm=A.HP6(joint_signs=(1, -1, -1, 1, 1, 1))).ok.all()


def test_fixed_orientations_fail_the_box():
    # Why the approach tilts with height (dmpmanifold.tasks.throw.holder's docstring): a horizontal approach puts the
    # wrist through straight inside the box, a 45 deg tilt runs B into its stop.
    grid = box_grid(5, 3, 41)
    flat = A.reach_check(grid, H.HolderOrientation(elevation_slope_deg_per_m=0.0))
    assert flat.wrist_sin.min() < 0.02
    tilted = A.reach_check(grid, H.HolderOrientation(elevation_ref_deg=45.0, elevation_slope_deg_per_m=0.0))
    assert not tilted.ok.all()
    assert tilted.limit_margin[..., 4].min() < 0


# ------------------------------------------------------------------------------ trajectories


def test_trajectory_feasible_slow_throw():
    t, p = min_jerk_line([0.45, 0.0, 0.30], [0.6, 0.0, 0.9], 5.0)
    rep = A.check_trajectory(t, p, L)
    assert rep.ok is True and rep.ik_ok is True and rep.reason == "ok"
    assert rep.limit_margin.shape == (6,) and rep.speed_ratio.shape == (6,)
    assert np.all(rep.speed_ratio < 0.3)
    assert rep.wrist_sin_min > 0.5
    traj = rep.trajectory
    np.testing.assert_allclose(A.forward_kinematics(traj.q)[:, :3, 3], p, atol=1e-9)
    np.testing.assert_allclose(traj.qdot, np.gradient(traj.q, t, axis=0))


def test_trajectory_too_fast_is_caught():
    t, p = min_jerk_line([0.45, 0.0, 0.30], [0.6, 0.0, 0.9], 0.25)
    rep = A.check_trajectory(t, p, L)
    assert rep.ik_ok is True and rep.ok is False
    assert rep.speed_ratio.max() > 1.0
    fastest = A.JOINT_NAMES[int(np.argmax(rep.speed_ratio))]
    assert f"joint {fastest} speed" in rep.reason
    assert rep.speed_ratio[rep.worst_joint] == rep.speed_ratio.max()
    # a speed reserve makes the slow throw fail too when it is demanded beyond its use
    t5, p5 = min_jerk_line([0.45, 0.0, 0.30], [0.6, 0.0, 0.9], 5.0)
    assert A.check_trajectory(t5, p5, L, max_speed_ratio=0.01).ok is False


def test_trajectory_outside_limits_is_caught():
    # Swing the ball round the base at R 0.6, h 0.9 to beta = 175 deg: S beyond +170 deg.
    t = np.linspace(0.0, 5.0, 501)
    beta = np.radians(175.0) * t / t[-1]
    p = cylindrical(0.6, beta, 0.9)
    rep = A.check_trajectory(t, p, L)
    assert rep.ik_ok is True and rep.ok is False
    assert np.degrees(rep.limit_margin[0]) == pytest.approx(-5.0, abs=1e-6)
    assert rep.worst_joint == 0 and rep.worst_time == pytest.approx(5.0)
    assert "joint S beyond its limit by 5.0 deg" in rep.reason
    # S speed is the constant swing rate
    np.testing.assert_allclose(rep.trajectory.qdot[:, 0], np.radians(35.0), rtol=1e-9)


def test_trajectory_unwraps_and_follows_wrist_through_straight():
    t = np.linspace(0.0, 5.0, 1001)
    p = np.broadcast_to([0.6, 0.0, 0.9], (t.size, 3))
    # Spin the cup twice about its own axis: T must run continuously past +-180 deg.
    rot = H.throw_orientation(p) @ A.rot_z(2 * np.pi * 2 * t / t[-1] - 2 * np.pi)
    traj = A.joint_trajectory(t, p, rot)
    assert traj.ik_ok.all()
    assert np.max(np.abs(np.diff(traj.q, axis=0))) < 0.05
    assert np.ptp(traj.q[:, 5]) == pytest.approx(4 * np.pi, rel=1e-6)
    # In-plane bend through the straight wrist (q5 = 0): no pi jump of R and T.
    e = np.radians(np.linspace(-60, 60, t.size))
    approach = np.stack([np.cos(e), 0 * e, np.sin(e)], -1)
    rot2 = A.rot_y(-(e + np.pi / 2)) @ np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(rot2[:, :, 2], approach, atol=1e-12)
    traj2 = A.joint_trajectory(t, np.broadcast_to([0.75, 0.0, 1.1], (t.size, 3)), rot2)
    assert traj2.ik_ok.all()
    assert traj2.q[:, 4].min() < 0 < traj2.q[:, 4].max()
    assert np.max(np.abs(np.diff(traj2.q, axis=0))) < 0.01


def test_check_trajectory_batch_equals_single():
    t, p1 = min_jerk_line([0.45, 0.0, 0.30], [0.6, 0.0, 0.9], 5.0)
    _, p2 = min_jerk_line([0.45, 0.0, 0.30], cylindrical(0.7, np.radians(40), 1.3), 0.4, t=t)
    _, p3 = min_jerk_line([0.45, 0.0, 0.30], [1.5, 0.0, 1.0], 5.0)  # leaves the reach
    batch = A.check_trajectory(t, np.stack([p1, p2, p3]), L)
    assert batch.ok.shape == (3,) and batch.limit_margin.shape == (3, 6)
    np.testing.assert_array_equal(batch.ok, [True, False, False])
    np.testing.assert_array_equal(batch.ik_ok, [True, True, False])
    assert batch.n_ik_failed[2] > 0 and "IK failed" in batch.reason[2]
    for i, p in enumerate((p1, p2, p3)):
        single = A.check_trajectory(t, p, L)
        assert single.ok == batch.ok[i] and single.reason == batch.reason[i]
        np.testing.assert_allclose(single.limit_margin, batch.limit_margin[i])
        np.testing.assert_allclose(single.speed_ratio, batch.speed_ratio[i])
        assert single.worst_joint == batch.worst_joint[i]
        np.testing.assert_allclose(single.trajectory.q, batch.trajectory.q[i])


def test_check_trajectory_chunking_is_invisible():
    rng = np.random.default_rng(3)
    goals = cylindrical(rng.uniform(0.5, 0.7, 7), rng.uniform(-0.8, 0.8, 7), rng.uniform(0.4, 1.4, 7))
    t = np.linspace(0.0, 1.0, 101)
    p = np.stack([min_jerk_line([0.45, 0.0, 0.30], g, 1.0, t=t)[1] for g in goals])
    whole = A.check_trajectory(t, p, L)
    pieces = A.check_trajectory(t, p, L, chunk_samples=250, keep_trajectory=False)  # 2 per chunk
    assert pieces.trajectory is None
    np.testing.assert_array_equal(whole.ok, pieces.ok)
    np.testing.assert_array_equal(whole.worst_joint, pieces.worst_joint)
    np.testing.assert_allclose(whole.speed_ratio, pieces.speed_ratio)
    np.testing.assert_allclose(whole.limit_margin, pieces.limit_margin)
    assert whole.reason == pieces.reason


def test_reach_check_single_point():
    r = A.reach_check([0.6, 0.0, 0.9], L)
    assert r.ok and r.q.shape == (6,) and r.limit_margin.shape == (6,)
    assert not A.reach_check([0.6, 0.0, 0.9], L, min_limit_margin=np.radians(60)).ok


# ------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: A.forward_kinematics([0.0] * 5), "q"),
        (lambda: A.forward_kinematics([np.nan] * 6), "q"),
        (lambda: A.forward_kinematics(Q0, frame="elbow"), "frame"),
        (lambda: A.inverse_kinematics([0.6, 0.0], np.eye(3)), "position"),
        (lambda: A.inverse_kinematics([0.6, np.nan, 0.9], np.eye(3)), "position"),
        (lambda: A.inverse_kinematics([0.6, 0.0, 0.9], np.eye(3) * 2), "rotation"),
        (lambda: A.inverse_kinematics([0.6, 0.0, 0.9], np.eye(4)), "rotation"),
        (lambda: A.inverse_kinematics(np.zeros((4, 3)), np.tile(np.eye(3), (3, 1, 1))), "position"),
        (lambda: A.inverse_kinematics([0.6, 0.0, 0.9], np.eye(3), q_ref=[0.0] * 4), "q_ref"),
        (lambda: H.throw_orientation([[0.6, 0.0, np.inf]]), "position"),
        (lambda: A.reach_check([[0.6, 0.0]], L), "points"),
        (lambda: A.joint_trajectory([0.0, 1.0, 1.0], np.zeros((3, 3)) + 0.6, L), "times"),
        (lambda: A.joint_trajectory([0.0, 1.0], np.zeros((3, 3)) + 0.6, L), "positions"),
        (lambda: A.check_trajectory([0.0, 1.0], np.full((2, 3), np.nan), L), "positions"),
        (lambda: A.check_trajectory([[0.0, 1.0]], np.zeros((2, 3)), L), "times"),
        (lambda: A.joint_trajectory([0.0, 1.0], np.full((2, 3), 0.6), L, q_ref=np.zeros((2, 6))), "q_ref"),
        (lambda: A.check_trajectory([0.0, 1.0], np.full((2, 3), 0.6), np.eye(3)[None]), "orientation"),
        (lambda: A.check_trajectory([0.0, 1.0], np.full((2, 3), 0.6), L, max_speed_ratio=0), "max_speed_ratio"),
        # the robot has no orientation of its own, and a law's result is checked
        (lambda: A.check_trajectory([0.0, 1.0], np.full((2, 3), 0.6), None), "orientation is required"),
        (lambda: A.reach_check([0.6, 0.0, 0.9], None), "orientation is required"),
        (lambda: A.joint_trajectory([0.0, 1.0], np.full((2, 3), 0.6), lambda p, arm: np.eye(3)), "the law returned"),
        (lambda: A.reach_check([0.6, 0.0, 0.9], lambda p, arm: 2 * np.eye(3)), "orientation"),
        (lambda: A.FixedOrientation(np.eye(3)[None]), "rotation"),
        (lambda: H.HolderOrientation(elevation_slope_deg_per_m=np.nan), "elevation_slope_deg_per_m"),
        (lambda: H.throw_orientation([0.6, 0.0, 0.9], holder="up"), "holder"),
        (lambda: A.HP6(base_height=-1.0), "base_height"),
        (lambda: A.HP6(joint_signs=(1, 1, 1, 1, 1, 2)), "joint_signs"),
    ],
)
def test_bad_input_raises_value_error_naming_argument(call, name):
    with pytest.raises(ValueError, match=name) as info:
        call()
    assert isinstance(info.value, ValidationError)


# ------------------------------------------------------------------------------ layering, reference


def test_robot_model_imports_no_task_engine_vision_or_study():
    code = "import dmpmanifold.robots.hp6, sys; print('\\n'.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False,
                         env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr[-2000:]
    mods = [m for m in out.stdout.splitlines() if m.startswith("dmpmanifold")]
    bad = ("dmpmanifold.tasks.throw", "dmpmanifold.tasks.throw.engine", "dmpmanifold.tasks.throw.vision", "dmpmanifold.study", "dmpmanifold.tasks",
           "dmpmanifold.core", "dmpmanifold.cli")
    assert [m for m in mods if m.startswith(bad)] == []
    assert "dmpmanifold.robots.hp6" in mods


# IK of throw points with the holder law, recorded with the throwing package's own HP6 model
# (dmpmanifold.tasks.throw.arm, before the robot model moved to robots/): the throw's numbers must not move.
_REFERENCE_IK = [
    ([0.6184808436607272, -0.4604265724722594, 0.1532655811170531],
     [-0.6399380843203231, -0.8637300149677232, -0.9133759844133498, 0.0, 1.015276572290861, 0.0]),
    ([0.30826381776426454, 0.6265404784005448, 1.2865822504610382],
     [1.1135615907069567, -1.7886306465596036, -0.26002406572160663, 0.0, 1.4150347567860797, 0.0]),
    ([0.6033178878835899, 0.4589931219679968, 0.8067124889050497],
     [0.6503656716146929, -1.7751038912499837, -0.887252585842965, 0.0, 1.218259300225847, 0.0]),
    ([0.7675362118938841, 0.6317071082430643, 0.10356005022119252],
     [0.6886281100441376, -0.6538296208485035, -0.4636072531412616, 0.0, 0.688655718079539, 0.0]),
]
# joint vectors of the typical throw's motion to (R, beta, h) = (0.5 m, -45 deg, 0.4 m) at
# t = 0, (0.6 m, 8 deg, 0.9 m) at t = 2.5 s and (0.7 m, 45 deg, 1.4 m) at t = 5 s (same record)
_REFERENCE_THROW = [
    (0, 0, [0.0, -0.8754881590376753, -1.4092004267096825, 0.0, 1.5460032338287184, 0.0]),
    (1, 2500, [0.0234578882072469, -1.1701470974079748, -1.1873403617587828, 0.0, 1.2022131685547344, 0.0]),
    (2, 5000, [0.7853981176208238, -1.6805425409822257, 0.00784657129028643, 0.0, 1.453203264794816, 0.0]),
]


def test_throw_ik_through_the_robot_model_equals_the_recorded_reference():
    # R and T were ~1e-16 round-off in the record; 1e-14 rad is far below any effect and
    # above the last-bit differences between numpy builds.
    p = np.array([pos for pos, _ in _REFERENCE_IK])
    q, ok = A.inverse_kinematics(p, L)
    assert ok.all()
    np.testing.assert_allclose(q, [qq for _, qq in _REFERENCE_IK], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(q, A.inverse_kinematics(p, H.throw_orientation(p))[0])  # law == its rotations
    from dmpmanifold.tasks.throw.throw import default_task

    roll = default_task().motion(np.array([0.5, 0.6, 0.7]), np.radians([-45.0, 8.0, 45.0]), np.array([0.4, 0.9, 1.4]))
    traj = A.joint_trajectory(roll.t, roll.position, L)
    # the motion itself is the typical throw's fit: ill-conditioned (cond ~2e5), so summing
    # L r in another order moves it by ~1e-13 m (2026-12-23, matrix-vector products); 1e-12 rad
    # still catches any change of the kinematics or the motion
    for b, k, qq in _REFERENCE_THROW:
        np.testing.assert_allclose(traj.q[b, k], qq, rtol=0, atol=1e-12)


def test_fixed_orientation_is_a_law_like_its_rotations():
    down = A.mastering_flange_rotation()
    np.testing.assert_allclose(down, np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    law = A.FixedOrientation(down)
    t, p = min_jerk_line([0.5, 0.0, 0.6], [0.7, 0.1, 0.6], 2.0)
    by_law = A.check_trajectory(t, p, law)
    by_array = A.check_trajectory(t, p, np.broadcast_to(down, p.shape + (3,)))
    np.testing.assert_array_equal(by_law.trajectory.q, by_array.trajectory.q)
    assert by_law.ok == by_array.ok and by_law.reason == by_array.reason
