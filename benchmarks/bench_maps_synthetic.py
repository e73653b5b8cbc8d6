"""Task->meta maps on a smooth synthetic function (run: python benchmarks/bench_maps_synthetic.py).

Inputs ``[r, alpha, h]`` over a box like the task space (r 0.5-1.8, alpha +-1.2 rad,
h 0.4-1.4), outputs ``y1 = r (1 + 0.3 h^2) + 0.1 sin(alpha)`` and
``y2 = sin(alpha) (1 + 0.2 r) + 0.1 h``. Training sets: full factorial, q values per axis
(q^3 rows, as the paper's kernel data sets); test set: 125 uniform random points. Reports
the test MAE per output, fit time and predict time (125 rows; one row through
``predict_one`` for the kernel map). Medians of repeats with time.perf_counter; the machine
has 2 cores shared with other work: compare ratios within one run only.

``--query-cost`` prints instead the cost of one query of the README's Maps section: the kernel
map's ``predict_one`` (the default map's estimator, ``DEFAULT_MAP_PARAMS``, on the q = 5
factorial) and the network's ``predict`` of one row (one ``DNNEstimator`` of the paper's grid's
largest net, 8 layers x 64 neurons, trained for ``--dnn-epochs`` epochs: the query's cost does
not depend on how well it was trained). ``--q 2 --dnn-epochs 2`` checks it runs.
"""

from __future__ import annotations

import argparse
import time
import warnings
from typing import Any, Callable

import numpy as np

from dmpmanifold.estimators.baselines import (
    GaussianProcessBaseline,
    GMRBaseline,
    KernelRidgeBaseline,
    KNNBaseline,
    LinearExtrapolationBaseline,
)
from dmpmanifold.estimators.kernel import DEFAULT_MAP_PARAMS, KernelEstimator

LO = np.array([0.5, -1.2, 0.4])
HI = np.array([1.8, 1.2, 1.4])


def smooth(X: np.ndarray) -> np.ndarray:
    r, a, h = X.T
    return np.c_[r * (1 + 0.3 * h**2) + 0.1 * np.sin(a), np.sin(a) * (1 + 0.2 * r) + 0.1 * h]


def factorial(q: int) -> np.ndarray:
    axes = [np.linspace(lo, hi, q) for lo, hi in zip(LO, HI)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


MAKERS: dict[str, tuple[Callable[[], Any], int]] = {
    # name: (factory, largest q to try: the GP's optimiser is O(n^3) per step)
    "kernel k=3": (lambda: KernelEstimator(n_kernels=3), 10),
    "kernel k=4": (lambda: KernelEstimator(n_kernels=4), 10),
    "kernel k=7": (lambda: KernelEstimator(n_kernels=7), 10),
    # the default map's estimator (groups, sigmas, input and output warps by 5-fold CV)
    "kernel default": (lambda: KernelEstimator(**DEFAULT_MAP_PARAMS), 8),
    "gmr": (lambda: GMRBaseline(), 8),
    "gp": (lambda: GaussianProcessBaseline(), 7),
    "kernel ridge": (lambda: KernelRidgeBaseline(), 8),
    "knn": (lambda: KNNBaseline(), 10),
    "linear taylor": (lambda: LinearExtrapolationBaseline(), 10),
    "linear plane": (lambda: LinearExtrapolationBaseline(method="global"), 10),
}


def query_cost(q: int = 5, epochs: int = 50) -> None:
    """One query's cost, kernel map and network (the README's Maps section quotes both)."""
    from dmpmanifold.estimators.dnn import DNNEstimator

    X = factorial(q)
    Y = smooth(X)
    x = (LO + HI) / 2
    kernel = KernelEstimator(**DEFAULT_MAP_PARAMS).fit(X, Y)
    print(f"KernelEstimator(**DEFAULT_MAP_PARAMS) on the q = {q} factorial ({len(X)} rows): "
          f"predict_one {median_time(lambda: kernel.predict_one(x), 2000) * 1e6:.1f} us (median of 2000)")
    net = DNNEstimator(hidden_layers=8, neurons=64, learning_rates=0.001, max_epochs=epochs).fit(X, Y)
    row = x[None]
    print(f"DNNEstimator 8 x 64 ({epochs} epochs max): predict of 1 row "
          f"{median_time(lambda: net.predict(row), 2000) * 1e6:.1f} us (median of 2000)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--q", default="2,3,4,5,6,8,10", help="comma-separated values per axis")
    p.add_argument("--only", default="", help="comma-separated map names (default: all)")
    p.add_argument("--query-cost", action="store_true",
                   help="print only the cost of one query: kernel predict_one and the network's predict (1 row)")
    p.add_argument("--dnn-epochs", type=int, default=50, help="with --query-cost: the network's training epochs")
    args = p.parse_args()
    qs = [int(v) for v in args.q.split(",")]
    if args.query_cost:
        query_cost(q=qs[0] if args.q != p.get_default("q") else 5, epochs=args.dnn_epochs)
        return
    only = {s.strip() for s in args.only.split(",") if s.strip()}
    rng = np.random.default_rng(1)
    X_test = LO + (HI - LO) * rng.random((125, 3))
    Y_test = smooth(X_test)
    warnings.simplefilter("ignore")  # GP noise at its bound on noise-free data
    print(f"{'map':14s} {'q':>3s} {'n':>5s} {'MAE y1':>9s} {'MAE y2':>9s} {'fit s':>8s} {'pred125 ms':>10s} {'pred1 us':>9s}")
    for name, (make, q_max) in MAKERS.items():
        if only and name not in only:
            continue
        for q in qs:
            if q > q_max:
                continue
            X = factorial(q)
            Y = smooth(X)
            t0 = time.perf_counter()
            est = make().fit(X, Y)
            fit_s = time.perf_counter() - t0
            err = np.abs(est.predict(X_test) - Y_test).mean(axis=0)
            pred = median_time(lambda: est.predict(X_test), 20) * 1e3
            one_fn = est.predict_one if hasattr(est, "predict_one") else (lambda x: est.predict(x[None]))
            one = median_time(lambda: one_fn(X_test[0]), 500) * 1e6
            print(f"{name:14s} {q:3d} {len(X):5d} {err[0]:9.2e} {err[1]:9.2e} {fit_s:8.3f} {pred:10.2f} {one:9.1f}")
    # the run-time case: 1000 random rows, 343 kernels per output
    X = LO + (HI - LO) * np.random.default_rng(0).random((1000, 3))
    fit = median_time(lambda: KernelEstimator(n_kernels=7).fit(X, smooth(X)), 3)
    est = KernelEstimator(n_kernels=7).fit(X, smooth(X))
    print(f"\nKernelEstimator(n_kernels=7) on 1000 random rows: fit {fit:.3f} s (median of 3); "
          f"predict_one {median_time(lambda: est.predict_one(X_test[0]), 2000) * 1e6:.1f} us; "
          f"predict(1 row) {median_time(lambda: est.predict(X_test[:1]), 500) * 1e6:.1f} us")


if __name__ == "__main__":
    main()
