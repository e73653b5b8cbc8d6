"""The strike task's meta box, measured: can the HP6 follow every strike, and where do pucks stop?

Prints, re-made from the code (``dmpmanifold.tasks.strike.ranges``):

0. the typical strike: contact instant and tool speed of its DMP roll-out;
1. the feasibility check (:meth:`StrikeTask.feasible`: HP6 analytic IK at every sample with the
   flange facing straight down, joint limits and speeds; the striker reaches the puck; no
   second contact) on a q x q grid of the meta box (default 11 x 11 = 121 strikes, corners and
   edges included): how many pass, the smallest distance of each joint to its limits, the
   highest joint speed as a fraction of its limit and where, the wrist and elbow distance from
   their singularities, and the smallest puck-striker gap at the end of a motion;
2. where tau stops being feasible along psi = 0 and psi = 30 deg (bisection): the fastest
   strike the HP6 can follow and the slowest one without a second contact -- why the box is
   tau in [0.5, 1.1] s;
3. the outcome ranges over a 41 x 41 grid (puck speed, slide, rest point d and phi, table margin);
4. the plan's proposed box (tau 0.5-1.5 s, psi +-30 deg; docs/strike_task.md, "Proposed ranges"),
   forward model only, on a 41 x 41 grid: its outcome ranges with the default constants, and
   the longest slide and the strikes that leave the table at the corners of the plausible
   (mu_k, e) ranges (the "Constants" section's sensitivity).

Run: ``python benchmarks/check_strike_box.py [--q 11] [--json]`` (~2 s on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from dmpmanifold.tasks.strike import StrikeTask, strike_outcome
from dmpmanifold.tasks.strike.physics import StrikeParams, task_parameters
from dmpmanifold.tasks.strike.ranges import strike_box_check, strike_ranges, tau_limits

#: the plan's proposed meta box, before the feasibility check narrowed tau to 1.1 s
PROPOSED_TAU_S, PROPOSED_PSI_DEG = (0.5, 1.5), (-30.0, 30.0)
#: (mu_k, e) of the sensitivity: the defaults, then the corners of the plausible ranges
CONSTANT_CASES = ((0.25, 0.5), (0.4, 0.3), (0.1, 0.6))


def proposed_box(task: StrikeTask, q: int = 41) -> list[dict]:
    """The forward model on a ``q x q`` grid of the proposed box, one record per (mu_k, e).

    ``StrikeTask`` refuses a box whose pucks leave the table, so the strikes go through
    :func:`strike_outcome` directly, with the task's contact velocity (its DMP's, scaled by tau).
    """
    tau, psi = np.meshgrid(np.linspace(*PROPOSED_TAU_S, q), np.deg2rad(np.linspace(*PROPOSED_PSI_DEG, q)), indexing="ij")
    v = task.contact_velocity(np.column_stack([tau.ravel(), psi.ravel()]))  # (n, 3)
    span = lambda a: [float(np.nanmin(a)), float(np.nanmax(a))]  # noqa: E731
    out = []
    for mu_k, e in CONSTANT_CASES:
        params = StrikeParams(mu_k=mu_k, restitution=e)
        res = strike_outcome(task.puck_m[None, :], v, params)
        d, phi = task_parameters(res.rest_point_m)
        rest = res.rest_point_m
        (x0, x1), (y0, y1) = params.table_x_m, params.table_y_m
        edge = np.minimum.reduce([rest[:, 0] - x0, x1 - rest[:, 0], rest[:, 1] - y0, y1 - rest[:, 1]])
        out.append({"mu_k": mu_k, "restitution": e, "n": int(len(v)), "n_off_table": int((~res.on_table).sum()),
                    "tool_speed_mps": span(np.hypot(v[:, 0], v[:, 1])), "puck_speed_mps": span(res.puck_speed_mps),
                    "slide_m": span(res.slide_distance_m), "slide_time_s": span(res.slide_time_s),
                    "d_m": span(d), "phi_deg": span(np.rad2deg(phi)), "rest_x_m": span(rest[:, 0]),
                    "rest_y_m": span(rest[:, 1]), "table_margin_m": float(np.nanmin(edge))})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--q", type=int, default=11, help="grid values per meta axis of the feasibility check (default 11)")
    ap.add_argument("--json", action="store_true", help="print one JSON record instead of text")
    args = ap.parse_args()
    task = StrikeTask()
    t0 = time.perf_counter()
    box = strike_box_check(task, q=args.q)
    t_box = time.perf_counter() - t0
    limits = [tau_limits(task, psi) for psi in (0.0, float(task.meta_space.high[1]))]
    ranges = strike_ranges(task, q=41)
    proposed = proposed_box(task, q=41)
    typ = {"contact_time_s": task.contact_time_typ_s, "contact_speed_mps": float(np.linalg.norm(task.contact_velocity_typ_mps)),
           "tau_typ_s": task.tau_typ_s}
    if args.json:
        print(json.dumps({"meta_box": task.meta_space.to_record(), "task_box": task.task_space.to_record(),
                          "typical": typ, "box_check": box, "tau_limits": limits, "ranges": ranges,
                          "proposed_box": {"tau_s": PROPOSED_TAU_S, "psi_deg": PROPOSED_PSI_DEG, "cases": proposed}},
                         indent=1))
        return
    ms, ts = task.meta_space, task.task_space
    print("meta box: " + ", ".join(f"{p.name} [{p.low:g}, {p.high:g}]" for p in ms)
          + "; task box (computed): " + ", ".join(f"{p.name} [{p.low:.4f}, {p.high:.4f}]" for p in ts))
    print(f"typical strike (tau {typ['tau_typ_s']:g} s): contact at t = {typ['contact_time_s']:.4f} s, "
          f"tool speed {typ['contact_speed_mps']:.5f} m/s (minimum jerk: 0.75 at 0.5 s)")
    print(f"feasibility, {box['q']} x {box['q']} = {box['n']} strikes (2 ms samples, IK at every sample), {t_box:.1f} s:")
    print(f"  pass (HP6 reach, limits, speeds; contact; one contact): {box['n_ok']} of {box['n']}"
          + (f"; failures: {box['reasons']}" if box["reasons"] else ""))
    print("  smallest joint-limit margin [deg]: " + ", ".join(f"{k} {v:.1f}" for k, v in box["min_limit_margin_deg"].items()))
    print("  highest joint speed [% of limit]:  " + ", ".join(f"{k} {100 * v:.1f}" for k, v in box["max_speed_ratio"].items()))
    f = box["fastest"]
    print(f"  fastest: {f['joint']} at {100 * f['speed_ratio']:.1f} %, strike tau {f['tau_s']:.2f} s, psi {f['psi_deg']:+.0f} deg")
    print(f"  |sin q5| >= {box['wrist_sin_min']:.3f} (wrist), |sin psi_elbow| >= {box['elbow_sin_min']:.3f}; "
          f"tool speed at contact {box['contact_speed_mps'][0]:.3f}-{box['contact_speed_mps'][1]:.3f} m/s")
    c = box["min_clearance_m"]
    print(f"  smallest puck-striker gap at the end: {1e3 * c['gap_m']:.1f} mm (tau {c['tau_s']:.2f} s, psi {c['psi_deg']:+.0f} deg)")
    for lim in limits:
        print(f"tau limits along psi {lim['psi_deg']:+.0f} deg: HP6 joint speeds allow tau >= {lim['fastest_tau_s']:.3f} s; "
              f"no second contact for tau <= {lim['slowest_tau_s']:.3f} s")
    r = ranges
    print(f"outcomes, 41 x 41 grid: tool {r['tool_speed_mps'][0]:.3f}-{r['tool_speed_mps'][1]:.3f} m/s, puck "
          f"{r['puck_speed_mps'][0]:.3f}-{r['puck_speed_mps'][1]:.3f} m/s, slide {r['slide_m'][0]:.3f}-{r['slide_m'][1]:.3f} m "
          f"in {r['slide_time_s'][0]:.2f}-{r['slide_time_s'][1]:.2f} s")
    print(f"  rest point d {r['d_m'][0]:.4f}-{r['d_m'][1]:.4f} m, phi {r['phi_deg'][0]:+.3f}..{r['phi_deg'][1]:+.3f} deg; "
          f"x {r['rest_x_m'][0]:.3f}-{r['rest_x_m'][1]:.3f} m, y {r['rest_y_m'][0]:+.3f}..{r['rest_y_m'][1]:+.3f} m; "
          f"{r['n_on_table']} of {r['n']} on the table, >= {r.get('table_margin_m', float('nan')):.3f} m from an edge")
    p = proposed[0]
    print(f"proposed box tau_s [{PROPOSED_TAU_S[0]:g}, {PROPOSED_TAU_S[1]:g}], psi_deg [{PROPOSED_PSI_DEG[0]:g}, "
          f"{PROPOSED_PSI_DEG[1]:g}], 41 x 41 grid, forward model, mu_k {p['mu_k']:g}, e {p['restitution']:g}:")
    print(f"  tool {p['tool_speed_mps'][0]:.3f}-{p['tool_speed_mps'][1]:.3f} m/s, puck {p['puck_speed_mps'][0]:.3f}-"
          f"{p['puck_speed_mps'][1]:.3f} m/s, slide {p['slide_m'][0]:.3f}-{p['slide_m'][1]:.3f} m in "
          f"{p['slide_time_s'][0]:.2f}-{p['slide_time_s'][1]:.2f} s")
    print(f"  rest point d {p['d_m'][0]:.4f}-{p['d_m'][1]:.4f} m, phi {p['phi_deg'][0]:+.3f}..{p['phi_deg'][1]:+.3f} deg; "
          f"x {p['rest_x_m'][0]:.3f}-{p['rest_x_m'][1]:.3f} m, y {p['rest_y_m'][0]:+.3f}..{p['rest_y_m'][1]:+.3f} m; "
          f"{p['n'] - p['n_off_table']} of {p['n']} on the table, >= {p['table_margin_m']:.3f} m from an edge")
    for p in proposed:
        print(f"  mu_k {p['mu_k']:g}, e {p['restitution']:g}: longest slide {p['slide_m'][1]:.3f} m; "
              f"{p['n_off_table']} of {p['n']} strikes leave the table")


if __name__ == "__main__":
    main()
