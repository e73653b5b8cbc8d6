"""Run-time adaptation speed and closed-loop accuracy (issue 8), against movement_primitives.

Run: python benchmarks/bench_adapter.py [--limit-only]
- plan() against the least work of its output (allocating and writing 360 KB), against
  the motion product alone and against the bare objects it returns (issue 15), 10
  interleaved runs with their spread;
  ``--limit-only`` prints this part only;
- one plan() (map, target and box checks, the TDMP's weights by the S·W identity, the 5 s
  trajectory at 1 kHz as ``start + S (typical - start)``, release and predicted landing;
  Cartesian): goal <= 0.2 ms median;
- with the joint trajectory (IK over every sample), and with 3 Newton refinement steps;
- the same through the drag flight (landing by RK4), plain and with 3 refinement steps;
- plan_many for 10,000 targets (targets/s), with and without materialised trajectories;
- the peer, like with like (see peer_comparison): movement_primitives learning the transformed
  throw and integrating it vs our fit + roll-out; and both using W' = S W;
- closed loop on 125 ballistic targets: landing errors of the planned throws re-simulated
  (refused targets are counted and printed; the errors are over the accepted ones).
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from dmpmanifold._blas import describe_blas
from dmpmanifold.dmp.rollout import Rollout
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter, Plan
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.tasks.throw.simulate import simulate_throws


def median_time(fn, repeats: int, warmups: int = 3) -> float:
    for _ in range(warmups):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def peer_comparison(adapter: Adapter, r0: float, a0: float, h0: float, t_plan: float) -> None:
    """Ours against movement_primitives on one target, like with like, and what each side does.

    Two comparisons, each side doing the same work:

    1. *Learn the adapted motion and integrate it* (what the peer has to do for a throw it has
       not seen): the transformed typical trajectory is given; ours fits a fresh ``DMP`` to it
       by least squares (``method="trajectory"``) and rolls it out with the exact operator
       (cached after the first call: it depends only on dt, tau, K, D and the basis); the
       peer imitates it and integrates ``open_loop`` (Euler, Cython: its compiled stepper).
       Also ours through the TDMP refit (``TDMP.rollout``: regression on the transformed
       trajectory with the regression matrix precomputed once per typical throw).
    2. *The cheapest equivalent, both using W' = S W*: the typical throw is learned once,
       untimed, on both sides; per target, the weights are ``S @ W_typ``. Ours: the motion is
       ``start + S (typical_rollout - start)`` (``TDMP.rollout_fast``, exact by linearity);
       the peer sets its weights to ``S @ W_typ`` and integrates ``open_loop``. And the
       product's ``plan()``, which does that plus the map, the target and box checks, the
       release and the landing prediction.
    """
    from movement_primitives.dmp import DMP as MPDMP

    from dmpmanifold.dmp import DMP

    task = adapter.task
    tdmp = task.tdmp
    plan = adapter.plan(r0, a0, h0)
    goal = task.endpoint(plan.R_m, plan.beta_rad, plan.h_m)[0]
    start = task.start_m
    tt = tdmp.times
    Y = tdmp.transformed_trajectory(start, goal)  # (n, 3)
    K, D, tau, nb = task.config.K, task.config.D, task.config.tau_s, task.config.n_basis

    def make_peer():
        m = MPDMP(n_dims=3, execution_time=tau, dt=0.001, n_weights_per_dim=nb, smooth_scaling=True, int_dt=0.001)
        m.alpha_y = np.full(3, D)
        m.beta_y = np.full(3, K / D)
        return m

    def peer_learn():
        m = make_peer()
        m.imitate(tt, Y)
        m.configure(start_y=Y[0], goal_y=Y[-1])
        return m.open_loop(step_function="euler-cython")

    def ours_learn():
        return DMP(3, nb, K, D, tau=tau).fit(tt, Y).rollout(dt=0.001)

    typical_peer = make_peer()
    typical_peer.imitate(tt, tdmp.transformed_trajectory(start, tdmp.typical_goal))  # the typical throw, once
    W_typ_peer = typical_peer.forcing_term.weights_.copy()  # (3, n_basis)
    S = tdmp.transform_matrices(start, goal)

    def peer_sw():
        m = make_peer()
        m.forcing_term.weights_ = S @ W_typ_peer
        m.configure(start_y=Y[0], goal_y=Y[-1])
        return m.open_loop(step_function="euler-cython")

    t_peer_learn = median_time(peer_learn, 5, warmups=1)
    t_ours_learn = median_time(ours_learn, 20)
    t_ours_refit = median_time(lambda: tdmp.rollout(start, goal), 50)
    t_peer_sw = median_time(peer_sw, 5, warmups=1)
    t_ours_sw = median_time(lambda: tdmp.rollout_fast(start, goal), 200)

    def rms_mm(a, b):
        n = min(len(a), len(b))
        return 1e3 * float(np.sqrt(np.mean(np.sum((a[:n] - b[:n]) ** 2, axis=1))))

    _, p_learn = peer_learn()
    _, p_sw = peer_sw()
    print("movement_primitives 0.9.1 (open_loop, euler-cython) vs ours, one target, the same work on each side:")
    print(f"  fit the transformed throw + integrate: peer imitate + open_loop {t_peer_learn * 1e3:.1f} ms; "
          f"ours DMP.fit + exact roll-out (operator cached) {t_ours_learn * 1e3:.2f} ms ({t_peer_learn / t_ours_learn:,.0f}x), "
          f"TDMP refit + roll-out {t_ours_refit * 1e3:.2f} ms ({t_peer_learn / t_ours_refit:,.0f}x)")
    print(f"  typical learned once, W' = S W per target: peer weights + open_loop {t_peer_sw * 1e3:.1f} ms; "
          f"ours TDMP.rollout_fast {t_ours_sw * 1e3:.3f} ms ({t_peer_sw / t_ours_sw:,.0f}x); "
          f"plan() (+ map, checks, release, landing) {t_plan * 1e3:.3f} ms ({t_peer_sw / t_plan:,.0f}x)")
    print(f"  motions: peer (imitate) vs ours {rms_mm(p_learn, plan.trajectory.position):.3f} mm RMS, "
          f"peer (S W) vs peer (imitate) {rms_mm(p_sw, p_learn):.2e} mm RMS")


def _product_candidates(adapter: Adapter, r0: float, a0: float, h0: float) -> dict[str, Any]:
    """The motion product of one plan alone, each way NumPy offers, on plan()'s operands.

    ``[S | x0]`` (3, K) times the stored typical motion (K, 3 n_steps): BLAS through
    ``matmul`` (what plan() calls), NumPy's own loops through ``einsum``, and one BLAS
    matrix-vector product per output row into one array. Each allocates its output once.
    """
    plan = adapter.plan(r0, a0, h0)
    S = adapter.task.transform_one(plan.R_m, plan.beta_rad, plan.h_m)
    S_x0 = np.array(adapter._pick_S_x0(S + adapter._start_floats)).reshape(3, -1)  # as plan() builds it
    T = adapter._typ_stack_T  # (K, 3 n_steps)

    def gemv_rows() -> np.ndarray:
        out = np.empty((3, T.shape[1]))
        for i in range(3):
            np.dot(S_x0[i], T, out=out[i])
        return out

    return {"matmul": lambda: np.matmul(S_x0, T), "einsum": lambda: np.einsum("ij,jk->ik", S_x0, T),
            "gemv rows": gemv_rows}


def _objects_alone(adapter: Adapter, r0: float, a0: float, h0: float):
    """A call that builds only the Python objects plan() returns, from values computed once.

    The same objects as the scalar path of plan() (``Adapter._plan_scalar``): a fresh
    (3, 3 n_steps) motion buffer (allocated, not written) seen as a Rollout of three views, the
    (3, 3) release/velocity/landing array, the weights ``S W`` and the Plan. No range, hull,
    map, transform or flight arithmetic and no product: what any implementation returning
    today's Plan pays on top of computing it.
    """
    plan = adapter.plan(r0, a0, h0)
    S = adapter.task.transform_one(plan.R_m, plan.beta_rad, plan.h_m)
    p, v, q = (tuple(map(float, x)) for x in (plan.release_position_m, plan.release_velocity_mps,
                                               plan.predicted_landing_m))
    t, W, n_steps = adapter._typ.t, adapter._W, adapter._typ.t.shape[0]
    R, beta, h, t_rel = plan.R_m, plan.beta_rad, plan.h_m, plan.release_time_s
    r_hat, a_hat, flight = plan.predicted_r_m, plan.predicted_alpha_rad, plan.flight

    def build() -> Plan:
        out = np.empty((3, 3 * n_steps)).T  # (3 n_steps, 3) views, as _motion_one's product gives
        motion = Rollout(t, out[:n_steps], out[n_steps : 2 * n_steps], out[2 * n_steps :])
        states = np.array([p, v, q])
        return Plan(target={"r_m": r0, "alpha_rad": a0, "h_m": h0}, R_m=R, beta_rad=beta, h_m=h,
                    weights=np.array(S).reshape(3, 3) @ W, trajectory=motion, release_time_s=t_rel,
                    release_position_m=states[0], release_velocity_mps=states[1], predicted_r_m=r_hat,
                    predicted_alpha_rad=a_hat, predicted_landing_m=states[2], flight=flight)

    return build


def plan_vs_limit(adapter: Adapter, r0: float, a0: float, h0: float, runs: int = 10) -> None:
    """plan() against the limit: allocating and writing an output of the plan's size, same run.

    The plan's output is the 5 s, 1 kHz motion: position, velocity, acceleration, 3 x 5001 x 3
    float64 (360 KB). The limit is ``np.empty`` of that size plus one write over it, the least
    any call returning such a motion must do. The floor within NumPy is the motion product
    alone (``[S | x0] @ typical``, the best of the ways in :func:`_product_candidates`): what
    plan() cannot do without. ``runs`` medians (500 calls each), interleaved, give the spread.
    """
    n_values = 3 * adapter._typ.t.shape[0] * 3

    def alloc_write() -> None:
        out = np.empty(n_values)
        out.fill(1.0)

    candidates = _product_candidates(adapter, r0, a0, h0)
    objects = _objects_alone(adapter, r0, a0, h0)
    x = adapter.model.target_row(r0, a0, h0)  # the checked input row plan() hands the map

    def endpoint() -> tuple[float, float, float]:
        return adapter.model.endpoint_one(x)

    plans, limits, products, objs, maps = [], [], {name: [] for name in candidates}, [], []
    for _ in range(runs):  # interleaved, so that all see the same machine load
        plans.append(median_time(lambda: adapter.plan(r0, a0, h0), 500))
        limits.append(median_time(alloc_write, 500))
        for name, fn in candidates.items():
            products[name].append(median_time(fn, 500))
        objs.append(median_time(objects, 500))
        maps.append(median_time(endpoint, 500))
    plans_us, limits_us = 1e6 * np.array(plans), 1e6 * np.array(limits)
    prod_us = {name: 1e6 * np.array(v) for name, v in products.items()}
    floor_us = np.min(np.stack(list(prod_us.values())), axis=0)  # the best product of each run
    ratios = plans_us / limits_us
    print(f"plan() vs allocate + write {n_values * 8 / 1e3:.0f} KB, {runs} runs of 500 calls (median per run):")
    print(f"  plan()        {plans_us.min():7.1f} .. {plans_us.max():7.1f} us (median {np.median(plans_us):.1f})")
    print(f"  alloc + write {limits_us.min():7.1f} .. {limits_us.max():7.1f} us (median {np.median(limits_us):.1f})")
    print(f"  ratio         {ratios.min():7.1f} .. {ratios.max():7.1f} x (median {np.median(ratios):.1f}; goal <= 3x: "
          f"{'met' if np.median(ratios) <= 3 else 'MISSED'})")
    K, width = adapter._typ_stack_T.shape
    for name, v in prod_us.items():
        print(f"  product alone, {name + ':':10s} {v.min():7.1f} .. {v.max():7.1f} us (median {np.median(v):.1f}) "
              f"[(3, {K}) @ ({K}, {width})]")
    to_floor = plans_us / floor_us
    floor_ratio = floor_us / limits_us
    print(f"  product floor (best of the above per run) / alloc + write: {floor_ratio.min():.1f} .. {floor_ratio.max():.1f} x "
          f"(median {np.median(floor_ratio):.1f})")
    print(f"  plan() / product floor: {to_floor.min():.2f} .. {to_floor.max():.2f} x (median {np.median(to_floor):.2f}); "
          f"plan() less the floor {np.median(plans_us - floor_us):.1f} us median")
    objs_us = 1e6 * np.array(objs)
    obj_ratio, both = objs_us / limits_us, (floor_us + objs_us) / limits_us
    print(f"  the returned objects alone (Rollout of 3 views, state arrays, S W, Plan; nothing computed): "
          f"{objs_us.min():.1f} .. {objs_us.max():.1f} us = {obj_ratio.min():.2f} .. {obj_ratio.max():.2f} x alloc + write")
    print(f"  product floor + those objects: {both.min():.1f} .. {both.max():.1f} x alloc + write (median "
          f"{np.median(both):.1f}): what plan() costs with NumPy's product even if every other step were free")
    maps_us = 1e6 * np.array(maps)
    with_map = (floor_us + objs_us + maps_us) / limits_us
    print(f"  the map's endpoint for the target alone ({type(adapter.model.estimator).__name__}, endpoint_one): "
          f"{maps_us.min():.1f} .. {maps_us.max():.1f} us (median {np.median(maps_us):.1f})")
    print(f"  product floor + objects + map: {with_map.min():.1f} .. {with_map.max():.1f} x alloc + write (median "
          f"{np.median(with_map):.1f}), before any check, transform, release or landing")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limit-only", action="store_true", help="only plan() against its limits (issue 15)")
    args = parser.parse_args(argv)
    print(describe_blas())
    train, meta = simulate_dataset("factorial", "ballistic", q=5)
    test, _ = simulate_dataset("uniform", "ballistic", n=125, seed=1)
    adapter = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    r, a, h = test.r_m.to_numpy(), np.deg2rad(test.alpha_deg.to_numpy()), test.h_m.to_numpy()
    batch = adapter.plan_many(r, a, h, on_refusal="flag")
    ok = ~batch.refused
    r0, a0, h0 = r[ok][0], a[ok][0], h[ok][0]

    plan_vs_limit(adapter, r0, a0, h0)
    if args.limit_only:
        return
    t_plan = median_time(lambda: adapter.plan(r0, a0, h0), 500)
    t_refine = median_time(lambda: adapter.plan(r0, a0, h0, refine=3), 200)
    t_joints = median_time(lambda: adapter.plan(r0, a0, h0).joint_trajectory, 20)
    print(f"plan() Cartesian (map + S W + 5001 x 3 pos/vel/acc): {t_plan * 1e3:.3f} ms median "
          f"(goal <= 0.2 ms: {'met' if t_plan <= 2e-4 else 'MISSED'})")
    print(f"plan(refine=3):                                      {t_refine * 1e3:.3f} ms median")
    # the drag flight: the adapter's default for maps learned from engine or cell throws
    drag = Adapter(adapter.model, flight="drag")
    t_drag = median_time(lambda: drag.plan(r0, a0, h0), 200)
    t_drag_refine = median_time(lambda: drag.plan(r0, a0, h0, refine=3), 50)
    print(f"plan() with the drag flight (one RK4 flight):        {t_drag * 1e3:.3f} ms median; "
          f"with refine=3 {t_drag_refine * 1e3:.3f} ms")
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
        import movement_primitives.dmp  # noqa: F401  (only: is the peer installed?)
    except ImportError as exc:  # pragma: no cover
        print(f"movement_primitives missing ({exc}): no peer")
    else:
        peer_comparison(adapter, r0, a0, h0, t_plan)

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
