"""The paper's network grid search: DNNEstimator (all members stacked) vs MLPRegressor one by one.

Grid (paper Sec. 4.4.3 / 5.3): hidden layers {3, 5, 7, 8} x neurons {10, 20, 32, 64} x learning
rate {0.01, 0.001, 0.0005} = 48 networks, Adam, batch 32, <= 1000 epochs, early stop after 10
epochs without validation gain on a random 20 %, 500 tuples of a smooth synthetic task->meta map
shaped like the throw: (r in [0.6, 1.6] m, alpha in [-0.8, 0.8] rad) -> (R, beta, h).

Both sides get the same standardised data and run on one thread. Differences that remain:
- loss: DNNEstimator minimises the MAE (the paper's); MLPRegressor only has the squared error;
- stopping: DNNEstimator stops after ``patience`` epochs without any decrease of the validation
  MAE (the paper's / Keras's rule, tol = 0); MLPRegressor after n_iter_no_change + 1 epochs
  without a gain of ``tol`` = 1e-4 in validation R^2;
- split: each uses its own seeded 20 % split. "Validation MAE" below is, for each side, the mean
  over outputs of the MAE of standardised outputs on its own validation rows, for the member that
  minimises it (the paper's selection rule); MLPRegressor's split is recovered from its seed and
  checked against its recorded best validation R^2. A common held-out test set (5000 fresh
  tuples) compares the two selected networks on equal terms.

Usage::

    python benchmarks/bench_grid_search.py            # the full 48-network grid
    python benchmarks/bench_grid_search.py --quick    # 2 x 2 x 2 grid, a quick estimate
    python benchmarks/bench_grid_search.py --rounds 3 # alternate the sides 3 times, print the spread
"""

from __future__ import annotations

import argparse
import itertools
import time
import timeit
import warnings
from typing import Any

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.metrics import r2_score
from sklearn.model_selection import train_test_split
from sklearn.neural_network import MLPRegressor
from threadpoolctl import threadpool_limits

from dmpmanifold.estimators.dnn import DNNEstimator

FULL_GRID = dict(hidden_layers=(3, 5, 7, 8), neurons=(10, 20, 32, 64), learning_rates=(0.01, 0.001, 0.0005))
QUICK_GRID = dict(hidden_layers=(3, 5), neurons=(10, 32), learning_rates=(0.01, 0.001))


def synthetic_throws(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Smooth nonlinear stand-in for simulated throws: X (n, 2) = (r, alpha), Y (n, 3) = (R, beta, h)."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.6, 1.6, n)  # landing radius, m
    a = rng.uniform(-0.8, 0.8, n)  # landing angle, rad
    u = r - 0.6
    R = 0.5 + 0.2 * np.sqrt(u) * (1 - 0.15 * a**2)  # endpoint radius, m, in [0.5, 0.7]
    beta = a * (1 - 0.12 * u) + 0.05 * np.sin(3 * a) * u  # endpoint angle, rad
    h = 0.4 + 0.9 * u**2 * np.cos(a) + 0.1 * np.tanh(4 * (r - 1.1))  # endpoint height, m
    return np.column_stack([r, a]), np.column_stack([R, beta, h])


def sklearn_validation_rows(model: MLPRegressor, n: int, n_in: int, n_out: int, seed: int) -> np.ndarray:
    """Indices of the rows MLPRegressor held out, by replaying its random draws (weights, then split)."""
    rs = np.random.RandomState(seed)
    units = [n_in, *model.hidden_layer_sizes, n_out]
    for fan_in, fan_out in zip(units[:-1], units[1:]):
        rs.uniform(size=(fan_in, fan_out))
        rs.uniform(size=fan_out)
    _, val = train_test_split(np.arange(n), random_state=rs, test_size=model.validation_fraction)
    return val


def run_sklearn(Xs: np.ndarray, Ys: np.ndarray, grid: dict, seed: int) -> tuple[float, list[dict]]:
    rows = []
    t0 = time.perf_counter()
    for depth, width, lr in itertools.product(grid["hidden_layers"], grid["neurons"], grid["learning_rates"]):
        model = MLPRegressor(
            hidden_layer_sizes=(width,) * depth,
            solver="adam",
            learning_rate_init=lr,
            batch_size=32,
            max_iter=1000,
            early_stopping=True,
            validation_fraction=0.2,
            n_iter_no_change=10,
            random_state=seed,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            model.fit(Xs, Ys)
        rows.append({"params": (depth, width, lr), "model": model, "n_iter": model.n_iter_})
    elapsed = time.perf_counter() - t0
    for row in rows:  # outside the timed loop
        model = row["model"]
        val = sklearn_validation_rows(model, len(Xs), Xs.shape[1], Ys.shape[1], seed)
        pred = model.predict(Xs[val])
        r2 = r2_score(Ys[val], pred)
        if not np.isclose(r2, model.best_validation_score_, rtol=1e-9, atol=1e-12):
            raise RuntimeError("could not recover MLPRegressor's validation split; its MAE would be wrong")
        row["val_mae"] = float(np.abs(pred - Ys[val]).mean())
    return elapsed, rows


def run_ours(X: np.ndarray, Y: np.ndarray, grid: dict, seed: int) -> tuple[float, float, DNNEstimator]:
    est = DNNEstimator(**grid, random_state=seed, n_threads=1)
    c0, t0 = time.process_time(), time.perf_counter()
    est.fit(X, Y)
    return time.perf_counter() - t0, time.process_time() - c0, est


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 x 2 x 2 grid instead of the paper's 4 x 4 x 3")
    ap.add_argument("--n", type=int, default=500, help="training tuples (default 500)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=1,
                    help="alternate the two sides this many times and print the spread of the speed-up (default 1)")
    ap.add_argument("--no-sklearn", action="store_true", help="time DNNEstimator only")
    args = ap.parse_args()

    grid = QUICK_GRID if args.quick else FULL_GRID
    n_members = len(list(itertools.product(*grid.values())))
    X, Y = synthetic_throws(args.n, args.seed)
    X_test, Y_test = synthetic_throws(5000, args.seed + 1)
    print(f"grid: {n_members} networks {grid}; {args.n} synthetic tuples (a smooth stand-in map, not "
          f"simulated throws; see synthetic_throws); 1 thread each side")
    x_mean, x_std = X.mean(axis=0), X.std(axis=0)
    y_mean, y_std = Y.mean(axis=0), Y.std(axis=0)
    Xs, Ys = (X - x_mean) / x_std, (Y - y_mean) / y_std  # the standardisation DNNEstimator applies

    rounds = []  # per round: ours wall [s], sklearn wall [s] or NaN, held-out MAE ours, sklearn or NaN
    first: dict[str, Any] = {}  # round 1's results: later rounds print their timings and are checked against it
    for rnd in range(1, max(1, args.rounds) + 1):
        if args.rounds > 1:
            print(f"\n=== round {rnd} of {args.rounds} ===")
        # -- ours ---------------------------------------------------------------------------
        ours_wall, ours_cpu, est = run_ours(X, Y, grid, args.seed)
        ours_test = np.abs(est.predict(X_test) - Y_test).mean(axis=0)
        ours_test_std = float(np.mean(ours_test / y_std))
        epochs = est.cv_results_["n_epochs"]
        print(f"\nDNNEstimator (stacked): {ours_wall:.2f} s wall, {ours_cpu:.2f} s CPU")
        if rnd == 1:
            first["ours"] = (est.cv_results_["val_mae"], ours_test)
            print(f"  epochs per member: min {epochs.min()}, median {int(np.median(epochs))}, max {epochs.max()}, "
                  f"total {epochs.sum()}")
            print(f"  best {est.best_params_}: validation MAE (standardised) {est.best_val_mae_:.5f}")
            print(f"  test MAE R {ours_test[0] * 1e3:.2f} mm, beta {np.degrees(ours_test[1]):.3f} deg, "
                  f"h {ours_test[2] * 1e3:.2f} mm")
            one = X_test[:1]  # run-time query cost
            n_rep = 2000
            t_predict = min(timeit.repeat(lambda: est.predict(one), number=n_rep, repeat=3)) / n_rep
            t_forward = min(timeit.repeat(lambda: est._forward_numpy(one), number=n_rep, repeat=3)) / n_rep
            print(f"  one query: predict {t_predict * 1e6:.1f} us (input checks included), "
                  f"network alone {t_forward * 1e6:.1f} us")
        else:
            same = all(np.array_equal(a, b) for a, b in zip(first["ours"], (est.cv_results_["val_mae"], ours_test)))
            print(f"  same networks as round 1 (every validation MAE and the held-out MAE bit for bit): "
                  f"{'yes' if same else 'NO'}")
        if args.no_sklearn:
            rounds.append((ours_wall, np.nan, ours_test_std, np.nan))
            continue

        # -- scikit-learn, one network after the other ---------------------------------------
        with threadpool_limits(limits=1):
            c0 = time.process_time()
            skl_wall, rows = run_sklearn(Xs, Ys, grid, args.seed)
            skl_cpu = time.process_time() - c0
        best = min(rows, key=lambda r: r["val_mae"])
        skl_test = np.abs(best["model"].predict((X_test - x_mean) / x_std) * y_std + y_mean - Y_test).mean(axis=0)
        skl_test_std = float(np.mean(skl_test / y_std))
        print(f"\nMLPRegressor (sequential): {skl_wall:.2f} s wall, {skl_cpu:.2f} s CPU (incl. split check)")
        if rnd == 1:
            first["sklearn"] = (np.array([r["val_mae"] for r in rows]), skl_test)
            iters = np.array([r["n_iter"] for r in rows])
            depth, width, lr = best["params"]
            print(f"  epochs per member: min {iters.min()}, median {int(np.median(iters))}, max {iters.max()}, "
                  f"total {iters.sum()}")
            print(f"  best {{'hidden_layers': {depth}, 'neurons': {width}, 'learning_rate': {lr}}}: "
                  f"validation MAE (standardised) {best['val_mae']:.5f}")
            print(f"  test MAE R {skl_test[0] * 1e3:.2f} mm, beta {np.degrees(skl_test[1]):.3f} deg, "
                  f"h {skl_test[2] * 1e3:.2f} mm")
            # The two validation MAEs are on different 20 % splits (each side's own): not
            # comparable, printed for the record. The comparison is on the common held-out set.
            print(f"best validation MAE (each on its own split, not comparable): ours {est.best_val_mae_:.5f}, "
                  f"sklearn {best['val_mae']:.5f}")
            print(f"common held-out test set (5000 fresh synthetic tuples), MAE of standardised outputs, mean over "
                  f"R, beta, h: ours {ours_test_std:.5f} vs sklearn {skl_test_std:.5f} (ratio "
                  f"{ours_test_std / skl_test_std:.2f}; {'ours better' if ours_test_std < skl_test_std else 'sklearn better'})")
            print(f"test MAE ours / sklearn per output (R, beta, h): {np.round(ours_test / skl_test, 2).tolist()}")
        else:
            same = all(np.array_equal(a, b) for a, b in
                       zip(first["sklearn"], (np.array([r["val_mae"] for r in rows]), skl_test)))
            print(f"  same networks as round 1 (sklearn's validation MAEs and held-out MAE bit for bit): "
                  f"{'yes' if same else 'NO'}")
        print(f"speed-up (wall): {skl_wall / ours_wall:.1f}x  (goal >= 10x)")
        rounds.append((ours_wall, skl_wall, ours_test_std, skl_test_std))

    if len(rounds) > 1:
        r = np.array(rounds)  # (rounds, 4)
        print(f"\n=== {len(rounds)} rounds{'' if args.no_sklearn else ', alternating'} ===")
        for k, (o, s_, ot, st) in enumerate(rounds, 1):
            line = f"  round {k}: ours {o:.2f} s"
            if not args.no_sklearn:
                line += f", sklearn {s_:.2f} s, speed-up {s_ / o:.1f}x; held-out MAE ours {ot:.5f}, sklearn {st:.5f}"
            print(line)
        print(f"  ours wall min {r[:, 0].min():.2f} / median {np.median(r[:, 0]):.2f} / max {r[:, 0].max():.2f} s")
        if not args.no_sklearn:
            speed = r[:, 1] / r[:, 0]
            print(f"  sklearn wall min {r[:, 1].min():.2f} / max {r[:, 1].max():.2f} s")
            print(f"  speed-up min {speed.min():.1f}x, median {np.median(speed):.1f}x, max {speed.max():.1f}x "
                  f"(goal >= 10x met in {int((speed >= 10).sum())} of {len(speed)} rounds)")

if __name__ == "__main__":
    main()
