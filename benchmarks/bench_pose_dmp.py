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

``--agreement``: no timing; the accuracy parts above, and our orientation roll-out against an
independent ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-11, on ``q`` in R^4 with scipy's
``Rotation`` for the error; the reference of tests/test_pose_dmp.py) at the tests' new start
and goal, and for the tests' motion pushed past a half turn from its goal (deterministic, ~1 min).

``--pour3d``: instead, the cost of one plan of ``examples/pour3d`` (``TaskAdapter.plan`` of the
example's task map, fitted on its measured.csv) against the same task with its typical's
positions alone (the orientation columns left out of typical.csv), at the centre of the task
box; docs/your_own_task.md quotes both. ``--pour3d --repeats 1`` checks it runs.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Callable

import numpy as np

from dmpmanifold.dmp import OrientationDMP, PoseDMP, minimum_jerk_arc
from dmpmanifold.dmp import quaternion as Q
from dmpmanifold.dmp.basis import forcing_features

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


def independent_rollout(d: OrientationDMP, start: np.ndarray, goal: np.ndarray,
                        t_eval: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """solve_ivp (DOP853) of tau eta' = K e - D eta - K e0 s + K f, q' = (eta/tau) ⊗ q / 2, on q in R^4.

    The error e is scipy's rotation vector of g ⊗ q̄ (its ``Rotation``, scalar-last): nothing of
    our quaternion module or chart is used. Returns the unit quaternions (T, 4) and omega (T, 3).
    """
    from scipy.integrate import solve_ivp
    from scipy.spatial.transform import Rotation

    def rot(q: np.ndarray) -> Rotation:  # w-first to scipy's scalar-last
        return Rotation.from_quat(np.concatenate((q[..., 1:], q[..., :1]), axis=-1))

    def err(qq: np.ndarray) -> np.ndarray:
        return (rot(goal) * rot(qq).inv()).as_rotvec()

    e0 = err(start)

    def rhs(tt: float, y: np.ndarray) -> np.ndarray:
        qq, eta = y[:4] / np.linalg.norm(y[:4]), y[4:]
        s = np.exp(-d.eps * tt / d.tau)
        f = (forcing_features(np.array([s]), d.centres, d.widths) @ d.weights_.T)[0]
        deta = (d.K * err(qq) - d.D * eta - d.K * e0 * s + d.K * f) / d.tau
        w = eta / d.tau
        qw, qx, qy, qz = y[:4]
        dq = 0.5 * np.array([-w @ y[1:4], w[0] * qw + w[1] * qz - w[2] * qy,
                             w[1] * qw + w[2] * qx - w[0] * qz, w[2] * qw + w[0] * qy - w[1] * qx])
        return np.concatenate((dq, deta))

    sol = solve_ivp(rhs, (0.0, t_eval[-1]), np.concatenate((start, np.zeros(3))), method="DOP853",
                    t_eval=t_eval, rtol=1e-11, atol=1e-12)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    qi = sol.y[:4].T
    return qi / np.linalg.norm(qi, axis=1, keepdims=True), sol.y[4:].T / d.tau


def print_agreement(ours: PoseDMP) -> None:
    """Our orientation roll-out against :func:`independent_rollout` (the two cases of the tests)."""
    d = ours.orientation_dmp
    start = Q.from_rotation_vector(np.array([0.3, -0.2, 0.1]))
    goal = Q.from_rotation_vector(np.array([-0.5, 0.9, 0.4]))
    # past a half turn: weights that push a start 2.8 rad from the goal on past pi
    past = OrientationDMP(N_BASIS, K, D, TAU)
    past.weights_ = np.zeros((3, N_BASIS))
    past.weights_[2, :8] = 3.0
    cases = (("the fitted demo at a new start and goal", d, start, goal),
             ("a motion pushed past a half turn from its goal", past, Q.from_rotation_vector(np.array([0.0, 0.0, 2.8])),
              np.array([1.0, 0.0, 0.0, 0.0])))
    print("\n== agreement with scipy solve_ivp (DOP853, rtol 1e-11; ours: RK4 at 1 ms), max over the motion")
    for name, dmp, s0, g in cases:
        r = dmp.rollout(s0, g, dt=DT)
        qi, wi = independent_rollout(dmp, s0, g, r.t)
        far = np.degrees(Q.angular_distance(r.orientation, g).max())
        print(f"{name} (farthest {far:.1f} deg from the goal): orientation {Q.angular_distance(qi, r.orientation).max():.1e} rad, "
              f"angular velocity {np.abs(wi - r.angular_velocity).max():.1e} rad/s")


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:9.2f} ms"


def pour3d_plan_cost(repeats: int) -> None:
    """Median wall time of one ``TaskAdapter.plan`` of examples/pour3d, with and without orientation."""
    import shutil
    import tempfile
    from pathlib import Path

    import pandas as pd

    from dmpmanifold.core.adapter import TaskAdapter
    from dmpmanifold.core.file_task import FileTask
    from dmpmanifold.core.task_map import TaskMap

    example = Path(__file__).resolve().parent.parent / "examples" / "pour3d"
    target = {"r_m": 0.5, "alpha_deg": 0.0}  # the centre of its task.toml's [task] box
    measured = pd.read_csv(example / "measured.csv")
    with tempfile.TemporaryDirectory() as tmp:
        positions_only = Path(tmp) / "pour3d"
        shutil.copytree(example, positions_only)
        typical = pd.read_csv(example / "typical.csv")
        typical[["t_s", "x_m", "y_m", "z_m"]].to_csv(positions_only / "typical.csv", index=False)
        tasks = {"with orientation": FileTask.from_toml(example / "task.toml"),
                 "positions alone": FileTask.from_toml(positions_only / "task.toml")}
        print(f"examples/pour3d: {len(typical)} samples; one TaskAdapter.plan at the task box's centre, "
              f"median of {max(repeats, 1) * 20}")
        for label, task in tasks.items():
            adapter = TaskAdapter(TaskMap(task).fit(measured))
            adapter.plan(**target)  # warm-up (operator caches)
            times = []
            for _ in range(max(repeats, 1) * 20):
                t0 = time.perf_counter()
                adapter.plan(**target)
                times.append(time.perf_counter() - t0)
            print(f"  {label:17s} {np.median(times) * 1e3:8.2f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--agreement", action="store_true",
                        help="no timing: the accuracy parts and the agreement with scipy's solve_ivp (~1 min)")
    parser.add_argument("--pour3d", action="store_true",
                        help="instead: one plan of examples/pour3d with and without its orientation")
    args = parser.parse_args()
    if args.pour3d:
        pour3d_plan_cost(args.repeats)
        return
    R = args.repeats
    timed = not args.agreement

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
    if timed:
        fit_ours = median_time(ours_fit, R)
        roll_ours = median_time(lambda: ours.rollout(start_p, start_q, goal_p, goal_q, dt=DT), R)
        roll_ours_rot = median_time(lambda: ours.orientation_dmp.rollout(start_q, goal_q, dt=DT), R)
    else:
        print_agreement(ours)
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
    fit_peer = median_time(peer_fit, R) if timed else float("nan")

    def peer_roll(sp, sq, gp, gq):
        peer.configure(start_y=np.r_[sp, sq], goal_y=np.r_[gp, gq])
        return peer.open_loop()

    roll_peer = median_time(lambda: peer_roll(start_p, start_q, goal_p, goal_q), R) if timed else float("nan")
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

    if not timed:
        return
    print("\n== time (median of %d)                 ours          peer     peer/ours" % R)
    print(f"fit (position + orientation)   {ms(fit_ours)}  {ms(fit_peer)}   {fit_peer / fit_ours:7.1f}x")
    print(f"rollout (position + orient.)   {ms(roll_ours)}  {ms(roll_peer)}   {roll_peer / roll_ours:7.1f}x")
    print(f"  of which our orientation     {ms(roll_ours_rot)}")
    tot_o, tot_p = fit_ours + roll_ours, fit_peer + roll_peer
    print(f"fit + rollout                  {ms(tot_o)}  {ms(tot_p)}   {tot_p / tot_o:7.1f}x")


if __name__ == "__main__":
    main()
