"""Maps on our throws (issues 5, 11): 125-tuple factorial training set, 125-tuple uniform test set.

Prints, per flight model and method, the fit time, the meta-parameter errors (R: MSAE,
beta: MAE), the task errors of the planned throws re-simulated (r: MSAE, alpha: MAE; plans
outside the meta box are clipped to it to re-throw, counted as "clipped"), and how many
targets ``Adapter(model).plan`` refuses (outside the training hull, or a predicted miss beyond
its 2 % / 1 deg tolerance). A second table throws at 12 random interior targets (endpoints
drawn uniformly in the inner 80 % of the meta box) through ``Adapter.plan`` one at a time.

"default map" is ``fit_default_map(train, flight=flight, groups=[PCA grouping])``
(what ``dmpmanifold fit --method kernel`` is to run): kernel maps with input groups, sigmas and
input warps chosen by 5-fold cross-validation of the meta parameters, the radius output
warped or not as the cross-validated *re-thrown* task error of the training throws says
(folds holding out each interior level of the factorial design; the chosen rate is printed). "kernel, DEFAULT_MAP_PARAMS" is the first candidate
alone (no output warp). Everything is chosen on the training rows only.

Goals (issue 11): ballistic r <= 0.2 %, alpha <= 0.1 deg and no interior target refused; on both
flight models the default map at least as good as the best baseline (gmr, gp, kernel ridge,
knn, linear) on r and on alpha.
Run: python benchmarks/bench_maps.py [--dnn]   (--dnn adds the network's full grid search)
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.errors import OutOfManifoldError
from dmpmanifold.tasks.throw.evaluation import pointwise_errors, summarize
from dmpmanifold.estimators.kernel import DEFAULT_MAP_PARAMS
from dmpmanifold.tasks.throw.map import METHODS, TaskMetaMap, estimator_for
from dmpmanifold.tasks.throw.selection import analysis_groups as selection_groups
from dmpmanifold.tasks.throw.selection import fit_default_map
from dmpmanifold.tasks.throw.simulate import simulate_throws
from dmpmanifold.tasks.throw.throw import default_task

GOALS = {"ballistic": (0.002, 0.1), "attenuated": (0.01, 0.3)}
INPUTS, OUTPUTS = ("r_m", "alpha_deg", "h_m"), ("R_m", "beta_deg")
BASELINES = ("gmr", "gp", "kernel_ridge", "knn", "linear")


def make(method: str, **params):
    if method == "gmr" and method not in METHODS:  # until map.METHODS registers it
        from dmpmanifold.estimators.baselines import GMRBaseline

        return GMRBaseline(**params)
    return estimator_for(method, **params)


def analysis_groups(train):
    return selection_groups(train, INPUTS, OUTPUTS)


def interior_targets(flight: str, n: int = 12, seed: int = 3) -> tuple[np.ndarray, ...]:
    """Landing targets of endpoints drawn uniformly in the inner 80 % of the meta box."""
    box = default_task().config.box
    rng = np.random.default_rng(seed)
    lo = {k: v[0] + 0.1 * (v[1] - v[0]) for k, v in box.items()}
    hi = {k: v[1] - 0.1 * (v[1] - v[0]) for k, v in box.items()}
    R = rng.uniform(lo["R_m"], hi["R_m"], n)
    beta = np.deg2rad(rng.uniform(lo["beta_deg"], hi["beta_deg"], n))
    h = rng.uniform(lo["h_m"], hi["h_m"], n)
    res = simulate_throws(R, beta, h, flight=flight)
    return res.r, res.alpha, h


def plan_one_by_one(model: TaskMetaMap, flight: str, targets) -> tuple[int, float, float]:
    """Refusals of ``Adapter.plan`` and the re-thrown errors (r MSAE, alpha MAE deg) of the rest."""
    adapter = Adapter(model, flight=flight)
    refused, r_se, a_ae = 0, [], []
    for r, a, h in zip(*targets):
        try:
            plan = adapter.plan(r, a, h)
        except OutOfManifoldError:
            refused += 1
            continue
        land = simulate_throws([plan.R_m], [plan.beta_rad], [plan.h_m], flight=flight)
        r_se.append(abs(land.r[0] - r) / r)
        a_ae.append(abs(np.rad2deg(land.alpha[0] - a)))
    return refused, float(np.mean(r_se)) if r_se else np.nan, float(np.mean(a_ae)) if a_ae else np.nan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dnn", action="store_true", help="add the network's full grid search (minutes)")
    args = parser.parse_args()  # a typo such as --dmn was ignored and the run went on without it
    warnings.simplefilter("ignore")  # GP noise at its bound on noise-free data
    methods = [("default map (task-validated)", "select", None),
               ("kernel, DEFAULT_MAP_PARAMS", "kernel", "default"),
               ("kernel k=3, Eq. 9 (paper)", "kernel", {"n_kernels": 3}),
               ("kernel k=3, analysis groups", "kernel", "analysis"),
               ("kernel k=4, Eq. 9", "kernel", {"n_kernels": 4}),
               ("kernel k=5, Eq. 9", "kernel", {"n_kernels": 5}),
               ("gmr", "gmr", {}), ("gp", "gp", {}), ("kernel_ridge", "kernel_ridge", {}),
               ("knn", "knn", {}), ("linear", "linear", {})]
    if args.dnn:
        methods.append(("dnn (grid, r,alpha,h->R,beta)", "dnn", {}))
    summary = []
    for flight in ("ballistic", "attenuated"):
        train, _ = simulate_dataset("factorial", flight, q=5)
        test, _ = simulate_dataset("uniform", flight, n=125, seed=1)
        interior = interior_targets(flight)
        goal_r, goal_a = GOALS[flight]
        print(f"\n{flight}: train 125 factorial, test 125 uniform (issue-5 goal: r {100 * goal_r:g} %, alpha {goal_a:g} deg); "
              "12 interior targets through Adapter.plan")
        print(f"{'method':<30}{'fit s':>7}{'R %':>8}{'beta deg':>9}{'r %':>8}{'alpha deg':>10}{'clipped':>8}{'refused':>8}"
              f"{' | 12 interior: refused':>23}{'r %':>8}{'alpha deg':>10}")
        rows = {}
        for label, method, params in methods:
            if params == "analysis":
                params = {"n_kernels": 3, "input_groups": analysis_groups(train)}
            elif params == "default":
                params = dict(DEFAULT_MAP_PARAMS, group_candidates=[analysis_groups(train)])
            t0 = time.perf_counter()
            if method == "select":
                model, report = fit_default_map(train, INPUTS, OUTPUTS, flight=flight, groups=analysis_groups(train))
                label = f"default map: {report['chosen'].split(', ')[1]}"
            else:
                model = TaskMetaMap(make(method, **params), INPUTS, OUTPUTS)
                model.fit(train)
            fit_s = time.perf_counter() - t0
            s = summarize(pointwise_errors(model, test, flight))
            batch = Adapter(model, flight=flight).plan_many(test["r_m"].to_numpy(), np.deg2rad(test["alpha_deg"].to_numpy()),
                                                             test["h_m"].to_numpy(), on_refusal="flag")
            n_ref, ir, ia = plan_one_by_one(model, flight, interior)
            rows[label] = (s["r_msae"], s["alpha_mae_deg"])
            print(f"{label:<30}{fit_s:7.2f}{100 * s['R_msae']:8.3f}{s['beta_mae_deg']:9.3f}"
                  f"{100 * s['r_msae']:8.3f}{s['alpha_mae_deg']:10.3f}{s['n_outside_box']:8d}{int(batch.refused.sum()):8d}"
                  f"{n_ref:23d}{100 * ir:8.3f}{ia:10.3f}")
        best_r = min(rows[m][0] for m in rows if m.split(" ")[0] in BASELINES)
        best_a = min(rows[m][1] for m in rows if m.split(" ")[0] in BASELINES)
        d_r, d_a = next(v for k, v in rows.items() if k.startswith("default map"))
        summary.append(f"{flight}: default map r {100 * d_r:.3f} % vs best baseline {100 * best_r:.3f} % "
                       f"({'met' if d_r <= best_r else 'NOT met'}); alpha {d_a:.3f} deg vs {best_a:.3f} deg "
                       f"({'met' if d_a <= best_a else 'NOT met'})")
    print("\nagainst the best baseline (125 uniform test targets, re-thrown):")
    for line in summary:
        print("  " + line)


if __name__ == "__main__":
    main()
