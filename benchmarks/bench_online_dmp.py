"""Cost of one online DMP step, ours against movement_primitives 0.9.1 (run: python benchmarks/bench_online_dmp.py).

Same demo as bench_dmp.py (3-D minimum-jerk reach with an arc, 5 s at 1 kHz), 30 basis
functions, K = 150, D = 24.9 (movement_primitives: alpha_y = D, beta_y = K / D,
smooth_scaling=True, which is the Hoffmann form of our DMP), tau = 5 s, control period 1 ms.
A "step" is one control cycle from a given state to the next:

* ours "exact": online_step with the cubic-hold exact discretisation (the operator's
  recursion; forcing features at both ends of the step, their derivatives, the goal filter);
* ours "euler": semi-implicit Euler, one forcing evaluation;
* movement_primitives DMP.step with each of its step functions ("euler" and "rk4" in Python,
  "euler-cython" and "rk4-cython" compiled; its Euler sub-steps at int_dt = 1 ms, so one
  sub-step per cycle; no goal filter);
* with one obstacle: ours + sphere_avoidance (Park 2008) / point_obstacle_avoidance (Hoffmann
  2009), theirs + CouplingTermObstacleAvoidance3D (Hoffmann 2009, point obstacle).

Reported: median per-step cost over whole 5 s roll-outs (5,000 steps, wall time / steps), and
each roll-out's max position deviation from our exact operator roll-out. The machine has 2
shared cores: timings are noisy, compare within one run.

``--goal-change`` prints instead, without timing, docs/online_dmp.md's goal-change tables: the
goal moved by (0.10, -0.15, 0.05) m mid-motion, with the goal filter (``alpha_g = 10``) and
without (``alpha_g = inf``), stepped at 1 kHz to 15 s (3 tau), against the run whose goal stays.

``--fixed-goal`` prints instead, without timing, docs/online_dmp.md's fixed-goal table: the
online roll-out (``"exact"`` and ``"euler"``, 1, 2 and 4 ms) against ``DMP.rollout`` at the same
dt and against the 1 kHz operator roll-out, and the exact stepper's velocity and acceleration
against ``DMP.rollout``. ``--first-use`` prints the numbers of the doc's "First use" example:
how close the free arc passes to its sphere, and the coupled path's clearance.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from dmpmanifold.dmp import DMP, minimum_jerk_arc
from dmpmanifold.dmp.coupling import point_obstacle_avoidance, sphere_avoidance
from dmpmanifold.dmp.online import OnlineDMP, goal_filter_acceleration_bound

K, D, TAU, N_BASIS, DT = 150.0, 24.9, 5.0, 30, 0.001
N_STEPS = int(round(TAU / DT))


def per_step_us(run, repeats: int) -> tuple[float, np.ndarray]:
    run()  # warm-up (caches, imports)
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) / N_STEPS * 1e6, out


DELTA_M = np.array([0.10, -0.15, 0.05])  # the goal change of docs/online_dmp.md
ALPHA_G = 10.0


def goal_change(dmp: DMP) -> None:
    """The goal-change tables of docs/online_dmp.md (no timing)."""
    until = 3 * TAU
    nominal = OnlineDMP(dmp).run(DT, until=until)
    delta = float(np.linalg.norm(DELTA_M))
    bound = goal_filter_acceleration_bound(delta, TAU, K, D, ALPHA_G)
    print(f"goal change by {DELTA_M.tolist()} m (|delta| {delta:.3f} m), 1 kHz to {until:g} s\n")
    print("change at | added, alpha_g = 10 (max |a - a_nominal|) | bound | unfiltered jump (predicted K(1-s)|delta|/tau^2)")
    runs = {}
    for at_s in (1.0, 2.0, 4.0):
        k = int(round(at_s / DT))
        new_goal = dmp.goal_ + DELTA_M
        filt, jump = (OnlineDMP(dmp, alpha_g=a).run(DT, until=until, goals={k: new_goal}) for a in (ALPHA_G, np.inf))
        runs[at_s] = new_goal, filt, jump
        added = np.linalg.norm(filt.acceleration - nominal.acceleration, axis=1).max()
        step = np.linalg.norm(np.diff(jump.acceleration, axis=0), axis=1).max()
        predicted = K * (1.0 - np.exp(-dmp.eps * at_s / TAU)) * delta / TAU**2
        print(f"{at_s:g} s | {added:.3f} m/s^2 | {bound:.4f} | {step:.3f} ({predicted:.3f})")
    new_goal, filt, jump = runs[2.0]
    print("\nthe change at 2 s:            filtered     unfiltered   (no change)")
    for label, f in (("largest component |a_i|", lambda r: np.abs(r.acceleration).max()),
                     ("largest norm |a|", lambda r: np.linalg.norm(r.acceleration, axis=1).max())):
        print(f"  {label:26s} {f(filt):8.3f}     {f(jump):8.3f}     {f(nominal):8.3f}  m/s^2")
    steps = [np.linalg.norm(np.diff(r.acceleration, axis=0), axis=1).max() for r in (filt, jump)]
    print(f"  {'largest change of a per cycle':26s} {steps[0]:8.1e}     {steps[1]:8.2f}  m/s^2 (norm)")
    for label, r in (("filtered", filt), ("unfiltered", jump)):
        print(f"  {label} at {until:g} s: |x - new goal| {np.linalg.norm(r.position[-1] - new_goal):.1e} m, "
              f"|v| {np.linalg.norm(r.velocity[-1]):.1e} m/s")


FIXED_GOAL_DT_S = (0.001, 0.002, 0.004)


def fixed_goal(dmp: DMP) -> list[dict]:
    """The fixed-goal table of docs/online_dmp.md (no timing), printed and returned.

    Each row: integrator, dt [s], max |x - x(DMP.rollout at the same dt)| [m], max |x - x(DMP.rollout
    at 1 kHz)| at the online samples [m], and the same-dt velocity and acceleration deviations.
    """
    reference = dmp.rollout(dt=DT)
    rows = []
    print(f"fixed goal, 0 .. {TAU:g} s: integrator | dt | max |x - x(rollout, same dt)| | max |x - x(rollout, 1 kHz)| "
          "| max |v - v(same dt)| | max |a - a(same dt)|")
    for integrator in ("exact", "euler"):
        for dt in FIXED_GOAL_DT_S:
            online = OnlineDMP(dmp, integrator=integrator).run(dt, until=TAU)
            same = dmp.rollout(dt=dt)
            thinned = reference.position[:: int(round(dt / DT))]
            row = {"integrator": integrator, "dt_s": dt,
                   "same_dt_m": float(np.abs(online.position - same.position).max()),
                   "vs_1khz_m": float(np.abs(online.position - thinned).max()),
                   "velocity_mps": float(np.abs(online.velocity - same.velocity).max()),
                   "acceleration_mps2": float(np.abs(online.acceleration - same.acceleration).max())}
            rows.append(row)
            print(f"{integrator} | {dt * 1e3:g} ms | {row['same_dt_m']:.2e} m | {row['vs_1khz_m']:.2e} m | "
                  f"{row['velocity_mps']:.2e} m/s | {row['acceleration_mps2']:.2e} m/s^2")
    return rows


FIRST_USE_SPHERE = {"centres": [0.45, -0.12, 0.36], "radii": 0.06, "clearance": 0.02}  # the doc's example


def first_use() -> dict:
    """The numbers of docs/online_dmp.md's "First use" example (its own DMP: ``DMP(3, n_basis=30)``
    on the arc demo, stepped at 1 kHz to 15 s), printed and returned: the closest distance [m] of
    the free and of the coupled path to the sphere's surface."""
    t, y = minimum_jerk_arc(duration=5.0, dt=0.001)
    dmp = DMP(3, n_basis=30).fit(t, y)
    centre, radius = np.asarray(FIRST_USE_SPHERE["centres"]), FIRST_USE_SPHERE["radii"]
    free = OnlineDMP(dmp).run(0.001, until=15.0)
    coupled = OnlineDMP(dmp, couplings=[sphere_avoidance(**FIRST_USE_SPHERE)]).run(0.001, until=15.0)
    out = {name: float(np.linalg.norm(r.position - centre, axis=1).min() - radius)
           for name, r in (("free_m", free), ("coupled_m", coupled))}
    print(f"first use: sphere at {FIRST_USE_SPHERE['centres']} m, radius {radius * 1e3:g} mm, clearance "
          f"{FIRST_USE_SPHERE['clearance'] * 1e3:g} mm asked: closest to its surface {out['free_m'] * 1e3:.1f} mm "
          f"free, {out['coupled_m'] * 1e3:.1f} mm coupled")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--goal-change", action="store_true", help="print the goal-change tables (no timing)")
    parser.add_argument("--fixed-goal", action="store_true", help="print the fixed-goal accuracy table (no timing)")
    parser.add_argument("--first-use", action="store_true", help="print the First use example's distances (no timing)")
    args = parser.parse_args()
    if args.first_use:
        first_use()
        return
    t, y = minimum_jerk_arc(duration=TAU, dt=DT)
    dmp = DMP(3, N_BASIS, K, D, tau=TAU).fit(t, y)
    if args.goal_change:
        goal_change(dmp)
        return
    if args.fixed_goal:
        fixed_goal(dmp)
        return
    exact = dmp.rollout(dt=DT).position  # (5001, 3)
    obstacle = exact[2500] + np.array([0.0, 0.0, 0.01])
    print(f"python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} cores (shared: noisy timings)")
    print(f"{N_STEPS} steps of {DT * 1e3:g} ms, n_basis={N_BASIS}, K={K}, D={D}, tau={TAU} s\n")
    print(f"{'stepper':58s} {'us/step':>9s} {'max |x - exact| [m]':>20s}")

    def ours(integrator: str, couplings=()):
        def run():
            return OnlineDMP(dmp, integrator=integrator, couplings=couplings).run(DT, n_steps=N_STEPS).position
        return run

    rows = [
        ("ours exact (cubic hold), no coupling", ours("exact")),
        ("ours euler (semi-implicit), no coupling", ours("euler")),
        ("ours exact + sphere_avoidance (Park 2008)", ours("exact", [sphere_avoidance(obstacle, 0.03, 0.01)])),
        ("ours exact + point_obstacle_avoidance (Hoffmann 2009)", ours("exact", [point_obstacle_avoidance(obstacle)])),
    ]
    try:
        from movement_primitives.dmp import DMP as MPDMP, CouplingTermObstacleAvoidance3D

        peer = MPDMP(3, execution_time=TAU, dt=DT, n_weights_per_dim=N_BASIS, int_dt=DT,
                     smooth_scaling=True, alpha_y=D, beta_y=K / D)
        peer.imitate(t, y)
        peer.configure(start_y=y[0], goal_y=y[-1])

        def theirs(step_function: str, coupling=None):
            def run():
                peer.reset()
                out = np.empty((N_STEPS + 1, 3))
                out[0] = yk = y[0].copy()
                ydk = np.zeros(3)
                for k in range(N_STEPS):
                    yk, ydk = peer.step(yk, ydk, coupling_term=coupling, step_function=step_function)
                    out[k + 1] = yk
                return out
            return run

        for fn in ("euler-cython", "rk4-cython", "euler", "rk4"):
            rows.append((f"movement_primitives step '{fn}'", theirs(fn)))
        rows.append(("movement_primitives 'rk4' + ObstacleAvoidance3D (Hoffmann)",
                     theirs("rk4", CouplingTermObstacleAvoidance3D(obstacle))))
    except ImportError as exc:  # pragma: no cover
        print(f"(movement_primitives not available: {exc})")

    for name, run in rows:
        us, pos = per_step_us(run, args.repeats)
        print(f"{name:58s} {us:9.1f} {np.abs(pos - exact).max():20.3e}")
    print("\n(with an obstacle the deviation is the detour, not an error)")


if __name__ == "__main__":
    main()
