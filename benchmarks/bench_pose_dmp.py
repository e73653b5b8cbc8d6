"""Pose DMP vs movement_primitives 0.9.1 CartesianDMP (run: python benchmarks/bench_pose_dmp.py).

Same pose demo (minimum-jerk arc for the position, a rest-to-rest turn plus a bump about a
second axis for the orientation, 5 s at 1 kHz), 30 basis functions, K = 150, D = 24.9,
tau = 5 s, roll-out at 1 kHz.

Like with like: the peer is ``CartesianDMP(smooth_scaling=True)`` with ``alpha_y = D`` and
``beta_y = K / D``, which is the same transformation system as ours (Hoffmann form, the
``- K e0 s`` term; the peer's forcing term is our ``K f``), the same phase
(``s(tau) = 0.01``), the same basis (centres equally spaced in time, overlap 0.8).
What differs is the numerics:

* ours: position = the exact linear roll-out operator of our DMP, fitted by the
  ``"trajectory"`` regression; orientation = RK4 in the goal-centred chart with one exact
  quaternion exponential per sample, fitted by the forcing regression (2nd-order finite
  differences, np.gradient);
* peer: ``imitate`` = forcing regression with first-order ``np.gradient`` spacing and
  pytransform3d's quaternion gradient; ``open_loop`` = Euler-type steps of ``int_dt = 1 ms``
  (Cython quaternion step, default RK4-Cython position step), ``q <- exp(dt omega) ⊗ q``.

Medians of repeats after warm-ups (time.perf_counter). The machine has 2 cores shared with
other work: timings are noisy, compare ratios within one run.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Callable

import numpy as np

from dmpmanifold.dmp import PoseDMP, minimum_jerk_arc
from dmpmanifold.dmp import quaternion as Q

K, D, TAU, N_BASIS, DT = 150.0, 24.9, 5.0, 30, 0.001


def median_time(fn: Callable[[], object], repeats: int, warmups: int = 1) -> float:
    for _ in range(warmups):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def orientation_demo(t: np.ndarray) -> np.ndarray:
    r = t / t[-1]
    m = 10 * r**3 - 15 * r**4 + 6 * r**5
    bump = 64 * r**3 * (1 - r) ** 3
    rv = np.stack((0.8 * m, 0.5 * bump, -0.6 * m + 0.3 * bump), axis=1)  # (T, 3)
    return Q.multiply(Q.from_rotation_vector(rv), Q.from_rotation_vector(np.array([0.1, 0.2, 0.3])))  # (T, 4)


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:9.2f} ms"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    R = args.repeats

    t, y = minimum_jerk_arc(duration=TAU, dt=DT)
    q = orientation_demo(t)
    start_p, goal_p = y[0] + np.array([0.05, -0.05, 0.0]), y[-1] + np.array([-0.1, 0.15, 0.05])
    start_q = Q.multiply(Q.from_rotation_vector(np.array([0.2, -0.1, 0.0])), q[0])
    goal_q = Q.multiply(Q.from_rotation_vector(np.array([-0.4, 0.6, 0.3])), q[-1])
    print(f"python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} cores (shared: noisy timings)")
    print(f"demo: {len(t)} samples, {TAU} s at {1 / DT:.0f} Hz, demo turn "
          f"{np.degrees(Q.angular_distance(q[0], q[-1])):.1f} deg; new goal turned "
          f"{np.degrees(Q.angular_distance(goal_q, q[-1])):.1f} deg from the demo's, start "
          f"{np.degrees(Q.angular_distance(start_q, q[0])):.1f} deg; n_basis={N_BASIS}, K={K}, D={D}, tau={TAU}")

    # ------------------------------------------------------------------ ours
    def ours_fit() -> PoseDMP:
        return PoseDMP(n_basis=N_BASIS, K=K, D=D, tau=TAU).fit(t, y, q)

    ours = ours_fit()
    fit_ours = median_time(ours_fit, R)
    roll_ours = median_time(lambda: ours.rollout(start_p, start_q, goal_p, goal_q, dt=DT), R)
    roll_ours_rot = median_time(lambda: ours.orientation_dmp.rollout(start_q, goal_q, dt=DT), R)
    rep = ours.rollout(dt=DT)
    new = ours.rollout(start_p, start_q, goal_p, goal_q, dt=DT)

    # ------------------------------------------------------------------ peer
    try:
        import movement_primitives
        from movement_primitives.dmp import CartesianDMP
        from movement_primitives.dmp._cartesian_dmp import DEFAULT_CARTESIAN_DMP_STEP_FUNCTION
    except ImportError as exc:  # pragma: no cover - depends on the environment
        print(f"movement_primitives not importable ({exc}): comparison skipped")
        return

    Y = np.hstack((y, q))  # (T, 7): x, y, z, qw, qx, qy, qz

    def make_peer() -> CartesianDMP:
        m = CartesianDMP(execution_time=TAU, dt=DT, n_weights_per_dim=N_BASIS, int_dt=DT, smooth_scaling=True)
        m.alpha_y = np.full(6, D)
        m.beta_y = np.full(6, K / D)
        return m

    def peer_fit() -> CartesianDMP:
        m = make_peer()
        m.imitate(t, Y)
        return m

    peer = peer_fit()
    fit_peer = median_time(peer_fit, R)

    def peer_roll(sp, sq, gp, gq):
        peer.configure(start_y=np.r_[sp, sq], goal_y=np.r_[gp, gq])
        return peer.open_loop()

    roll_peer = median_time(lambda: peer_roll(start_p, start_q, goal_p, goal_q), R)
    _, P_rep = peer_roll(y[0], q[0], y[-1], q[-1])
    _, P_new = peer_roll(start_p, start_q, goal_p, goal_q)
    n = min(len(t), len(P_new))
    print(f"movement_primitives {movement_primitives.__version__}, quaternion step: {DEFAULT_CARTESIAN_DMP_STEP_FUNCTION}")

    def pos_err(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
        d = np.linalg.norm(a[:n] - b[:n], axis=1) * 1e3
        return float(np.sqrt(np.mean(d**2))), float(d.max())

    def ang_err(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
        d = np.degrees(Q.angular_distance(a[:n], b[:n]))
        return float(np.sqrt(np.mean(d**2))), float(d.max())

    print("\n== reproduction of the demo (RMS / max over the trajectory)")
    for name, pos, rot in (("ours", rep.position, rep.orientation), ("peer", P_rep[:, :3], P_rep[:, 3:])):
        pr_, pm = pos_err(pos, y)
        ar, am = ang_err(rot, q)
        print(f"{name}: position {pr_:.5f} / {pm:.5f} mm   orientation {ar:.2e} / {am:.2e} deg")

    print("\n== agreement ours vs peer at a new start and goal (both position and orientation changed)")
    pr_, pm = pos_err(new.position, P_new[:, :3])
    ar, am = ang_err(new.orientation, P_new[:, 3:])
    print(f"position difference    RMS {pr_:.4f} mm, max {pm:.4f} mm  (reach {np.linalg.norm(goal_p - start_p) * 1e3:.0f} mm)")
    print(f"orientation difference RMS {ar:.4f} deg, max {am:.4f} deg  (turn {np.degrees(Q.angular_distance(start_q, goal_q)):.1f} deg)")
    end_ours = np.degrees(Q.angular_distance(new.orientation[-1], goal_q))
    end_peer = np.degrees(Q.angular_distance(P_new[n - 1, 3:], goal_q))
    print(f"orientation error to the goal at t = tau: ours {end_ours:.3f} deg, peer {end_peer:.3f} deg "
          "(the DMP has not settled at tau: s(tau) = 0.01)")
    norm_dev = float(np.max(np.abs(np.linalg.norm(new.orientation, axis=1) - 1.0)))
    norm_dev_peer = float(np.max(np.abs(np.linalg.norm(P_new[:, 3:], axis=1) - 1.0)))
    print(f"max | |q| - 1 |: ours {norm_dev:.1e}, peer {norm_dev_peer:.1e}")

    print("\n== time (median of %d)                 ours          peer     peer/ours" % R)
    print(f"fit (position + orientation)   {ms(fit_ours)}  {ms(fit_peer)}   {fit_peer / fit_ours:7.1f}x")
    print(f"rollout (position + orient.)   {ms(roll_ours)}  {ms(roll_peer)}   {roll_peer / roll_ours:7.1f}x")
    print(f"  of which our orientation     {ms(roll_ours_rot)}")
    tot_o, tot_p = fit_ours + roll_ours, fit_peer + roll_peer
    print(f"fit + rollout                  {ms(tot_o)}  {ms(tot_p)}   {tot_p / tot_o:7.1f}x")


if __name__ == "__main__":
    main()
