"""The strike task's ranges and map errors, beside the throw's (docs/strike_task.md, "Measured").

Training sets: factorial designs of the meta box (tau_s, psi_deg) -- 25 x 5 = 125 strikes (the
throw's 125-tuple size; tau, the strongly nonlinear axis, gets the levels) and 11 x 11 = 121
(square); test set: 125 strikes drawn uniformly in the box (seed 1). Map:
``TaskMap(StrikeTask(), "kernel")`` (the core's default kernel map: input groups, sigmas and
warps by 5-fold cross-validation on the training rows).

Errors, per parameter as the paper's Eq. 7-8 (mean relative error for d, MAE for phi):

* **meta**: predicted (tau, psi) against the test rows';
* **task, forward**: the predicted meta parameters through the task's forward model
  (``evaluate_task_map``);
* **task, closed loop**: each test target through ``TaskAdapter.plan`` (refused targets
  outside the training hull are counted), the planned motion re-simulated independently of
  the task's code: the tool velocity where the motion's samples (2 ms) cross the contact
  circle, then ``physics.strike_outcome``; and again with ``refine=4``.

Throw, for comparison, measured in the same run as ``benchmarks/bench_maps.py`` measures its
default map: ballistic, 125 factorial throws to fit, 125 uniform throws (seed 1) re-thrown.

Run: ``python benchmarks/bench_strike.py [--json]`` (~8 s on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np

from dmpmanifold.core import TaskAdapter, TaskMap, evaluate_task_map
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.evaluation import pointwise_errors, summarize
from dmpmanifold.tasks.throw.selection import analysis_groups, fit_default_map
from dmpmanifold.errors import OutOfManifoldError
from dmpmanifold.tasks.strike import StrikeTask, simulate_strike_dataset, strike_outcome
from dmpmanifold.tasks.strike.ranges import strike_ranges



def throw_side() -> dict[str, float]:
    """The throw's default map (as ``bench_maps.py`` fits it), re-thrown on 125 uniform targets."""
    train, _ = simulate_dataset("factorial", "ballistic", q=5)
    test, _ = simulate_dataset("uniform", "ballistic", n=125, seed=1)
    model, _ = fit_default_map(train, flight="ballistic", groups=analysis_groups(train))
    s = summarize(pointwise_errors(model, test, "ballistic"))
    return {"r_mean_relative_error": s["r_msae"], "alpha_mae_deg": s["alpha_mae_deg"]}


def resimulate(task: StrikeTask, motion) -> tuple[float, float]:
    """(d_m, phi_deg) of a planned motion: its sampled contact velocity through the physics."""
    p0 = task.puck_m
    gap = np.hypot(motion.position[:, 0] - p0[0], motion.position[:, 1] - p0[1]) - task.contact_distance_m
    i = int(np.flatnonzero(gap <= 0)[0])
    w = gap[i - 1] / (gap[i - 1] - gap[i])
    v = motion.velocity[i - 1] + w * (motion.velocity[i] - motion.velocity[i - 1])
    rest = strike_outcome(p0[None, :], v[None, :], task.params).rest_point_m[0]
    return float(np.hypot(*rest)), math.degrees(math.atan2(rest[1], rest[0]))


def closed_loop(task: StrikeTask, model: TaskMap, test, refine: int) -> dict[str, Any]:
    adapter = TaskAdapter(model)
    d_err, phi_err, refused, t_plan = [], [], 0, []
    for d_m, phi_deg in test[["d_m", "phi_deg"]].to_numpy():
        try:
            t0 = time.perf_counter()
            plan = adapter.plan(d_m=float(d_m), phi_deg=float(phi_deg), refine=refine)
            t_plan.append(time.perf_counter() - t0)
        except OutOfManifoldError:
            refused += 1
            continue
        d, phi = resimulate(task, plan.motion)
        d_err.append(abs(d - d_m) / d_m)
        phi_err.append(abs(phi - phi_deg))
    # the same target again: its tau's roll-out operator is cached (dmp.operator keeps the 16 latest),
    # so this is a plan without building one
    d0, phi0 = (float(v) for v in test[["d_m", "phi_deg"]].to_numpy()[0])
    adapter.plan(d_m=d0, phi_deg=phi0, refine=refine)
    again = []
    for _ in range(20):
        t0 = time.perf_counter()
        adapter.plan(d_m=d0, phi_deg=phi0, refine=refine)
        again.append(time.perf_counter() - t0)
    return {"refine": refine, "planned": len(d_err), "refused": refused, "plan_again_ms_median": 1e3 * float(np.median(again)),
            "d_mean_relative_error": float(np.mean(d_err)), "d_max_relative_error": float(np.max(d_err)),
            "phi_mae_deg": float(np.mean(phi_err)), "phi_max_deg": float(np.max(phi_err)),
            "plan_ms_median": 1e3 * float(np.median(t_plan))}


def run() -> dict[str, Any]:
    task = StrikeTask()
    test = simulate_strike_dataset("uniform", n=125, seed=1, task=task)
    out: dict[str, Any] = {"meta_box": task.meta_space.to_record(), "task_box": task.task_space.to_record(),
                           "ranges": strike_ranges(task, q=41), "throw": throw_side(), "maps": {}}
    for label, q in (("factorial 25x5 = 125", (25, 5)), ("factorial 11x11 = 121", 11)):
        train = simulate_strike_dataset("factorial", q=q, task=task)
        t0 = time.perf_counter()
        model = TaskMap(task, "kernel").fit(train)
        fit_s = time.perf_counter() - t0
        rep = evaluate_task_map(model, test)
        out["maps"][label] = {
            "n_train": len(train), "fit_s": fit_s,
            "meta": {"tau_mean_relative_error": rep["meta_errors"]["tau_s"]["mean_relative_error"],
                     "psi_mae_deg": rep["meta_errors"]["psi_deg"]["mae"]},
            "forward": {"d_mean_relative_error": rep["task_errors"]["d_m"]["mean_relative_error"],
                        "phi_mae_deg": rep["task_errors"]["phi_deg"]["mae"]},
            "closed_loop": [closed_loop(task, model, test, 0), closed_loop(task, model, test, 4)],
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON record")
    args = ap.parse_args()
    t0 = time.perf_counter()
    res = run()
    if args.json:
        print(json.dumps(res, indent=1))
        return
    r = res["ranges"]
    print("meta box: " + ", ".join(f"{n} [{lo:g}, {hi:g}]" for n, lo, hi in res["meta_box"])
          + "; task box (computed, +-0.5 %): " + ", ".join(f"{n} [{lo:.4f}, {hi:.4f}]" for n, lo, hi in res["task_box"]))
    print(f"ranges, 41 x 41 grid: d {r['d_m'][0]:.4f}-{r['d_m'][1]:.4f} m, phi {r['phi_deg'][0]:+.3f}..{r['phi_deg'][1]:+.3f} deg, "
          f"tool {r['tool_speed_mps'][0]:.3f}-{r['tool_speed_mps'][1]:.3f} m/s, puck {r['puck_speed_mps'][0]:.3f}-"
          f"{r['puck_speed_mps'][1]:.3f} m/s, slide {r['slide_m'][0]:.3f}-{r['slide_m'][1]:.3f} m")
    th = res["throw"]
    print(f"test: 125 uniform strikes (seed 1); throw (ballistic default map, 125 uniform throws, same run): "
          f"r {100 * th['r_mean_relative_error']:.3f} %, alpha {th['alpha_mae_deg']:.3f} deg")
    print("| training set | fit [s] | tau MSAE | psi MAE | d MSAE (forward) | phi MAE (forward) | closed loop: refused, d MSAE, phi MAE | refine 4: d MSAE (max), phi MAE | plan [ms]: refine 0 / 4 | the same target again [ms] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, m in res["maps"].items():
        c0, c4 = m["closed_loop"]
        print(f"| {label} | {m['fit_s']:.2f} | {100 * m['meta']['tau_mean_relative_error']:.3f} % | {m['meta']['psi_mae_deg']:.3f}° | "
              f"{100 * m['forward']['d_mean_relative_error']:.3f} % | {m['forward']['phi_mae_deg']:.3f}° | "
              f"{c0['refused']}, {100 * c0['d_mean_relative_error']:.3f} %, {c0['phi_mae_deg']:.3f}° | "
              f"{100 * c4['d_mean_relative_error']:.4f} % ({100 * c4['d_max_relative_error']:.4f} %), {c4['phi_mae_deg']:.4f}° | "
              f"{c0['plan_ms_median']:.1f} / {c4['plan_ms_median']:.1f} | "
              f"{c0['plan_again_ms_median']:.1f} / {c4['plan_again_ms_median']:.1f} |")
    print(f"({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
