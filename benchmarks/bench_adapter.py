"""Run-time adaptation speed and closed-loop accuracy (issue 8), against movement_primitives.

Run: python benchmarks/bench_adapter.py
- one plan() (map + TDMP refit + 5 s trajectory at 1 kHz, Cartesian): goal <= 0.2 ms median;
- with the joint trajectory (IK over every sample), and with 3 Newton refinement steps;
- plan_many for 10,000 targets (targets/s), with and without materialised trajectories;
- the peer: movement_primitives imitates the transformed typical trajectory and rolls it out;
- closed loop on 125 ballistic targets: landing errors of the planned throws re-simulated.
"""

from __future__ import annotations

import time

import numpy as np

from dmpmanifold.adaptation.adapter import Adapter
from dmpmanifold.data.dataset import simulate_dataset
from dmpmanifold.estimators.map import TaskMetaMap
from dmpmanifold.task.simulate import simulate_throws


def median_time(fn, repeats: int, warmups: int = 3) -> float:
    for _ in range(warmups):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    train, meta = simulate_dataset("factorial", "ballistic", q=5)
    test, _ = simulate_dataset("uniform", "ballistic", n=125, seed=1)
    adapter = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    r, a, h = test.r_m.to_numpy(), np.deg2rad(test.alpha_deg.to_numpy()), test.h_m.to_numpy()
    batch = adapter.plan_many(r, a, h, on_refusal="flag")
    ok = ~batch.refused
    r0, a0, h0 = r[ok][0], a[ok][0], h[ok][0]

    t_plan = median_time(lambda: adapter.plan(r0, a0, h0), 500)
    t_refine = median_time(lambda: adapter.plan(r0, a0, h0, refine=3), 200)
    t_joints = median_time(lambda: adapter.plan(r0, a0, h0).joint_trajectory, 20)
    print(f"plan() Cartesian (map + refit + 5001 x 3 pos/vel/acc): {t_plan * 1e3:.3f} ms median "
          f"(goal <= 0.2 ms: {'met' if t_plan <= 2e-4 else 'MISSED'})")
    print(f"plan(refine=3):                                      {t_refine * 1e3:.3f} ms median")
    print(f"plan() + joint trajectory (IK, 5001 samples):        {t_joints * 1e3:.3f} ms median")

    rng = np.random.default_rng(0)
    idx = rng.integers(0, int(ok.sum()), 10_000)
    R10, A10, H10 = r[ok][idx], a[ok][idx], h[ok][idx]
    t_many = median_time(lambda: adapter.plan_many(R10, A10, H10), 3, warmups=1)
    print(f"plan_many(10,000): {t_many * 1e3:.1f} ms = {1e4 / t_many:,.0f} targets/s (meta, weights, release, landing)")

    def with_trajectories():
        b = adapter.plan_many(R10, A10, H10)
        for s in range(0, 10_000, 500):
            b.trajectories(slice(s, s + 500))

    t_traj = median_time(with_trajectories, 1, warmups=0)
    print(f"plan_many(10,000) + every 5 s trajectory (in chunks of 500): {t_traj:.2f} s = {1e4 / t_traj:,.0f} targets/s")

    try:
        from movement_primitives.dmp import DMP as MPDMP
    except ImportError as exc:  # pragma: no cover
        print(f"movement_primitives missing ({exc}): no peer")
        ratio = None
    else:
        task = adapter.task
        plan = adapter.plan(r0, a0, h0)
        goal = task.endpoint(plan.R_m, plan.beta_rad, plan.h_m)[0]
        tt = task.tdmp.times
        Y = task.tdmp.transformed_trajectory(task.start_m, goal)
        K, D = task.config.K, task.config.D

        def peer():
            m = MPDMP(n_dims=3, execution_time=5.0, dt=0.001, n_weights_per_dim=30, smooth_scaling=True, int_dt=0.001)
            m.alpha_y = np.full(3, D)
            m.beta_y = np.full(3, K / D)
            m.imitate(tt, Y)
            m.configure(start_y=Y[0], goal_y=Y[-1])
            return m.open_loop()

        t_peer = median_time(peer, 5, warmups=1)
        _, p_peer = peer()
        err = np.sqrt(np.mean(np.sum((p_peer[: len(Y)] - plan.trajectory.position[: len(p_peer)]) ** 2, axis=1)))
        ratio = t_peer / t_plan
        print(f"movement_primitives imitate + open_loop of the transformed throw: {t_peer * 1e3:.1f} ms; "
              f"ours {ratio:,.0f}x faster; RMS distance between the two motions {err * 1e3:.3f} mm")

    again = simulate_throws(batch.R_m[ok], batch.beta_rad[ok], batch.h_m[ok], flight="ballistic")
    e_r = np.abs(again.r - r[ok]) / r[ok]
    e_a = np.rad2deg(np.abs(again.alpha - a[ok]))
    print(f"closed loop, 125-tuple factorial kernel map, {int(ok.sum())} of 125 uniform targets planned "
          f"({int((~ok).sum())} refused): r error {100 * e_r.mean():.3f} % mean / {100 * e_r.max():.3f} % max, "
          f"alpha error {e_a.mean():.3f} deg mean / {e_a.max():.3f} deg max (goal 0.2 %, 0.1 deg)")
    refined = adapter.plan_many(r[ok], a[ok], h[ok], refine=3)
    again = simulate_throws(refined.R_m, refined.beta_rad, refined.h_m, flight="ballistic")
    print(f"with refine=3: r error {100 * np.max(np.abs(again.r - r[ok]) / r[ok]):.2e} % max, "
          f"alpha {np.rad2deg(np.max(np.abs(again.alpha - a[ok]))):.2e} deg max")


if __name__ == "__main__":
    main()
