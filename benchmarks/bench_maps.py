"""Maps on our throws (issue 5): 125-tuple factorial training set, 125-tuple uniform test set.

Prints, per flight model and method, the meta-parameter errors (R: MSAE, beta: MAE) and the
task errors of the planned throws re-simulated (r: MSAE, alpha: MAE), plus fit times.
Goal for the kernel map: <= 0.2 % / 0.1 deg (ballistic), <= 1 % / 0.3 deg (attenuated).
Run: python benchmarks/bench_maps.py [--dnn]   (--dnn adds the network's full grid search)
"""

from __future__ import annotations

import sys
import time

from dmpmanifold.data.dataset import simulate_dataset
from dmpmanifold.estimators.evaluation import pointwise_errors, summarize
from dmpmanifold.estimators.map import TaskMetaMap, estimator_for

GOALS = {"ballistic": (0.002, 0.1), "attenuated": (0.01, 0.3)}


def main() -> None:
    methods = [("kernel k=3", "kernel", {"n_kernels": 3}), ("kernel k=4", "kernel", {"n_kernels": 4}),
               ("kernel k=5", "kernel", {"n_kernels": 5}), ("kernel k=3, analysis groups", "kernel", "analysis"),
               ("gp", "gp", {}), ("kernel_ridge", "kernel_ridge", {}),
               ("knn", "knn", {}), ("linear", "linear", {})]
    if "--dnn" in sys.argv:
        methods.append(("dnn (grid, r,alpha,h->R,beta)", "dnn", {}))
    for flight in ("ballistic", "attenuated"):
        train, _ = simulate_dataset("factorial", flight, q=5)
        test, _ = simulate_dataset("uniform", flight, n=125, seed=1)
        goal_r, goal_a = GOALS[flight]
        print(f"\n{flight}: train 125 factorial, test 125 uniform (goal for the kernel map: r {100 * goal_r:g} %, alpha {goal_a:g} deg)")
        print(f"{'method':<32}{'fit s':>8}{'R %':>9}{'beta deg':>10}{'r %':>9}{'alpha deg':>11}{'outside box':>13}")
        for label, method, params in methods:
            if params == "analysis":
                from dmpmanifold.analysis import analyze

                groups = analyze(train).input_groups(("r_m", "alpha_deg", "h_m"), ("R_m", "beta_deg"))
                params = {"n_kernels": 3, "input_groups": groups}
            est = estimator_for(method, **params)
            inputs = ("r_m", "alpha_deg", "h_m")
            model = TaskMetaMap(est, inputs, ("R_m", "beta_deg"))
            t0 = time.perf_counter()
            model.fit(train)
            fit_s = time.perf_counter() - t0
            s = summarize(pointwise_errors(model, test, flight))
            print(f"{label:<32}{fit_s:8.2f}{100 * s['R_msae']:9.3f}{s['beta_mae_deg']:10.3f}"
                  f"{100 * s['r_msae']:9.3f}{s['alpha_mae_deg']:11.3f}{s['n_outside_box']:13d}")


if __name__ == "__main__":
    main()
