"""The robot cell (``--flight cell``) measured: release instant, release speed, spread, Table I, sensitivity.

Sections (``--section``, default all):

``release``  (issue 17 points 2 and 4) a q^3 factorial of the meta box thrown once each (camera
             off, seed 0): when the ball leaves its cup against the planned peak-speed instant
             (and the quasi-static prediction on the plan), and the release speed against the
             planned one (and the cup's own speed at that instant), tabulated over R x beta.
``spread``   (point 3) repeated throws per target (seeded variation, camera on): SD of the landing
             radius and angle per target.
``table1``   (point 5) the study's Table I (``unit_table1``, the same code as ``dmpmanifold
             reproduce``) with ``table1_robot_flight`` = the cell and = the ideal engine, the
             repeated-measures ANOVA over the data source, beside the paper's numbers.
``table1-repeats`` (point 5) Table I on the cell with repeated throws: ``--repeats`` times a new
             robot training set, new test throws and new re-throws of every plan (other seeds).
``sensitivity`` (point 5) one assumed parameter at a time at the ends of its range: the error of
             the ballistic- and attenuated-trained maps on the cell (the sim-trained rows of
             Table I; the robot-trained row needs the 45 robot throws per setting and is left to
             the full mode, ``--sensitivity-robot``).
``cost``     wall time per throw, cell vs ideal engine, same endpoints, same process.

Run: ``python benchmarks/check_robot_cell.py [--quick] [--n-jobs 2] [--section release]``.
Nothing here is fitted to the paper's Table I.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from dmpmanifold.tasks.throw.cell.parameters import (
    DEFAULT_PARAMETERS,
    assumed_parameters,
)
from dmpmanifold.tasks.throw.cell.sim import simulate_cell_throws
from dmpmanifold.tasks.throw.designs import factorial, robot_test
from dmpmanifold.tasks.throw.engine.sim import simulate_engine_throws

PAPER_TABLE1 = {  # paper Table I: MSAE r [%] (SD), MAE alpha [deg] (SD), as printed (docs/constants.md)
    "robot": (32, 0.07, 4.00, 2.72), "ballistic": (3, 0.00, 0.09, 0.05), "attenuated": (2, 0.01, 2.41, 0.46),
}


def section_release(q: int, n_jobs: int, figure: bool = False) -> None:
    R, beta, h = factorial(q)
    t0 = time.perf_counter()
    b = simulate_cell_throws(R, beta, h, seed=0, camera=False, n_jobs=n_jobs, on_unreachable="nan")
    wall = time.perf_counter() - t0
    ok = b.ok
    delay = b.column("release_time_s") - b.column("planned_release_time_s")  # (n,)
    qs = b.column("quasi_static_release_time_s") - b.column("planned_release_time_s")
    v = np.linalg.norm(b.column("release_velocity_mps", 3), axis=1)
    vp = np.linalg.norm(b.column("planned_release_velocity_mps", 3), axis=1)
    vh = np.linalg.norm(b.column("holder_velocity_mps", 3), axis=1)
    print(f"\n== release over a {q}^3 factorial of the box ({int(ok.sum())}/{len(ok)} throws ok, {wall:.1f} s wall, "
          f"{n_jobs} worker(s)) ==")
    if not ok.all():
        for i in np.flatnonzero(~ok):
            print(f"  failed: R={R[i]:.3f} beta={math.degrees(beta[i]):.1f} h={h[i]:.2f}: {b.reason[i]}")
    print("release instant - planned peak-speed instant [ms]: contact (quasi-static prediction on the plan)")
    print(f"{'R_m':>6} {'beta_deg':>9} " + " ".join(f"{'h=' + format(x, '.2f'):>16}" for x in np.unique(h)))
    for r in np.unique(R):
        for bb in np.unique(beta):
            cells = []
            for hh in np.unique(h):
                i = np.flatnonzero((R == r) & (beta == bb) & (h == hh))[0]
                cells.append(f"{1000 * delay[i]:+7.0f} ({1000 * qs[i]:+5.0f})")
            print(f"{r:6.3f} {math.degrees(bb):9.1f} " + " ".join(f"{c:>16}" for c in cells))
    print(f"all: delay mean {1000 * np.nanmean(delay):+.0f} ms, SD {1000 * np.nanstd(delay):.0f} ms, "
          f"range {1000 * np.nanmin(delay):+.0f} .. {1000 * np.nanmax(delay):+.0f} ms")
    print("\nrelease speed / planned release speed, mean over h (the cup's own speed / planned in brackets)")
    print(f"{'R_m':>6} " + " ".join(f"{'beta=' + format(math.degrees(x), '.0f'):>15}" for x in np.unique(beta)))
    for r in np.unique(R):
        row = []
        for bb in np.unique(beta):
            s = (R == r) & (beta == bb)
            row.append(f"{np.nanmean(v[s] / vp[s]):6.3f} ({np.nanmean(vh[s] / vp[s]):5.3f})")
        print(f"{r:6.3f} " + " ".join(f"{c:>15}" for c in row))
    print("by |beta|: " + ", ".join(f"{math.degrees(a):.0f} deg: {np.nanmean((v / vp)[np.isclose(np.abs(beta), a)]):.3f}"
                                  for a in np.unique(np.round(np.abs(beta), 9))))
    print("by h:      " + ", ".join(f"{x:.2f} m: {np.nanmean((v / vp)[h == x]):.3f}" for x in np.unique(h)))
    print(f"faster than planned in {int(np.sum(v > vp))}/{int(ok.sum())} throws; "
          f"speed ratio mean {np.nanmean(v / vp):.3f}, range {np.nanmin(v / vp):.3f} .. {np.nanmax(v / vp):.3f}")
    if figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
        for bb, mk in zip(np.unique(beta), "v^os<>"):
            for r, col in zip(np.unique(R), ("C0", "C1", "C2", "C3", "C4")):
                s = (R == r) & (beta == bb)
                lab = f"R {r:.2f} m, beta {math.degrees(bb):+.0f} deg"
                ax[0].plot(h[s], 1000 * delay[s], marker=mk, color=col, label=lab)
                ax[1].plot(h[s], (v / vp)[s], marker=mk, color=col)
        ax[0].axhline(0, color="k", lw=0.5)
        ax[1].axhline(1, color="k", lw=0.5)
        ax[0].set(xlabel="endpoint height h [m]", ylabel="release - planned peak [ms]", title="when the ball leaves")
        ax[1].set(xlabel="endpoint height h [m]", ylabel="|v_release| / |v_planned|", title="release speed")
        ax[0].legend(fontsize=6)
        fig.tight_layout()
        out = os.path.join(os.path.dirname(__file__), "..", "docs", "figures", "robot_cell_release.png")
        fig.savefig(out, dpi=110)
        print(f"wrote {os.path.normpath(out)}")


def section_spread(targets: int, repeats: int, n_jobs: int) -> None:
    R, beta, h = robot_test(12, targets)
    RR, bb, hh = (np.repeat(x, repeats) for x in (R, beta, h))
    t0 = time.perf_counter()
    b = simulate_cell_throws(RR, bb, hh, seed=1, camera=True, n_jobs=n_jobs, on_unreachable="nan")
    wall = time.perf_counter() - t0
    r = b.column("r_m").reshape(targets, repeats)
    a = np.degrees(b.column("alpha_rad")).reshape(targets, repeats)
    rt = b.column("r_true_m").reshape(targets, repeats)
    print(f"\n== repeated throws: {targets} targets x {repeats} throws, camera on ({wall:.1f} s wall) ==")
    print(f"{'R_m':>6} {'beta_deg':>9} {'h_m':>6} {'mean r [m]':>11} {'SD r [mm]':>10} {'SD r/r [%]':>11} "
          f"{'SD alpha [deg]':>15} {'cam-true [mm]':>14}")
    for i in range(targets):
        print(f"{R[i]:6.3f} {math.degrees(beta[i]):9.2f} {h[i]:6.3f} {np.nanmean(r[i]):11.4f} {1000 * np.nanstd(r[i], ddof=1):10.1f} "
              f"{100 * np.nanstd(r[i], ddof=1) / np.nanmean(r[i]):11.2f} {np.nanstd(a[i], ddof=1):15.3f} "
              f"{1000 * np.nanmax(np.abs(r[i] - rt[i])):14.1f}")
    print(f"median over targets: SD r {1000 * np.nanmedian(np.nanstd(r, axis=1, ddof=1)):.1f} mm "
          f"({100 * np.nanmedian(np.nanstd(r, axis=1, ddof=1) / np.nanmean(r, axis=1)):.2f} %), "
          f"SD alpha {np.nanmedian(np.nanstd(a, axis=1, ddof=1)):.3f} deg")


def _table1(robot_flight: str) -> dict:
    from dmpmanifold.tasks.throw.study.steps import unit_table1

    cfg = {"table1_robot_flight": robot_flight}
    return {src: unit_table1(cfg, src) for src in ("robot", "ballistic", "attenuated")}


def section_table1() -> None:
    import pandas as pd

    from dmpmanifold.study.statistics import format_anova, rm_anova

    print("\n== Table I: kernel maps from three data sources, tested on the robot (study's unit_table1) ==")
    for robot in ("cell", "mujoco"):
        t0 = time.perf_counter()
        res = _table1(robot)
        wall = time.perf_counter() - t0
        print(f"robot = {robot} ({wall:.0f} s)")
        print(f"  {'source':>11} {'n_train':>8} {'MSAE r [%] (SD)':>18} {'MAE alpha [deg] (SD)':>22}   paper")
        rows = []
        for src, rec in res.items():
            r_se, a_ae = np.asarray(rec["r_se"], float), np.asarray(rec["alpha_ae_deg"], float)
            p = PAPER_TABLE1[src]
            print(f"  {src:>11} {rec['n_train']:8d} {100 * np.nanmean(r_se):10.1f} ({np.nanstd(r_se):.2f}) "
                  f"{np.nanmean(a_ae):14.2f} ({np.nanstd(a_ae):.2f})   {p[0]} ({p[1]:.2f}) / {p[2]:.2f} ({p[3]:.2f})")
            rows += [{"source": src, "point": i, "r_se": x, "alpha_ae_deg": y} for i, (x, y) in enumerate(zip(r_se, a_ae))]
        t1 = pd.DataFrame(rows).dropna()
        for dv in ("r_se", "alpha_ae_deg"):
            try:
                print(f"  rm-ANOVA {dv}: " + "; ".join(format_anova(rm_anova(t1, dv=dv, within="source", subject="point"))))
            except Exception as exc:  # noqa: BLE001 - report, do not hide, a failed test
                print(f"  rm-ANOVA {dv}: failed ({type(exc).__name__}: {exc})")


def section_table1_repeats(n_rep: int, n_jobs: int) -> None:
    """Table I on the cell with repeated throws: every robot set and every re-throw drawn anew per repetition."""
    import pandas as pd

    from dmpmanifold.study.statistics import format_anova, rm_anova
    from dmpmanifold.tasks.throw.dataset import simulate_dataset
    from dmpmanifold.tasks.throw.executors import RobotCellExecutor
    from dmpmanifold.tasks.throw.simulate import simulate_throws
    from dmpmanifold.tasks.throw.study.config import StudyConfig
    from dmpmanifold.tasks.throw.study.steps import make_map
    from dmpmanifold.tasks.throw.throw import default_task

    cfg = StudyConfig()
    box = default_task().config.box
    sim_maps = {}
    for src in ("ballistic", "attenuated"):
        train, _ = simulate_dataset("factorial", src, q=cfg.table1_sim_q)
        sim_maps[src] = make_map(cfg, "kernel", src, n_kernels=cfg.table1_n_kernels).fit(train)
    R, beta, h = robot_test(cfg.table1_robot_test_seed)
    errs: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {k: [] for k in ("robot", "ballistic", "attenuated")}
    t0 = time.perf_counter()
    for rep in range(n_rep):
        # each repetition: its own robot training throws, test throws and re-throws (seeds differ)
        ex = {k: RobotCellExecutor(n_jobs=n_jobs, seed=1000 * rep + j, on_unreachable="nan")
              for j, k in enumerate(("train", "test", "rethrow"))}
        train, _ = simulate_dataset("robot", executor=ex["train"])
        maps = dict(sim_maps, robot=make_map(cfg, "kernel", "robot", n_kernels=cfg.table1_n_kernels).fit(train))
        test = simulate_throws(R, beta, h, executor=ex["test"])
        for src, model in maps.items():
            Rp, bp, hp, _ = model.predict_meta(test.r, test.alpha, h if "h_m" in model.inputs else None)
            ok = np.isfinite(Rp) & np.isfinite(test.r)
            res = simulate_throws(np.clip(np.where(ok, Rp, 0.6), *box["R_m"]),
                                  np.clip(np.where(ok, bp, 0.0), *np.radians(box["beta_deg"])),
                                  np.clip(np.where(ok, hp, 0.9), *box["h_m"]), executor=ex["rethrow"])
            r_se = np.where(ok, np.abs(res.r - test.r) / test.r, np.nan)
            a_ae = np.where(ok, np.abs(np.degrees(res.alpha - test.alpha)), np.nan)
            errs[src].append((r_se, a_ae))
    wall = time.perf_counter() - t0
    print(f"\n== Table I on the cell, {n_rep} repetitions (new robot set, test throws, re-throws each; camera on; "
          f"{wall:.0f} s) ==")
    print(f"  {'source':>11} {'MSAE r [%]':>11} {'SD over reps':>13} {'MAE alpha [deg]':>16} {'SD over reps':>13}   paper")
    rows = []
    for src, lst in errs.items():
        r_m = np.array([np.nanmean(x[0]) for x in lst])
        a_m = np.array([np.nanmean(x[1]) for x in lst])
        p = PAPER_TABLE1[src]
        print(f"  {src:>11} {100 * r_m.mean():11.1f} {100 * r_m.std(ddof=1) if n_rep > 1 else 0:13.2f} "
              f"{a_m.mean():16.2f} {a_m.std(ddof=1) if n_rep > 1 else 0:13.2f}   {p[0]} ({p[1]:.2f}) / {p[2]:.2f} ({p[3]:.2f})")
        r_pt = np.nanmean(np.stack([x[0] for x in lst]), axis=0)  # (12,) per test point, mean over repetitions
        a_pt = np.nanmean(np.stack([x[1] for x in lst]), axis=0)
        rows += [{"source": src, "point": i, "r_se": x, "alpha_ae_deg": y} for i, (x, y) in enumerate(zip(r_pt, a_pt))]
    t1 = pd.DataFrame(rows)
    t1 = t1[t1.groupby("point")["r_se"].transform(lambda c: c.notna().all())]
    for dv in ("r_se", "alpha_ae_deg"):
        print(f"  rm-ANOVA {dv} (per-point means over the repetitions): "
              + "; ".join(format_anova(rm_anova(t1, dv=dv, within="source", subject="point"))))


def _sim_map_errors(params, n_test: int, n_jobs: int) -> dict[str, tuple[float, float]]:
    """MSAE r [%] and MAE alpha [deg] of the ballistic/attenuated-trained maps on a cell with ``params``.

    As the study's Table I rows of the simulated sources: the map is fitted on the simulated
    factorial set, its plans for the cell's test landings are re-thrown on the cell (clipped to
    the box, as :func:`~dmpmanifold.tasks.throw.evaluation.pointwise_errors` does).
    """
    from dmpmanifold.tasks.throw.dataset import simulate_dataset
    from dmpmanifold.tasks.throw.executors import RobotCellExecutor
    from dmpmanifold.tasks.throw.simulate import simulate_throws
    from dmpmanifold.tasks.throw.study.config import StudyConfig
    from dmpmanifold.tasks.throw.study.steps import make_map
    from dmpmanifold.tasks.throw.throw import default_task

    cfg = StudyConfig()
    ex = RobotCellExecutor(n_jobs=n_jobs, params=params, camera=False, on_unreachable="nan")
    R, beta, h = robot_test(12, n_test)
    test = simulate_throws(R, beta, h, executor=ex)
    r_t, a_t = test.r, test.alpha  # (n,)
    box = default_task().config.box
    out = {}
    for src in ("ballistic", "attenuated"):
        train, _ = simulate_dataset("factorial", src, q=cfg.table1_sim_q)
        model = make_map(cfg, "kernel", src, n_kernels=cfg.table1_n_kernels).fit(train)
        Rp, bp, hp, _ = model.predict_meta(r_t, a_t, h if "h_m" in model.inputs else None)
        res = simulate_throws(np.clip(Rp, *box["R_m"]), np.clip(bp, *np.radians(box["beta_deg"])),
                              np.clip(hp, *box["h_m"]), executor=ex)
        out[src] = (100 * float(np.nanmean(np.abs(res.r - r_t) / r_t)), float(np.nanmean(np.abs(np.degrees(res.alpha - a_t)))))
    return out


def section_sensitivity(n_test: int, n_jobs: int) -> None:
    print(f"\n== sensitivity of Table I's sim-trained rows to each assumption ({n_test} test targets, camera off) ==")
    print(f"{'parameter':>24} {'value':>10} {'ballistic r% / alpha deg':>26} {'attenuated r% / alpha deg':>27}")
    t0 = time.perf_counter()
    base = _sim_map_errors(DEFAULT_PARAMETERS, n_test, n_jobs)
    print(f"{'(default)':>24} {'':>10} {base['ballistic'][0]:14.1f} / {base['ballistic'][1]:5.2f} "
          f"{base['attenuated'][0]:15.1f} / {base['attenuated'][1]:5.2f}   ({time.perf_counter() - t0:.0f} s)")
    for info in assumed_parameters():
        for end in (info.low, info.high):
            v0 = getattr(DEFAULT_PARAMETERS, info.name)
            value = tuple(end * x for x in v0) if isinstance(v0, tuple) else end
            try:
                params = DEFAULT_PARAMETERS.with_(**{info.name: value})
                if info.name == "interpolation_period_s":
                    params = params.with_(interpolation_period_s=round(end, 3))
                e = _sim_map_errors(params, n_test, n_jobs)
                label = f"x{end:g}" if isinstance(v0, tuple) else f"{end:g}"
                print(f"{info.name:>24} {label:>10} {e['ballistic'][0]:14.1f} / {e['ballistic'][1]:5.2f} "
                      f"{e['attenuated'][0]:15.1f} / {e['attenuated'][1]:5.2f}")
            except Exception as exc:  # noqa: BLE001 - a setting the cell refuses is reported
                print(f"{info.name:>24} {end:>10g} failed: {type(exc).__name__}: {exc}")


def section_cost(n: int) -> None:
    R, beta, h = robot_test(12, n)
    simulate_cell_throws(R[:1], beta[:1], h[:1], camera=False)  # compile, warm up
    simulate_engine_throws(R[:1], beta[:1], h[:1])
    rows = []
    for label, fn in (("ideal engine", lambda: simulate_engine_throws(R, beta, h)),
                      ("cell, camera off", lambda: simulate_cell_throws(R, beta, h, camera=False)),
                      ("cell, camera on", lambda: simulate_cell_throws(R, beta, h, camera=True))):
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            fn()
            times.append((time.perf_counter() - t0) / n)
        rows.append((label, min(times), max(times)))
    print(f"\n== cost per throw, {n} throws, 1 process, best / worst of 2 runs (machine shared: noisy) ==")
    for label, lo, hi in rows:
        print(f"{label:>18}: {lo:.3f} / {hi:.3f} s per throw, {lo / rows[0][1]:.1f}x the ideal engine")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller designs (q=3, 4 targets x 4 throws, 6 test targets)")
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("--figure", action="store_true", help="write docs/figures/robot_cell_release.png from the release section")
    ap.add_argument("--section", action="append",
                    choices=("release", "spread", "table1", "table1-repeats", "sensitivity", "cost"))
    ap.add_argument("--repeats", type=int, default=3, help="repetitions of the table1-repeats section (default 3)")
    args = ap.parse_args()
    sections = args.section or ["release", "spread", "table1", "sensitivity", "cost"]
    if "release" in sections:
        section_release(3 if args.quick else 4, args.n_jobs, args.figure)
    if "spread" in sections:
        section_spread(4 if args.quick else 6, 4 if args.quick else 8, args.n_jobs)
    if "table1" in sections:
        section_table1()
    if "table1-repeats" in sections:
        section_table1_repeats(args.repeats, args.n_jobs)
    if "sensitivity" in sections:
        section_sensitivity(6 if args.quick else 12, args.n_jobs)
    if "cost" in sections:
        section_cost(4 if args.quick else 8)


if __name__ == "__main__":
    main()
