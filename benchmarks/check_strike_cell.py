"""The strike's MuJoCo cell against the task's analytic physics, over the whole meta box.

For a q x q factorial design of the strike's meta box (default 5 x 5 = 25 strikes, corners and
edges included) every strike runs through

* ``StrikeTask.forward`` -- the analytic model: impact with restitution ``e`` and an infinitely
  heavy striker at the *planned* tool speed, then Coulomb sliding;
* :class:`dmpmanifold.tasks.strike.cell.MujocoStrikeCell` -- the HP6 servoing the planned
  motion in MuJoCo, soft contacts, the puck a free body;
* the analytic model again with the cell's *measured* tool velocity at the contact and the
  arm's effective mass there (``StrikeParams(striker_mass_kg=M)``): the arm's share of the
  difference taken out, what is left is the servo pushing through the soft contact;
* the analytic Coulomb slide from the puck's measured position and velocity when the contact
  ends, ``p_rest = p_sep + v |v| / (2 mu_k g)``: MuJoCo's friction alone.

It prints per strike and in summary the differences of ``d_m`` (relative, %) and ``phi_deg``
(deg), the servo's tracking error and tool-speed error at the contact, the effective mass, the
number of striker-puck contacts and the wall time per strike.

Run: ``python benchmarks/check_strike_cell.py [--q 5] [--json]`` (~5 s for 25 strikes on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from dmpmanifold.tasks.strike import StrikeTask, strike_design  # noqa: E402
from dmpmanifold.tasks.strike.cell import MujocoStrikeCell  # noqa: E402
from dmpmanifold.tasks.strike.physics import StrikeParams, strike_outcome, task_parameters  # noqa: E402


def measured_analytic(task: StrikeTask, run) -> tuple[float, float]:
    """(d_m, phi_rad) of the analytic model fed the cell's measured tool velocity and effective mass."""
    p = task.params
    params = StrikeParams(puck_mass_kg=p.puck_mass_kg, puck_radius_m=p.puck_radius_m, restitution=p.restitution,
                          mu_k=p.mu_k, striker_mass_kg=float(run.effective_mass_kg), gravity_mps2=p.gravity_mps2,
                          table_x_m=p.table_x_m, table_y_m=p.table_y_m)
    res = strike_outcome(task.puck_m[None, :], np.asarray(run.tool_velocity_mps)[None, :], params)
    d, phi = task_parameters(res.rest_point_m)
    return float(d[0]), float(phi[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--q", type=int, default=5, help="values per meta axis (default 5: 25 strikes)")
    ap.add_argument("--json", action="store_true", help="print one JSON record instead of text")
    args = ap.parse_args()
    task = StrikeTask()
    cell = MujocoStrikeCell()
    t0 = time.perf_counter()
    engine = cell.engine(task)  # compile + calibrate the restitution once
    t_build = time.perf_counter() - t0
    meta_table = strike_design(task, "factorial", q=args.q)  # (q^2, 2) tau_s, psi_deg
    meta_si = task.meta_space.to_si(meta_table)  # (q^2, 2)
    t0 = time.perf_counter()
    runs = cell.runs(task, meta_si)
    t_runs = time.perf_counter() - t0
    rows = []
    for (tau, psi_deg), m, run in zip(meta_table, meta_si, runs):
        d_f, phi_f = task.forward(m)
        row = {"tau_s": float(tau), "psi_deg": float(psi_deg), "ok": run.ok, "reason": run.reason,
               "d_forward_m": float(d_f), "phi_forward_deg": float(np.degrees(phi_f)),
               "d_cell_m": run.d_m, "phi_cell_deg": float(np.degrees(run.phi_rad)),
               "tracking_error_mm": 1e3 * run.tracking_error_m,
               "tool_speed_error_pct": 100.0 * (run.tool_speed_mps / run.planned_tool_speed_mps - 1.0),
               "effective_mass_kg": run.effective_mass_kg, "n_contacts": run.n_contacts,
               "puck_gain": run.puck_speed_mps / run.tool_speed_mps, "max_tilt_deg": run.max_tilt_deg,
               "wall_s": run.wall_time_s, "steps": run.steps}
        row["d_rel_pct"] = 100.0 * (run.d_m / d_f - 1.0)
        row["phi_diff_deg"] = row["phi_cell_deg"] - row["phi_forward_deg"]
        if run.ok:
            d_m, phi_m = measured_analytic(task, run)
            row["d_rel_measured_pct"] = 100.0 * (run.d_m / d_m - 1.0)
            row["phi_diff_measured_deg"] = row["phi_cell_deg"] - float(np.degrees(phi_m))
            v = np.asarray(run.separation_velocity_mps)
            slide_rest = run.separation_point_m + v * np.hypot(*v) / (2.0 * task.params.deceleration_mps2)  # (2,)
            free_slide = float(np.hypot(*(np.asarray(run.rest_point_m) - run.separation_point_m)))
            row["slide_rel_pct"] = 100.0 * (free_slide / float(np.hypot(*(slide_rest - run.separation_point_m))) - 1.0)
            row["rest_vs_slide_mm"] = 1e3 * float(np.hypot(*(np.asarray(run.rest_point_m) - slide_rest)))
        rows.append(row)
    ok = [r for r in rows if r["ok"]]

    single = [r for r in ok if r["n_contacts"] == 1]

    def stats(key: str) -> dict[str, float]:
        # the free slide only means something after a single contact
        v = np.array([r[key] for r in (single if key.startswith(("slide", "rest_vs")) else ok)], dtype=float)
        return {"mean": float(v.mean()), "min": float(v.min()), "max": float(v.max()), "max_abs": float(np.abs(v).max())}

    summary = {k: stats(k) for k in ("d_rel_pct", "phi_diff_deg", "d_rel_measured_pct", "phi_diff_measured_deg",
                                     "slide_rel_pct", "rest_vs_slide_mm", "tracking_error_mm", "tool_speed_error_pct", "effective_mass_kg", "puck_gain",
                                     "max_tilt_deg", "wall_s", "steps")}
    record = {"q": args.q, "n": len(rows), "n_ok": len(ok), "n_second_contact": sum(r["n_contacts"] > 1 for r in ok),
              "impact_dampratio": engine.dampratio, "build_s": t_build, "runs_s": t_runs, "summary": summary, "rows": rows}
    if args.json:
        print(json.dumps(record, indent=1, default=float))
        return
    print(f"strike cell vs analytic model: {args.q} x {args.q} = {len(rows)} strikes over tau_s "
          f"[{task.meta_space.low[0]:g}, {task.meta_space.high[0]:g}], psi_deg "
          f"[{task.meta_space.low[1]:g}, {task.meta_space.high[1]:g}]")
    print(f"cell built in {t_build:.2f} s (restitution {task.params.restitution:g} -> impact solref dampratio "
          f"{engine.dampratio:.4f}); mu_k {task.params.mu_k:g}")
    hdr = (f"{'tau':>5} {'psi':>6} {'d_fwd':>7} {'d_cell':>7} {'dd%':>6} {'dphi':>6} | {'dd%M':>6} {'dphiM':>6} | "
           f"{'trk mm':>6} {'dV%':>5} {'M kg':>5} {'v/V':>5} {'hits':>4} {'tilt':>4} {'wall s':>6}")
    print(hdr)
    for r in rows:
        if not r["ok"]:
            print(f"{r['tau_s']:5.2f} {r['psi_deg']:+6.1f}  no outcome: {r['reason']}")
            continue
        print(f"{r['tau_s']:5.2f} {r['psi_deg']:+6.1f} {r['d_forward_m']:7.4f} {r['d_cell_m']:7.4f} {r['d_rel_pct']:+6.2f} "
              f"{r['phi_diff_deg']:+6.3f} | {r['d_rel_measured_pct']:+6.2f} {r['phi_diff_measured_deg']:+6.3f} | "
              f"{r['tracking_error_mm']:6.2f} {r['tool_speed_error_pct']:+5.2f} {r['effective_mass_kg']:5.2f} "
              f"{r['puck_gain']:5.3f} {r['n_contacts']:4d} {r['max_tilt_deg']:4.1f} {r['wall_s']:6.3f}")
    s = summary
    print(f"summary over {len(ok)} of {len(rows)} strikes with an outcome "
          f"({record['n_second_contact']} with a second striker-puck contact):")
    print(f"  cell vs forward (M = inf, planned V):  d {s['d_rel_pct']['min']:+.2f} .. {s['d_rel_pct']['max']:+.2f} % "
          f"(mean {s['d_rel_pct']['mean']:+.2f} %), phi {s['phi_diff_deg']['min']:+.3f} .. {s['phi_diff_deg']['max']:+.3f} deg")
    print(f"  cell vs analytic with the cell's M and measured V:  d {s['d_rel_measured_pct']['min']:+.2f} .. "
          f"{s['d_rel_measured_pct']['max']:+.2f} % (mean {s['d_rel_measured_pct']['mean']:+.2f} %), phi "
          f"{s['phi_diff_measured_deg']['min']:+.3f} .. {s['phi_diff_measured_deg']['max']:+.3f} deg")
    print(f"  Coulomb slide from the measured separation state: slide length {s['slide_rel_pct']['min']:+.3f} .. "
          f"{s['slide_rel_pct']['max']:+.3f} %, rest point within {s['rest_vs_slide_mm']['max']:.2f} mm "
          f"({len(single)} single-contact strikes)")
    print(f"  servo at the contact: tracking error {s['tracking_error_mm']['min']:.2f} .. {s['tracking_error_mm']['max']:.2f} mm, "
          f"tool speed {s['tool_speed_error_pct']['min']:+.2f} .. {s['tool_speed_error_pct']['max']:+.2f} % of the plan")
    print(f"  arm's effective mass {s['effective_mass_kg']['min']:.2f} .. {s['effective_mass_kg']['max']:.2f} kg; "
          f"puck / tool speed {s['puck_gain']['min']:.3f} .. {s['puck_gain']['max']:.3f} (analytic 1 + e = "
          f"{1 + task.params.restitution:.3f}); puck tilt <= {s['max_tilt_deg']['max']:.1f} deg")
    print(f"  wall time per strike {s['wall_s']['mean']:.3f} s mean, {s['wall_s']['max']:.3f} s max "
          f"({s['steps']['mean']:.0f} MuJoCo steps mean); {t_runs:.1f} s for all")


if __name__ == "__main__":
    main()
