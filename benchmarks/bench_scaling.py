"""How cost grows with the work: each part of the pipeline swept over decades, with log-log slopes.

Sweeps (one machine, this process; the MuJoCo sweep uses every core through joblib):

- forward throws per flight model (``simulate_throws``): 10^1 .. 10^6 throws; the strike task's
  forward model (``StrikeTask.outcomes``) over the same decades;
- the throw Adapter's ``plan_many`` (kernel map on 125 factorial throws): 10^1 .. 10^5 targets;
- the kernel map's fit (the study's ``make_map(cfg, "kernel", ...)``) on factorial sets
  q = 2, 3, 5, 10 (8 .. 1000 tuples, the study's sizes) and beyond, q = 22, 46 (~10^4, ~10^5);
- the network map's fit (the study's ``make_map(cfg, "dnn", ...)``: its grid, one thread) on
  uniform sets of 8 .. 1000 tuples and beyond (10^4, 10^5);
- MuJoCo data sets (``simulate_throws(flight="mujoco", n_jobs=-1)``): 10, 100, 1000 throws.

Per point: the best of repeats for points under ~0.2 s, one run above. A sweep stops when the
next point, predicted from the last slope (or linearly), would exceed the cap per point
(``--cap-s``; default 60 s, 10 s with ``--quick``); the skipped points are printed as such.
The slope between consecutive points is d log(cost) / d log(n): 1 = linear, 0 = fixed cost.

Usage::

    python benchmarks/bench_scaling.py                 # full sweep, writes docs/figures/scaling.png + .json
    python benchmarks/bench_scaling.py --quick         # smoke run (~1 min), no figure unless --figure
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path
from typing import Callable

import numpy as np

from dmpmanifold._blas import describe_blas

ROOT = Path(__file__).resolve().parent.parent


def timed(fn: Callable[[], object], budget_s: float = 0.2, max_repeats: int = 20) -> float:
    """Best wall time of ``fn`` [s]: repeated while the total stays under ``budget_s``."""
    t0 = time.perf_counter()
    fn()
    best = time.perf_counter() - t0
    total, k = best, 1
    while total + best < budget_s and k < max_repeats:
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best, total, k = min(best, dt), total + dt, k + 1
    return best


def sweep(name: str, sizes: list[int], make: Callable[[int], Callable[[], object]], cap_s: float,
          unit: str) -> dict:
    """Time ``make(n)()`` for each n in ``sizes``; stop before a point predicted above ``cap_s``."""
    points: list[tuple[int, float]] = []
    skipped: list[int] = []
    print(f"\n{name}")
    print(f"  {'n':>9} {'seconds':>10} {'per ' + unit:>14} {'slope':>7}")
    for n in sizes:
        if points:
            n0, t0 = points[-1]
            slope = 1.0
            if len(points) >= 2:
                (n1, t1), (n2, t2) = points[-2], points[-1]
                slope = max(1.0, math.log(t2 / t1) / math.log(n2 / n1))  # never predict below linear
            predicted = t0 * (n / n0) ** slope
            if predicted > cap_s:
                skipped.append(n)
                print(f"  {n:>9,} {'skipped':>10}  (predicted {predicted:,.0f} s > cap {cap_s:g} s)")
                continue
        fn = make(n)
        t = timed(fn)
        slope_txt = ""
        if points:
            n0, t0 = points[-1]
            slope_txt = f"{math.log(t / t0) / math.log(n / n0):7.2f}"
        points.append((n, t))
        per = t / n
        per_txt = f"{per * 1e6:10.2f} us" if per < 0.1 else f"{per:10.3f} s "
        print(f"  {n:>9,} {t:10.4f} {per_txt:>14} {slope_txt:>7}")
    return {"name": name, "unit": unit, "n": [p[0] for p in points], "seconds": [p[1] for p in points],
            "skipped": skipped}


def forward_sweeps(quick: bool, cap_s: float) -> list[dict]:
    from dmpmanifold.tasks.throw.designs import uniform
    from dmpmanifold.tasks.throw.simulate import simulate_throws
    from dmpmanifold.tasks.throw.throw import default_task

    task = default_task()
    _ = task.R_max_m  # the task's set-up (TDMP fit, typical roll-out): once per process, not timed
    top = 5 if quick else 6
    out = []
    for flight in ("ballistic", "attenuated", "drag"):
        def make(n: int, flight: str = flight):
            R, b, h = uniform(n, seed=0)
            return lambda: simulate_throws(R, b, h, flight=flight, task=task)

        out.append(sweep(f"forward throws, {flight} (simulate_throws)", [10**k for k in range(1, top + 1)], make,
                         cap_s, "throw"))
    out.append(strike_sweep(top, cap_s))
    return out


def strike_sweep(top: int, cap_s: float) -> dict:
    """The strike task's forward model (``StrikeTask.outcomes``: the DMP's contact velocity, the
    impact, the Coulomb slide), batched, on uniform (tau_s, psi_deg) meta points."""
    from dmpmanifold.tasks.strike import StrikeTask

    task = StrikeTask()
    box = task.meta_space
    lo, hi = box.to_si(box.low[None, :])[0], box.to_si(box.high[None, :])[0]  # (2,) each, SI
    task.outcomes(lo[None, :])  # the task's set-up (typical motion, contact): once, not timed
    rng = np.random.default_rng(0)

    def make(n: int):
        meta = lo + (hi - lo) * rng.random((n, len(lo)))  # (n, 2) SI
        return lambda: task.outcomes(meta)

    return sweep("forward strikes (StrikeTask.outcomes)", [10**k for k in range(1, top + 1)], make, cap_s, "strike")


def plan_many_sweep(quick: bool, cap_s: float) -> dict:
    from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
    from dmpmanifold.tasks.throw.dataset import simulate_dataset
    from dmpmanifold.tasks.throw.map import TaskMetaMap

    train, meta = simulate_dataset("factorial", "ballistic", q=5)
    test, _ = simulate_dataset("uniform", "ballistic", n=500, seed=1)
    adapter = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    r, a, h = test.r_m.to_numpy(), np.deg2rad(test.alpha_deg.to_numpy()), test.h_m.to_numpy()
    ok = ~adapter.plan_many(r, a, h, on_refusal="flag").refused
    r, a, h = r[ok], a[ok], h[ok]  # targets the map accepts: plan_many's common path
    rng = np.random.default_rng(0)

    def make(n: int):
        idx = rng.integers(0, len(r), n)
        R, A, H = r[idx], a[idx], h[idx]
        return lambda: adapter.plan_many(R, A, H)

    top = 4 if quick else 5
    return sweep("Adapter.plan_many (meta, weights, release, landing; no trajectories)",
                 [10**k for k in range(1, top + 1)], make, cap_s, "target")


def fit_sweeps(quick: bool, cap_s: float) -> list[dict]:
    from dmpmanifold.tasks.throw.study.config import StudyConfig
    from dmpmanifold.tasks.throw.study.steps import make_map
    from dmpmanifold.tasks.throw.dataset import simulate_dataset

    cfg = StudyConfig.from_toml()
    if quick:
        cfg = cfg.with_quick()  # the grid of `dmpmanifold reproduce --quick`
    sets: dict[tuple[str, int], object] = {}

    def data(design: str, n: int):
        if (design, n) not in sets:
            if design == "factorial":
                sets[(design, n)] = simulate_dataset("factorial", "ballistic", q=round(n ** (1 / 3)))[0]
            else:
                sets[(design, n)] = simulate_dataset("uniform", "ballistic", n=n, seed=7)[0]
        return sets[(design, n)]

    make_map(cfg, "kernel", "ballistic").fit(data("factorial", 27))  # untimed: first-call imports and set-up
    qs = [2, 3, 5, 10, 22] if quick else [2, 3, 5, 10, 22, 46]
    kernel = sweep("kernel map fit (the study's make_map 'kernel'; factorial q^3 sets)", [q**3 for q in qs],
                   lambda n: (lambda df=data("factorial", n): make_map(cfg, "kernel", "ballistic").fit(df)),
                   cap_s, "tuple")
    grid = (f"{len(cfg.dnn_hidden_layers) * len(cfg.dnn_neurons) * len(cfg.dnn_learning_rates)} networks: layers "
            f"{list(cfg.dnn_hidden_layers)} x neurons {list(cfg.dnn_neurons)} x lr {list(cfg.dnn_learning_rates)}, "
            f"<= {cfg.dnn_max_epochs} epochs")
    from dmpmanifold.estimators.dnn import DNNEstimator

    warm = data("uniform", 27)  # untimed: torch's one-off start-up (kernels, thread pool) is not the grid's cost
    DNNEstimator(hidden_layers=2, neurons=8, learning_rates=0.01, max_epochs=3).fit(
        warm[["r_m", "alpha_deg"]].to_numpy(), warm[["R_m", "beta_deg", "h_m"]].to_numpy())
    sizes = [8, 27, 125, 1000, 10_000] if quick else [8, 27, 125, 1000, 10_000, 100_000]
    dnn = sweep(f"network map fit (the study's grid search, {grid}; uniform sets, 1 thread)", sizes,
                lambda n: (lambda df=data("uniform", n): make_map(cfg, "dnn", "ballistic").fit(df)), cap_s, "tuple")
    return [kernel, dnn]


def mujoco_sweep(quick: bool, cap_s: float) -> dict:
    from dmpmanifold.tasks.throw.designs import uniform
    from dmpmanifold.tasks.throw.simulate import simulate_throws

    R, b, h = uniform(2, seed=1)
    simulate_throws(R, b, h, flight="mujoco", n_jobs=-1)  # untimed: worker start-up, model compilation

    def make(n: int):
        R, b, h = uniform(n, seed=2)
        return lambda: simulate_throws(R, b, h, flight="mujoco", n_jobs=-1)

    sizes = [2, 6, 20] if quick else [10, 100, 1000]
    return sweep(f"MuJoCo data set (simulate_throws flight='mujoco', n_jobs=-1: {os.cpu_count()} cores)", sizes,
                 make, cap_s, "throw")


def figure(series: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.5, 5.5))
    for s in series:
        if len(s["n"]) < 2:
            continue
        n, t = np.asarray(s["n"], float), np.asarray(s["seconds"], float)
        (line,) = ax.loglog(n, t, "o-", label=s["name"].split(" (")[0])
        # the last measured slope carried on to 10^7 (dashed): where one machine runs out
        slope = math.log(t[-1] / t[-2]) / math.log(n[-1] / n[-2])
        n_ext = np.array([n[-1], 1e7])
        ax.loglog(n_ext, t[-1] * (n_ext / n[-1]) ** max(slope, 0.0), "--", color=line.get_color(), alpha=0.5)
    for secs, label in ((60, "1 min"), (3600, "1 h"), (86400, "1 day")):
        ax.axhline(secs, color="grey", lw=0.8, ls=":")
        ax.text(12, secs * 1.15, label, color="grey", fontsize=8)
    ax.set_xlabel("work (throws, targets or training tuples)")
    ax.set_ylabel("wall time on one machine [s]")
    ax.set_title(f"How cost grows with the work ({os.cpu_count()} cores, {platform.machine()}); dashed: last slope extended")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, which="major", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=120)
    os.replace(tmp, path)
    print(f"\nwrote {path}")


def markdown_table(series: list[dict]) -> str:
    """The sweeps as one Markdown table: seconds per decade of work, and the top slope."""
    decades = sorted({round(math.log10(n)) for s in series for n in s["n"] + s["skipped"]})
    head = "| work | " + " | ".join(f"10^{d}" for d in decades) + " | slope (last decade) |"
    rows = [head, "|" + " --- |" * (len(decades) + 2)]
    for s in series:
        cells: dict[int, str] = {}
        for n, t in zip(s["n"], s["seconds"]):
            d = round(math.log10(n))
            text = f"{t:.3g} s" if t >= 0.01 else f"{t * 1e3:.2g} ms"
            if n != 10**d:  # the study's sizes (8, 27, 125, ...): name them
                text += f" (n={n:,})"
            cells[d] = f"{cells[d]}; {text}" if d in cells else text
        for n in s["skipped"]:
            cells.setdefault(round(math.log10(n)), "(cap)")
        slope = ""
        if len(s["n"]) >= 2:
            slope = f"{math.log(s['seconds'][-1] / s['seconds'][-2]) / math.log(s['n'][-1] / s['n'][-2]):.2f}"
        rows.append(f"| {s['name'].split(' (')[0]} | " + " | ".join(cells.get(d, "") for d in decades) + f" | {slope} |")
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer and smaller points, cap 10 s a point (a smoke test)")
    ap.add_argument("--cap-s", type=float, help="skip a point predicted to take longer [s] (default 60, quick 10)")
    ap.add_argument("--figure", type=Path, help="figure path (default docs/figures/scaling.png; none with --quick)")
    ap.add_argument("--json", type=Path, help="also write the measurements here (default: beside the figure)")
    ap.add_argument("--only", choices=("forward", "plan_many", "fits", "mujoco"), action="append",
                    help="run only these sweeps (repeatable)")
    args = ap.parse_args()
    cap = args.cap_s if args.cap_s is not None else (10.0 if args.quick else 60.0)
    only = set(args.only or ("forward", "plan_many", "fits", "mujoco"))
    print(f"machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}; cap {cap:g} s a point"
          f"{'; QUICK' if args.quick else ''}")
    print(describe_blas())
    series: list[dict] = []
    t0 = time.perf_counter()
    if "forward" in only:
        series += forward_sweeps(args.quick, cap)
    if "plan_many" in only:
        series.append(plan_many_sweep(args.quick, cap))
    if "fits" in only:
        series += fit_sweeps(args.quick, cap)
    if "mujoco" in only:
        series.append(mujoco_sweep(args.quick, cap))
    print(f"\nwhole sweep: {time.perf_counter() - t0:.0f} s\n")
    print(markdown_table(series))
    fig_path = args.figure or (None if args.quick else ROOT / "docs" / "figures" / "scaling.png")
    if fig_path is not None:
        figure(series, fig_path)
    json_path = args.json or (fig_path.with_suffix(".json") if fig_path is not None else None)
    if json_path is not None:
        record = {"cores": os.cpu_count(), "quick": args.quick, "cap_s": cap, "series": series}
        tmp = json_path.with_name(json_path.name + ".tmp")
        tmp.write_text(json.dumps(record, indent=1), encoding="utf-8")
        os.replace(tmp, json_path)
        print(f"wrote {json_path}")


if __name__ == "__main__":
    main()
