"""Benchmark of the motion core against movement_primitives 0.9.1 (run: python benchmarks/bench_dmp.py).

Same 3-D demo (minimum-jerk reach with a rising arc, 5 s at 1 kHz), 30 basis functions,
K = 150, D = 24.9, tau = 5 s, roll-out at 1 kHz. Medians of repeats after warm-ups, with
time.perf_counter. The machine has 2 cores shared with other work: timings are noisy, compare
ratios within one run only.

The goal of one explicit fit + roll-out (>= 300x the peer) is measured in ``--rounds``
interleaved rounds: each round times ours (median of ``--ours-runs`` calls) and then the
peer's compiled steppers (fastest imitate + fastest open_loop of ``--repeats`` calls each),
so both sides of a round's ratio see the same machine load; the spread over the rounds is
printed. ``--goal-only`` stops after that section.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Callable

import numpy as np

from dmpmanifold._blas import describe_blas
from dmpmanifold.dmp import DMP, TDMP, minimum_jerk_arc
from dmpmanifold.dmp import dmp as dmp_module
from dmpmanifold.dmp import operator as dmp_operator

K, D, TAU, N_BASIS, DT = 150.0, 24.9, 5.0, 30, 0.001


def all_times(fn: Callable[[], object], repeats: int, warmups: int = 2) -> np.ndarray:
    """Wall times [s] of ``repeats`` calls of ``fn`` after ``warmups``."""
    for _ in range(warmups):
        fn()
    times = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t0
    return times


def median_time(fn: Callable[[], object], repeats: int, warmups: int = 2, setup: Callable[[], None] | None = None) -> float:
    """Median wall time [s] of ``fn`` over ``repeats`` calls (``setup`` runs untimed before each)."""
    for _ in range(warmups):
        if setup is not None:
            setup()
        fn()
    times = []
    for _ in range(repeats):
        if setup is not None:
            setup()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def rms_mm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1)))) * 1e3


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:9.3f} ms"


def print_product_paths(op, solver: np.ndarray) -> None:
    """The fit's and the roll-out's products both ways in this BLAS, and the way the library takes.

    One fit + roll-out of 3 dimensions multiplies a few rows by large matrices: the roll-out's
    (3, 32) @ (32, 5001) per quantity, the fit's (30, 5001) @ (5001, 3). As one GEMM, or as one
    matrix-vector product per row (``matvec_rows``); which is faster depends on the kernel
    (``dmpmanifold._blas.few_row_gemm_is_fast``).
    """
    rng = np.random.default_rng(0)
    theta = rng.standard_normal((3, op.PT.shape[1]))  # (n_dims, 2 + n_basis)
    resid = rng.standard_normal((3, solver.shape[1]))  # (n_dims, n_samples)

    def fit_dots() -> None:
        w = np.empty((3, solver.shape[0]))
        for d in range(3):
            np.dot(solver, resid[d], out=w[d])

    times = {
        "roll-out GEMM": median_time(lambda: np.matmul(theta[None], op.PT), 200),
        "roll-out matrix-vector": median_time(lambda: dmp_operator.matvec_rows(theta, op.PT), 200),
        "fit GEMM": median_time(lambda: solver @ resid.T, 200),
        "fit matrix-vector": median_time(fit_dots, 200),
    }
    chosen = "matrix-vector" if dmp_operator.use_matvec(3) else "GEMM"
    print("products of one 3-D fit + roll-out in this BLAS (median of 200): " +
          ", ".join(f"{k} {v * 1e6:.0f} us" for k, v in times.items()) + f"; the library takes the {chosen} way")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--chunk", type=int, default=50, help="roll-outs per batch chunk")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds of the fit + roll-out goal")
    parser.add_argument("--ours-runs", type=int, default=200, help="our fit + roll-out calls per round")
    parser.add_argument("--goal-only", action="store_true", help="stop after the fit + roll-out goal")
    args = parser.parse_args()
    R = args.repeats

    t, y = minimum_jerk_arc(duration=TAU, dt=DT)
    print(f"python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} cores (shared: noisy timings)")
    print(describe_blas())
    print(f"demo: {y.shape[0]} samples x {y.shape[1]} dims, {TAU} s at {1 / DT:.0f} Hz; n_basis={N_BASIS}, K={K}, D={D}")

    # ------------------------------------------------------------------ ours
    def ours_fit_rollout(method: str = "trajectory"):
        d = DMP(3, N_BASIS, K, D, tau=TAU, method=method).fit(t, y)
        return d.rollout(dt=DT)

    # cold: every operator and solver cache emptied first (the fit builds its operator and SVD)
    cold = median_time(ours_fit_rollout, R, setup=dmp_module._clear_operator_caches)
    ours_fit_rollout()  # leave the operator cached
    warm = median_time(ours_fit_rollout, max(R, 20))
    build = median_time(
        lambda: dmp_operator.build_rollout_operator(
            DT, TAU, K, D, DMP(3).eps, DMP(3).centres, DMP(3).widths
        ),
        R,
    )
    warm_forcing = median_time(lambda: ours_fit_rollout("forcing"), max(R, 20))
    err_traj = rms_mm(ours_fit_rollout("trajectory").position, y)
    err_forc = rms_mm(ours_fit_rollout("forcing").position, y)

    # ------------------------------------------------------------------ peer
    peer_rows = []
    peer_fastest_rows: list[tuple[str, float, float]] = []
    try:
        from movement_primitives.dmp import DMP as MPDMP
        from movement_primitives.dmp import _dmp as mp_dmp

        have_peer = True
    except ImportError as exc:  # pragma: no cover - depends on the environment
        have_peer = False
        print(f"movement_primitives not importable ({exc}): peer rows skipped")
    if have_peer:
        import movement_primitives

        cython = [k for k in mp_dmp.DMP_STEP_FUNCTIONS if k.endswith("cython")]
        print(
            f"movement_primitives {movement_primitives.__version__}: Cython step functions "
            f"{'present: ' + ', '.join(cython) if cython else 'ABSENT (pure Python only)'}; "
            f"open_loop default step function: {mp_dmp.DEFAULT_DMP_STEP_FUNCTION}"
        )

        def make_peer():
            m = MPDMP(n_dims=3, execution_time=TAU, dt=DT, n_weights_per_dim=N_BASIS, smooth_scaling=True, int_dt=DT)
            m.alpha_y = np.full(3, D)
            m.beta_y = np.full(3, K / D)
            return m

        peer = make_peer()
        imitate_runs = all_times(lambda: make_peer().imitate(t, y), R)
        imitate = float(np.median(imitate_runs))
        peer.imitate(t, y)
        for step in ("euler-cython", "rk4-cython", "euler", "rk4"):
            if step not in mp_dmp.DMP_STEP_FUNCTIONS or (args.goal_only and "cython" not in step):
                continue
            reps = R if "cython" in step else max(3, R // 2)
            run_times = all_times(lambda: peer.open_loop(step_function=step), reps, warmups=1)
            run = float(np.median(run_times))
            if "cython" in step:  # the peer's compiled steppers: its fastest runs
                peer_fastest_rows.append((step, float(imitate_runs.min()), float(run_times.min())))
            _, p = peer.open_loop(step_function=step)
            peer_rows.append((step, imitate, run, rms_mm(p, y)))

    print("\n== one fit + roll-out of the demo (1 kHz, 5 s, position+velocity+acceleration for ours)")
    print(f"ours cold  (operator + SVD)    {ms(cold)}   [operator build alone {ms(build)}]")
    print(f"ours warm  (operator cached)   {ms(warm)}   trajectory fit")
    print(f"ours warm  method='forcing'    {ms(warm_forcing)}")
    for step, imi, run, _ in peer_rows:
        tot = imi + run
        print(
            f"peer {step:<13s} imitate {ms(imi)} + open_loop {ms(run)} = {ms(tot)}   "
            f"ratio peer/ours: cold {tot / cold:7.1f}x, warm {tot / warm:7.1f}x"
        )

    # the goal: >= 300x against the peer's FASTEST run, ours at its median (stable, not lucky)
    ours_runs = all_times(ours_fit_rollout, args.ours_runs, warmups=20)
    op = DMP(3, N_BASIS, K, D, tau=TAU).fit(t, y).rollout_operator(DT)
    solver = DMP(3, N_BASIS, K, D, tau=TAU)._cached_solver(op)
    out_values = 3 * t.shape[0] * 3

    def floor() -> None:  # what any fit + roll-out through these matrices must move
        op.PT.sum()  # read the operator (3 x 32 x 5001 float64)
        solver.sum()  # read the solver (30 x 5001)
        np.empty(out_values).fill(0.0)  # allocate and write the output

    floor_runs = all_times(floor, 200, warmups=20)
    print(f"\n== one explicit fit + roll-out (warm), {len(ours_runs)} runs: ours median {ms(np.median(ours_runs))} "
          f"(min {np.min(ours_runs) * 1e3:.3f}, 90th pct {np.percentile(ours_runs, 90) * 1e3:.3f} ms)")
    print(f"memory floor: read operator {op.PT.nbytes / 1e6:.2f} MB + solver {solver.nbytes / 1e6:.2f} MB, write "
          f"{out_values * 8 / 1e3:.0f} KB: median {ms(np.median(floor_runs))}; ours / floor "
          f"{np.median(ours_runs) / np.median(floor_runs):.2f}x")
    print_product_paths(op, solver)
    if peer_rows:
        peer_fastest = min(imi_min + run_min for _, imi_min, run_min in peer_fastest_rows)
        step = min(peer_fastest_rows, key=lambda r: r[1] + r[2])[0]
        ratio = peer_fastest / float(np.median(ours_runs))
        print(f"peer fastest run ({step}, fastest imitate + fastest open_loop): {ms(peer_fastest)}; "
              f"peer fastest / ours median = {ratio:.0f}x (goal >= 300x: {'met' if ratio >= 300 else 'MISSED'})")
    if peer_fastest_rows and args.rounds > 0:
        steps = [row[0] for row in peer_fastest_rows]  # the peer's compiled steppers
        print(f"\n== the goal in {args.rounds} interleaved rounds: ours median of {args.ours_runs} calls, then the peer's "
              f"fastest imitate + fastest open_loop ({', '.join(steps)}) of {R} calls each")
        ratios = []
        for k in range(args.rounds):
            ours_k = all_times(ours_fit_rollout, args.ours_runs, warmups=20)
            imitate_k = all_times(lambda: make_peer().imitate(t, y), R, warmups=1)
            peer.imitate(t, y)
            run_k = {st: all_times(lambda st=st: peer.open_loop(step_function=st), R, warmups=1) for st in steps}
            best = min(steps, key=lambda st: float(run_k[st].min()))
            peer_k = float(imitate_k.min() + run_k[best].min())
            ours_med = float(np.median(ours_k))
            ratios.append(peer_k / ours_med)
            print(f"round {k + 1}: ours median {ms(ours_med)} (min {np.min(ours_k) * 1e3:.3f}, 90th pct "
                  f"{np.percentile(ours_k, 90) * 1e3:.3f} ms); peer fastest {ms(peer_k)} ({best}); "
                  f"ratio {ratios[-1]:6.0f}x")
        r = np.array(ratios)
        print(f"ratio peer fastest / ours median over {len(r)} rounds: min {r.min():.0f}x, median {np.median(r):.0f}x, "
              f"max {r.max():.0f}x (goal >= 300x in every round: {'met' if r.min() >= 300 else 'MISSED'})")
    if args.goal_only:
        return

    print("\n== accuracy: RMS position error of the reproduced demo")
    print(f"ours method='trajectory' (default) {err_traj:.5f} mm")
    print(f"ours method='forcing'              {err_forc:.5f} mm")
    for step, _, _, err in peer_rows:
        print(f"peer {step:<13s}                 {err:.5f} mm   (peer/ours {err / err_traj:.0f}x)")
    print("requirement: <= 0.02 mm  ->", "met" if err_traj <= 0.02 else "NOT MET")

    # ------------------------------------------------------------------ TDMP adaptation
    tdmp = TDMP(t, y, n_basis=N_BASIS, K=K, D=D, tau=TAU)
    rng = np.random.default_rng(0)
    start1, goal1 = np.array([0.35, -0.1, 0.25]), np.array([0.8, 0.35, 0.55])
    tdmp.rollout(start1, goal1)
    adapt = median_time(lambda: tdmp.rollout(start1, goal1, dt=DT), max(R, 50), warmups=5)
    refit = median_time(lambda: tdmp.fit_weights(start1, goal1), max(R, 50), warmups=5)
    fast1 = median_time(lambda: tdmp.rollout_fast(start1, goal1, dt=DT), max(R, 50), warmups=5)
    print("\n== TDMP adaptation to one new goal (transform + refit + exact roll-out, warm)")
    print(f"ours refit only {ms(refit)}, refit + roll-out {ms(adapt)}; fast path (no refit) {ms(fast1)}")
    print("  (memory-bound: the refit solver and the operator, ~5 MB of float64, are read once per adaptation)")
    for step, imi, run, _ in peer_rows:
        tot = imi + run
        flag = "goal >= 300x: met" if tot / adapt >= 300 else "goal >= 300x: NOT met"
        print(f"  vs peer {step:<13s} imitate+open_loop {ms(tot)}: {tot / adapt:8.1f}x  ({flag}); fast path {tot / fast1:8.0f}x")

    # ------------------------------------------------------------------ batches
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - ships with scikit-learn
        threadpool_limits = None
    dmp = DMP(3, N_BASIS, K, D, tau=TAU).fit(t, y)
    # Two BLAS settings: the default threads, and one thread. On a shared, loaded machine a
    # threaded GEMM can stall whole time slices waiting for its second thread; one thread
    # shows the throughput that does not depend on what the neighbours run.
    settings = [("default BLAS threads", None)]
    if threadpool_limits is not None:
        settings.append(("1 BLAS thread", 1))
    for label_threads, limit in settings:
        print(f"\n== batch roll-outs (1 kHz, 5 s, position+velocity+acceleration), chunks of {args.chunk}, {label_threads}")
        for n_total in (1000, 10_000):
            starts = y[0] + rng.uniform(-0.1, 0.1, (n_total, 3))
            goals = y[-1] + rng.uniform(-0.3, 0.3, (n_total, 3))

            def chunked(fn: Callable, n_total: int = n_total, starts: np.ndarray = starts, goals: np.ndarray = goals):
                def run() -> None:
                    for i in range(0, n_total, args.chunk):
                        fn(starts[i : i + args.chunk], goals[i : i + args.chunk], dt=DT)

                return run

            reps = 5 if n_total <= 1000 else 1
            for label, fn in (
                ("DMP.rollout", dmp.rollout),
                ("TDMP.rollout (refit)", tdmp.rollout),
                ("TDMP.rollout_fast", tdmp.rollout_fast),
            ):
                if limit is None:
                    sec = median_time(chunked(fn), reps, warmups=1)
                else:
                    with threadpool_limits(limits=limit, user_api="blas"):
                        sec = median_time(chunked(fn), reps, warmups=1)
                rate = n_total / sec
                print(
                    f"{n_total:6d} x {label:<21s} {sec:7.3f} s  {rate:9.0f} roll-outs/s  "
                    f"({'>= 10,000/s: met' if rate >= 10_000 else '>= 10,000/s: NOT met'})"
                )


if __name__ == "__main__":
    main()
