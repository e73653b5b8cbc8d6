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

Against the machine: each round-1 report also counts the arithmetic of the matrix products
each side's training needed (forward and backward of every epoch each member ran, plus its
validation passes; biases as a column of ones) and divides it by this core's rate for one large
matrix product in that side's dtype (torch float32 for ours, NumPy float64 for sklearn's),
measured in the same run: the time the products would take at the machine's GEMM rate, and
how far each fit is from it. ``--profile`` times the first epochs of the full grid call by call,
in place and each call again hot (repeated back to back), by kind of operation.

Usage::

    python benchmarks/bench_grid_search.py            # the full 48-network grid
    python benchmarks/bench_grid_search.py --quick    # 2 x 2 x 2 grid, a quick estimate
    python benchmarks/bench_grid_search.py --rounds 3 # alternate the sides 3 times, print the spread
    python benchmarks/bench_grid_search.py --profile --no-sklearn  # where an epoch's time goes
"""

from __future__ import annotations

import argparse
import collections
import itertools
import time
import timeit
import warnings
from typing import Any

import numpy as np
import torch
from sklearn.exceptions import ConvergenceWarning
from sklearn.metrics import r2_score
from sklearn.model_selection import train_test_split
from sklearn.neural_network import MLPRegressor
from threadpoolctl import threadpool_limits

from dmpmanifold._blas import describe_blas
from dmpmanifold.estimators import dnn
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


def product_flops(depth: int, width: int, n_epochs: int, n_train: int, n_val: int, n_in: int, n_out: int) -> float:
    """Floating-point operations of the matrix products of one member's training.

    Per row, forward: every layer's (fan_in + 1) x fan_out multiply-adds (the bias as an input
    of ones); backward: every layer's weight gradient (as many) and the input gradient of every
    layer but the first. Per epoch the training rows go forward and backward once and the
    validation rows forward once (the early-stopping score). ReLU, the loss and the optimiser
    are element-wise and not counted.
    """
    fans = [n_in] + [width] * depth
    outs = [width] * depth + [n_out]
    forward = sum(2 * (fi + 1) * fo for fi, fo in zip(fans, outs))
    backward = forward + sum(2 * fi * fo for fi, fo in zip(fans[1:], outs[1:]))
    return float(n_epochs) * (n_train * (forward + backward) + n_val * forward)


def gemm_rate(dtype: str, n: int = 512) -> float:
    """This core's rate [FLOP/s] for one n x n matrix product, best of 5: torch float32 (MKL,
    as DNNEstimator) or NumPy float64 (as MLPRegressor), one thread."""
    if dtype == "float32":
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            a, b, c = torch.randn(n, n), torch.randn(n, n), torch.empty(n, n)
            t = min(timeit.repeat(lambda: torch.mm(a, b, out=c), number=10, repeat=5)) / 10
        finally:
            torch.set_num_threads(threads)
    else:
        rng = np.random.default_rng(0)
        a, b, c = rng.standard_normal((n, n)), rng.standard_normal((n, n)), np.empty((n, n))
        with threadpool_limits(limits=1):
            t = min(timeit.repeat(lambda: np.matmul(a, b, out=c), number=10, repeat=5)) / 10
    return 2.0 * n**3 / t


def print_machine_floor(side: str, flops: float, wall_s: float, dtype: str) -> None:
    rate = gemm_rate(dtype)
    floor = flops / rate
    print(f"  against the machine: {flops / 1e9:.1f} GFLOP of matrix products in {dtype}, "
          f"{flops / wall_s / 1e9:.1f} GFLOP/s = {flops / wall_s / rate:.0%} of this core's {dtype} GEMM "
          f"rate ({rate / 1e9:.1f} GFLOP/s, {side} measured now): the products alone would take {floor:.2f} s "
          f"there, the fit took {wall_s / floor:.1f}x that")


def _epoch_calls(Xs: np.ndarray, Ys: np.ndarray, grid: dict, seed: int):
    """The fit's grid at its start and one epoch's bound calls (DNNEstimator's private trainer)."""
    est = DNNEstimator(**grid, random_state=seed, n_threads=1)
    cfg = est._check_params(Ys.shape[1])
    order = dnn._DataOrder(len(Xs), cfg["fraction"], seed)
    g = dnn._start_grid(Xs, Ys, order, seed, cfg)
    g.train_epoch(order.epoch())  # binds the epoch's calls; not timed (first touch)
    return g, order


def _run_epoch(g, order) -> list[float]:
    """One epoch as train_epoch runs it, with each call's time [s]."""
    perm = order.epoch()
    torch.index_select(g._x_train, 0, perm, out=g._X)
    torch.index_select(g._y_train, 0, perm, out=g._Y)
    pc, times = time.perf_counter, []
    for call in g._plan:
        t = pc()
        call()
        times.append(pc() - t)
    return times


def profile_epochs(Xs: np.ndarray, Ys: np.ndarray, grid: dict, seed: int, n_epochs: int = 5) -> None:
    """Where an epoch of the grid goes: each call in place and hot, by kind; each width alone.

    Reaches into DNNEstimator's private trainer (``_start_grid``, ``_Grid._plan``), on purpose:
    the public fit has no per-operation clock (``_run_epoch`` is ``train_epoch`` with a clock
    around each call). The grid is at its start, every member training: the fit's costliest
    epochs. "Hot" runs each call 20 times back to back, its operands in cache. In place, each
    call also pays its own clock reading (~0.26 us on the benchmark machine, ~0.7 ms of an epoch
    of 2,769 calls), so the in-place / hot ratios lean high. The per-width lines train each width's members as a grid of their own and divide the
    epoch's product arithmetic (see product_flops) by its time.
    """
    kinds = {"bmm": "matrix products", "clamp_min": "ReLU", "threshold_backward": "ReLU",
             "_fused_adam_": "Adam", "add_": "Adam", "mul": "Adam", "sub": "loss gradient",
             "sign_": "loss gradient", "mul_": "loss gradient"}
    rate = gemm_rate("float32")
    with dnn._torch_cpu_settings(1), torch.inference_mode():
        g, order = _epoch_calls(Xs, Ys, grid, seed)
        kind = []
        for call in g._plan:
            f = getattr(call, "func", call)
            kind.append(kinds.get("threshold_backward" if f is dnn._relu_backward else getattr(f, "__name__", ""), "other"))
        in_place = collections.defaultdict(float)
        for _ in range(n_epochs):
            for t, k in zip(_run_epoch(g, order), kind):
                in_place[k] += t / n_epochs
        hot = collections.defaultdict(float)
        for call, k in zip(g._plan, kind):
            call()
            t = time.perf_counter()
            for _ in range(20):
                call()
            hot[k] += (time.perf_counter() - t) / 20
        total_in, total_hot = sum(in_place.values()), sum(hot.values())
        print(f"\nprofile: one epoch of all {sum(st.n_members for st in g.stacks)} members at the start of the "
              f"fit, {len(g._plan)} calls; mean of {n_epochs} epochs")
        print(f"  in place {total_in * 1e3:.2f} ms, every call hot {total_hot * 1e3:.2f} ms "
              f"(in place / hot {total_in / total_hot:.2f})")
        for k in sorted(hot, key=lambda k: -in_place[k]):
            print(f"  {k:16s} {in_place[k] * 1e3:6.2f} ms in place ({in_place[k] / total_in:4.0%}), "
                  f"{hot[k] * 1e3:6.2f} ms hot ({in_place[k] / hot[k]:.2f}x), {kind.count(k)} calls")
        n_val = len(order.val_idx)
        n_train = len(Xs) - n_val
        print(f"  each width alone (its members as a grid of their own), against this core's float32 GEMM rate "
              f"({rate / 1e9:.1f} GFLOP/s):")
        for width in grid["neurons"]:
            one = {**grid, "neurons": (width,)}
            g1, order1 = _epoch_calls(Xs, Ys, one, seed)
            epoch_s = float(np.median([sum(_run_epoch(g1, order1)) for _ in range(n_epochs)]))
            flops = sum(product_flops(d, width, 1, n_train, 0, Xs.shape[1], Ys.shape[1])
                        for d, _ in itertools.product(grid["hidden_layers"], grid["learning_rates"]))
            print(f"    {width:3d} neurons (stack width {dnn._stack_width(width)}): {epoch_s * 1e3:6.2f} ms per epoch, "
                  f"{len(g1._plan)} calls, {flops / epoch_s / 1e9:5.1f} GFLOP/s = {flops / epoch_s / rate:4.0%} of the rate")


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
    ap.add_argument("--profile", action="store_true",
                    help="before the rounds, time the grid's first epochs call by call, in place and hot (see the module text)")
    args = ap.parse_args()

    grid = QUICK_GRID if args.quick else FULL_GRID
    n_members = len(list(itertools.product(*grid.values())))
    X, Y = synthetic_throws(args.n, args.seed)
    X_test, Y_test = synthetic_throws(5000, args.seed + 1)
    print(f"grid: {n_members} networks {grid}; {args.n} synthetic tuples (a smooth stand-in map, not "
          f"simulated throws; see synthetic_throws); 1 thread each side")
    print(f"{describe_blas()} (sklearn's side); torch {torch.__version__}, CPU capability "
          f"{torch.backends.cpu.get_cpu_capability()} (ours)")
    x_mean, x_std = X.mean(axis=0), X.std(axis=0)
    y_mean, y_std = Y.mean(axis=0), Y.std(axis=0)
    Xs, Ys = (X - x_mean) / x_std, (Y - y_mean) / y_std  # the standardisation DNNEstimator applies
    if args.profile:
        profile_epochs(Xs, Ys, grid, args.seed)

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
            n_val = len(dnn._DataOrder(len(X), est.validation_fraction, args.seed).val_idx)
            flops = sum(product_flops(d, w, e, len(X) - n_val, n_val, X.shape[1], Y.shape[1]) for d, w, e in
                        zip(est.cv_results_["param_hidden_layers"], est.cv_results_["param_neurons"], epochs))
            print_machine_floor("torch", flops, ours_wall, est.dtype)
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
            n_val = len(sklearn_validation_rows(best["model"], len(Xs), Xs.shape[1], Ys.shape[1], args.seed))
            flops = sum(product_flops(d, w, r["n_iter"], len(Xs) - n_val, n_val, Xs.shape[1], Ys.shape[1])
                        for (d, w, _), r in ((row["params"], row) for row in rows))
            print_machine_floor("NumPy", flops, skl_wall, "float64")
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
