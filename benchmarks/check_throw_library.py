"""The throw's library of typical throws, measured: coverage, the arm, the plan() cost, closed-loop errors.

Prints (docs/throw_library.md quotes it):

1. per member (:data:`dmpmanifold.tasks.throw.members.MEMBERS`): its world meta box, its
   ballistic landing region over the box (r range, alpha range, on the member's factorial
   data) and the HP6 check over the box (the single throw's ``arm_box_check`` on a q^3
   factorial of the member's own turned motions: reach, limits, speeds at every sample);
2. the union's coverage of the paper's region: the fraction of a dense (r, alpha) grid over
   r 0.5-1.8 m x alpha +-72 deg that some member's support (range and hull) holds, and the
   fraction ``plan()`` accepts (a member's plan within the outcome tolerance,
   ``LibraryAdapter.supports``) with refine 1 and unrefined;
3. the plan() cost of ``LibraryAdapter`` vs the single member's ``TaskAdapter`` (same target,
   same run, median of repeated calls);
4. closed-loop errors: each target planned (refine 0 and 1, both choice rules), the chosen
   meta parameters re-thrown through the member's forward model, the landing compared with the
   target -- at alpha +-60 deg r 1.2 m, the paper's four corners and interior targets; beside
   them, today's single throw map on its own interior targets (the tolerance to meet). The
   errors are the maps' (``allow_miss=True``: a plan missing the outcome tolerance is scored);
   each row also says what ``plan()`` does with the target (the member, or refused);
5. the outcome tolerance over a sample of supported targets (uniform over the library's
   support box, kept where some member's support holds them, seed 0): how many plans of the
   first candidate miss 2 % / 1 deg, and of those how many another member plans within it and
   how many are refused (refine 0 and 1, margin rule);
6. the figure docs/figures/throw_library_coverage.png (top view of the mat: each member's
   landing region, the paper's region outlined).

Run: ``python benchmarks/check_throw_library.py [--q 7] [--arm-q 6] [--json]`` (~1-2 min on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from scipy.spatial import ConvexHull

from dmpmanifold.core.adapter import TaskAdapter
from dmpmanifold.core.library import LibraryAdapter
from dmpmanifold.core.task_map import TaskMap
from dmpmanifold.errors import RefusedTargetError
from dmpmanifold.persistence import atomic_write_bytes
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.tasks.throw.members import member_arm_check, simulate_member_dataset, throw_library
from dmpmanifold.tasks.throw.task import ThrowTask, simulate_throw_task_dataset

PAPER_R_M, PAPER_ALPHA_DEG = (0.5, 1.8), (-72.0, 72.0)
REQUIRED = [(1.2, 60.0), (1.2, -60.0), (0.5, 72.0), (0.5, -72.0), (1.8, 72.0), (1.8, -72.0)]
INTERIOR = [(1.0, 0.0), (0.8, 30.0), (1.5, -40.0), (0.6, 10.0), (1.4, 45.0), (0.7, -55.0), (1.65, 20.0), (0.9, -15.0)]
SINGLE_INTERIOR = [(1.0, 0.0), (0.8, 10.0), (1.2, -15.0), (1.4, 5.0), (0.9, -20.0), (1.1, 20.0)]
FIGURE = Path(__file__).resolve().parent.parent / "docs" / "figures" / "throw_library_coverage.png"


def coverage(adapter: LibraryAdapter, n_r: int = 53, n_alpha: int = 97) -> dict:
    """Fraction of an (r, alpha) grid over the paper's region that some member supports, and
    the fraction some member plans within the outcome tolerance (refine 0 and 1)."""
    rr, aa = np.meshgrid(np.linspace(*PAPER_R_M, n_r), np.linspace(*PAPER_ALPHA_DEG, n_alpha), indexing="ij")
    ok = np.array([bool(adapter._ranked(np.array([r, a]))) for r, a in zip(rr.ravel(), aa.ravel())])
    miss = [(float(r), float(a)) for r, a, o in zip(rr.ravel(), aa.ravel(), ok) if not o]
    X = np.column_stack([rr.ravel(), aa.ravel()])
    planned = {f"refine{k}": float(adapter.supports(X, refine=k).mean()) for k in (0, 1)}
    return {"grid": [n_r, n_alpha], "fraction": float(ok.mean()), "missed": miss[:10], "n_missed": len(miss),
            "fraction_planned": planned}


def closed_loop(adapter: LibraryAdapter, r: float, alpha: float, refine: int) -> dict:
    """Plan, re-throw the plan's meta through the chosen member's forward model, compare.

    The error is the first candidate's (``allow_miss=True``: the map's accuracy, missed
    tolerance or not); ``planned_by`` is what ``plan()`` does with the target: the member whose
    plan meets the outcome tolerance, or None (refused).
    """
    p = adapter.plan(r_m=r, alpha_deg=alpha, refine=refine, allow_miss=True)
    task = adapter.library[p.member].task
    y = task.forward(p.plan.meta_si)  # (2,) SI: r_m, alpha_rad
    return {"r_m": r, "alpha_deg": alpha, "member": p.member, "score": p.why["score"],
            "err_r_pct": float(100 * (y[0] - r) / r), "err_alpha_deg": float(np.rad2deg(y[1]) - alpha),
            "n_candidates": len(p.why["candidates"]), "flagged": p.plan.flagged,
            "planned_by": p.member if not p.plan.flagged else _checked_member(adapter, r, alpha, refine)}


def _checked_member(adapter: LibraryAdapter, r: float, alpha: float, refine: int) -> str | None:
    """The member ``plan()`` plans the target with, or None when it is refused."""
    try:
        return adapter.plan(r_m=r, alpha_deg=alpha, refine=refine).member
    except RefusedTargetError:
        return None


def tolerance_audit(adapter: LibraryAdapter, n: int = 300, refine: int = 1, seed: int = 0) -> dict:
    """Of ``n`` supported targets (uniform over the library's support box, kept where a member's
    support holds them), how many first-candidate plans miss the outcome tolerance, how many of
    those another member plans within it, how many are refused; the worst misses."""
    rng = np.random.default_rng(seed)
    (r0, r1), (a0, a1) = adapter.library.support_box().values()
    missed, moved, refused, worst_r, worst_a = 0, 0, 0, 0.0, 0.0
    refused_targets = []
    n_done = 0
    while n_done < n:
        r, a = float(rng.uniform(r0, r1)), float(rng.uniform(a0, a1))
        if not adapter.candidates(r_m=r, alpha_deg=a):
            continue
        n_done += 1
        p = adapter.plan(r_m=r, alpha_deg=a, refine=refine, allow_miss=True)
        y = adapter.library[p.member].task.forward(p.plan.meta_si)
        worst_r = max(worst_r, float(100 * abs(y[0] - r) / r))
        worst_a = max(worst_a, float(abs(np.rad2deg(y[1]) - a)))
        if p.plan.flagged:
            missed += 1
            if _checked_member(adapter, r, a, refine) is None:
                refused += 1
                refused_targets.append((r, a))
            else:
                moved += 1
    return {"n": n, "refine": refine, "seed": seed, "missed": missed, "moved": moved, "refused": refused,
            "worst_first_candidate_err_r_pct": worst_r, "worst_first_candidate_err_alpha_deg": worst_a,
            "refused_targets": refused_targets}


WIDE_LOB_DEG = 90.0  # |alpha| beyond it: a lob landing behind the base's side
DATA_EDGE_R_M = (0.6, 1.8)  # r outside it: the near or the far edge of the members' data
MORE_REFINE_STEPS = (3, 10)


def refused_breakdown(adapter: LibraryAdapter, refused_targets: list, refines=MORE_REFINE_STEPS) -> dict:
    """The refused targets of a tolerance audit: how many are wide lobs (``|alpha| > WIDE_LOB_DEG``),
    how many of the rest lie at the data's edges (r outside ``DATA_EDGE_R_M``), and how many
    ``plan()`` plans with more refine steps."""
    lobs = [t for t in refused_targets if abs(t[1]) > WIDE_LOB_DEG]
    rest = [t for t in refused_targets if abs(t[1]) <= WIDE_LOB_DEG]
    edges = [t for t in rest if not DATA_EDGE_R_M[0] <= t[0] <= DATA_EDGE_R_M[1]]
    planned = {k: sum(_checked_member(adapter, r, a, k) is not None for r, a in refused_targets) for k in refines}
    return {"n_refused": len(refused_targets), "wide_lobs": len(lobs), "edges": len(edges),
            "other": len(rest) - len(edges), "planned_with_refine": planned}


def throw_adapter_cost() -> float:
    """Today's single-primitive plan(): the throw's own Adapter and kernel map (125 throws, as in
    bench_adapter.py), at r 1.0 m, alpha 10 deg, h 0.9 m; median [us]. It maps (r, alpha, h) -> (R, beta) and
    uses the S W identity; the library plans through the generic TaskAdapter (refit + roll-out)."""
    train, meta = simulate_dataset("factorial", "ballistic", q=5)
    adapter = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    # the single throw reaches alpha <= 26 deg only: plan one of its own interior targets
    r, a = 1.0, np.deg2rad(10.0)
    adapter.plan(r, a, 0.9)
    ts = []
    for _ in range(200):
        t0 = time.perf_counter()
        adapter.plan(r, a, 0.9)
        ts.append(time.perf_counter() - t0)
    return float(1e6 * np.median(ts))


def plan_cost(adapter, target: dict, n: int = 30) -> float:
    """Median wall time of ``adapter.plan(**target)`` [us]."""
    adapter.plan(**target)  # warm the roll-out operator cache
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        adapter.plan(**target)
        ts.append(time.perf_counter() - t0)
    return float(1e6 * np.median(ts))


def figure(library, path: Path) -> None:
    """Top view of the mat: each member's landing points' hull (x, y), the paper's region outlined."""
    fig = Figure(figsize=(8.6, 6.2), dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive"]
    for k, name in enumerate(library):
        X = library[name].train_inputs_  # (n, 2) r_m, alpha_deg
        xy = np.column_stack([X[:, 0] * np.cos(np.deg2rad(X[:, 1])), X[:, 0] * np.sin(np.deg2rad(X[:, 1]))])
        # the support is the hull in (r, alpha): draw its boundary mapped to the mat
        h = ConvexHull(X)
        ring = np.vstack([X[h.vertices], X[h.vertices[:1]]])
        dense = np.vstack([np.linspace(ring[i], ring[i + 1], 20) for i in range(len(ring) - 1)])
        poly = np.column_stack([dense[:, 0] * np.cos(np.deg2rad(dense[:, 1])), dense[:, 0] * np.sin(np.deg2rad(dense[:, 1]))])
        c = colors[k % len(colors)]
        ax.add_patch(Polygon(poly, closed=True, facecolor=c, alpha=0.18, edgecolor=c, linewidth=1.2, label=name))
        ax.plot(xy[:, 0], xy[:, 1], ".", color=c, markersize=1.5)
    a = np.deg2rad(np.linspace(*PAPER_ALPHA_DEG, 200))
    r0, r1 = PAPER_R_M
    outline = np.vstack([np.column_stack([r1 * np.cos(a), r1 * np.sin(a)]),
                         np.column_stack([r0 * np.cos(a[::-1]), r0 * np.sin(a[::-1])])])
    ax.plot(*np.vstack([outline, outline[:1]]).T, "k--", linewidth=1.4, label="paper (ballistic): r 0.5-1.8 m, α ±72°")
    ax.plot([0], [0], "k+", markersize=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (mat, top view; base axis at the origin)")
    ax.set_ylabel("y [m]")
    ax.set_title("Ballistic landing regions of the throw's library members")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7)  # beside the mat, not over it
    ax.grid(True, linewidth=0.3)
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buf.getvalue())


def _plan_costs(margin: LibraryAdapter, error: LibraryAdapter, target: dict) -> dict:
    """plan() cost at ``target``: the library (both rules; refine 0 and 1) against the member it
    picks planned directly, and today's throw Adapter; medians [us]."""
    chosen = margin.plan(**target).member
    return {"target": target, "member": chosen,
            "single_member_TaskAdapter": plan_cost(margin.adapters[chosen], target),
            # unrefined, like the member's own TaskAdapter.plan above (the library's default
            # takes one refine step, timed on the next line)
            "LibraryAdapter_margin": plan_cost(margin, {**target, "refine": 0}),
            "LibraryAdapter_margin_refine1": plan_cost(margin, {**target, "refine": 1}),
            "throw_Adapter": throw_adapter_cost(),
            "LibraryAdapter_error": plan_cost(error, {**target, "refine": 0}),
            "choice_only_margin": float(1e6 * np.median([_time(lambda: margin.candidates(**target))
                                                         for _ in range(200)])),
            "n_members": len(margin.library)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--q", type=int, default=7, help="factorial levels per meta axis of each member's data (default 7)")
    ap.add_argument("--arm-q", type=int, default=6, help="grid values per axis of the arm check (default 6, as today)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-figure", action="store_true")
    ap.add_argument("--refused", action="store_true",
                    help="print only the outcome-tolerance audit and its refused targets' breakdown (no timing, no figure)")
    args = ap.parse_args()
    out: dict = {"q": args.q, "arm_q": args.arm_q}
    if args.refused:
        margin = LibraryAdapter(throw_library("ballistic", q=args.q), rule="margin")
        audit = tolerance_audit(margin, refine=1)
        out["tolerance_audit"] = [audit]
        out["refused_breakdown"] = refused_breakdown(margin, audit["refused_targets"])
        if args.json:
            print(json.dumps(out, indent=1, default=float))
            return
        _print_audit(out)
        return

    t0 = time.perf_counter()
    lib = throw_library("ballistic", q=args.q)
    out["fit_s"] = time.perf_counter() - t0
    rows = []
    for name in lib:
        task = lib[name].task
        data = simulate_member_dataset(task, "factorial", q=11)
        t1 = time.perf_counter()
        arm = member_arm_check(task, q=args.arm_q)
        rows.append({"member": name, "variant": task.spec.variant, "aim_deg": task.aim_deg, "box": task.world_box,
                     "r_m": [float(data.r_m.min()), float(data.r_m.max())],
                     "alpha_deg": [float(data.alpha_deg.min()), float(data.alpha_deg.max())],
                     "r_minus_R_min_m": float((data.r_m - data.R_m).min()),
                     "arm_ok": f"{arm['n_ok']}/{arm['n']}", "arm_all_ok": arm["all_ok"],
                     "fastest": arm["fastest"], "min_limit_margin_deg": min(arm["min_limit_margin_deg"].values()),
                     "arm_s": time.perf_counter() - t1})
    out["members"] = rows

    margin, error = LibraryAdapter(lib, rule="margin"), LibraryAdapter(lib, rule="error")
    out["coverage"] = coverage(margin)

    # plan() cost: the library vs the member it picks, planned directly
    target = {"r_m": 1.2, "alpha_deg": 20.0}
    try:
        out["plan_us"] = _plan_costs(margin, error, target)
    except RefusedTargetError as exc:  # a coarse --q whose maps miss it unrefined: no cost to time there
        out["plan_us"] = {"target": target, "refused": str(exc)}

    loops = {}
    for rule, ad in (("margin", margin), ("error", error)):
        for refine in (0, 1):
            loops[f"{rule}_refine{refine}"] = {
                "required": [closed_loop(ad, r, a, refine) for r, a in REQUIRED],
                "interior": [closed_loop(ad, r, a, refine) for r, a in INTERIOR]}
    out["closed_loop"] = loops
    out["tolerance_audit"] = [tolerance_audit(margin, refine=k) for k in (0, 1)]
    out["refused_breakdown"] = refused_breakdown(margin, out["tolerance_audit"][1]["refused_targets"])
    single_task = ThrowTask()
    single = TaskAdapter(TaskMap(single_task).fit(simulate_throw_task_dataset(q=args.q, task=single_task)))
    srows = []
    for r, a in SINGLE_INTERIOR:
        y = single_task.forward(single.plan(r_m=r, alpha_deg=a, allow_miss=True).meta_si)
        srows.append({"r_m": r, "alpha_deg": a, "err_r_pct": float(100 * (y[0] - r) / r),
                      "err_alpha_deg": float(np.rad2deg(y[1]) - a)})
    out["single_today_interior"] = srows
    if not args.no_figure:
        figure(lib, FIGURE)
        out["figure"] = str(FIGURE)
    if args.json:
        print(json.dumps(out, indent=1, default=float))
        return
    _print(out)


def _checked_words(row: dict) -> str:
    """What plan() does with a closed-loop target whose first candidate missed the tolerance."""
    if not row["flagged"]:
        return ""
    return " [plan(): refused]" if row["planned_by"] is None else f" [plan(): {row['planned_by']}]"


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _print_audit(out: dict) -> None:
    for t in out["tolerance_audit"]:
        print(f"outcome tolerance (2 %, 1 deg), {t['n']} supported targets, refine {t['refine']}: the first candidate "
              f"misses for {t['missed']} (worst {t['worst_first_candidate_err_r_pct']:.2f} % / "
              f"{t['worst_first_candidate_err_alpha_deg']:.2f} deg); {t['moved']} planned by another member, "
              f"{t['refused']} refused")
    b = out["refused_breakdown"]
    print(f"  the {b['n_refused']} refused with refine 1: {b['wide_lobs']} wide lobs (|alpha| > {WIDE_LOB_DEG:g} deg), "
          f"{b['edges']} at the data's edges (r < {DATA_EDGE_R_M[0]:g} m or r > {DATA_EDGE_R_M[1]:g} m), {b['other']} other; "
          "planned with more refine steps: "
          + ", ".join(f"{n} of {b['n_refused']} with refine {k}" for k, n in b["planned_with_refine"].items()))


def _print(out: dict) -> None:
    print(f"library: {len(out['members'])} members, factorial q = {out['q']} ({out['q'] ** 3} throws each), "
          f"simulated and fitted in {out['fit_s']:.1f} s")
    print(f"{'member':10s} {'aim':>6s} {'beta box [deg]':>16s} {'r [m]':>13s} {'alpha [deg]':>15s} {'r-R min':>8s} "
          f"{'HP6 ' + str(out['arm_q']) + '^3':>9s} {'fastest joint':>24s} {'limit margin':>12s}")
    for m in out["members"]:
        b = m["box"]["beta_deg"]
        f = m["fastest"]
        print(f"{m['member']:10s} {m['aim_deg']:+6.1f} {b[0]:+7.1f}..{b[1]:+6.1f} {m['r_m'][0]:6.3f}-{m['r_m'][1]:5.3f} "
              f"{m['alpha_deg'][0]:+7.1f}..{m['alpha_deg'][1]:+6.1f} {m['r_minus_R_min_m']:+8.3f} {m['arm_ok']:>9s} "
              f"{f['joint'] + ' ' + format(100 * f['speed_ratio'], '.1f') + ' %':>24s} {m['min_limit_margin_deg']:9.1f} deg")
    c = out["coverage"]
    print(f"coverage of the paper's region (r 0.5-1.8 m x alpha +-72 deg, {c['grid'][0]}x{c['grid'][1]} grid): "
          f"{100 * c['fraction']:.2f} % supported" + (f"; missed {c['n_missed']}, e.g. {c['missed'][:5]}" if c["n_missed"] else "")
          + f"; planned within the outcome tolerance: {100 * c['fraction_planned']['refine1']:.2f} % with refine 1, "
          f"{100 * c['fraction_planned']['refine0']:.2f} % unrefined")
    p = out["plan_us"]
    if "refused" in p:
        print(f"plan() cost at r {p['target']['r_m']} m, alpha {p['target']['alpha_deg']} deg: not timed, refused at "
              f"this --q ({p['refused']})")
    else:
        print(f"plan() cost at r {p['target']['r_m']} m, alpha {p['target']['alpha_deg']} deg (member {p['member']}), median: "
              f"TaskAdapter {p['single_member_TaskAdapter']:.0f} us, LibraryAdapter(margin) unrefined {p['LibraryAdapter_margin']:.0f} us "
              f"({p['LibraryAdapter_margin_refine1']:.0f} us with refine 1, the library's default), "
              f"LibraryAdapter(error) unrefined {p['LibraryAdapter_error']:.0f} us; the choice alone {p['choice_only_margin']:.0f} us "
              f"over {p['n_members']} members; today's throw Adapter.plan {p['throw_Adapter']:.0f} us "
              f"(ratio library/throw {p['LibraryAdapter_margin'] / p['throw_Adapter']:.1f}x)")
    for key, rec in out["closed_loop"].items():
        print(f"closed loop ({key}): target -> member, landing error r [%], alpha [deg]")
        for group in ("required", "interior"):
            rows = rec[group]
            print(f"  {group}: " + "; ".join(f"({x['r_m']}, {x['alpha_deg']:+.0f}) {x['member']} {x['err_r_pct']:+.2f} % "
                                             f"{x['err_alpha_deg']:+.2f}" + _checked_words(x) for x in rows))
            print(f"    max |err r| {max(abs(x['err_r_pct']) for x in rows):.2f} %, max |err alpha| "
                  f"{max(abs(x['err_alpha_deg']) for x in rows):.2f} deg")
    _print_audit(out)
    s = out["single_today_interior"]
    print("today's single throw map (same q), interior targets: " + "; ".join(
        f"({x['r_m']}, {x['alpha_deg']:+.0f}) {x['err_r_pct']:+.2f} % {x['err_alpha_deg']:+.2f}" for x in s))
    print(f"    max |err r| {max(abs(x['err_r_pct']) for x in s):.2f} %, max |err alpha| "
          f"{max(abs(x['err_alpha_deg']) for x in s):.2f} deg")
    if "figure" in out:
        print(f"figure: {out['figure']}")


if __name__ == "__main__":
    main()
