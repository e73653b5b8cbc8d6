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

``--details`` adds what docs/strike_task.md derives from these runs (the slide shortening the
puck / tool speed ratio alone implies, the free-mass gain at the measured M, the slide the servo's
speed error adds, the wrist's inertia at a contact) and the restitution probe the calibration uses:
``e`` over the box's puck speeds, the contact's duration, and ``e``'s scatter over the phase at
which the contact starts, at the cell's 1e-5 s impact steps and at 2e-4 s.

Run: ``python benchmarks/check_strike_cell.py [--q 5] [--json] [--details]`` (~5 s for 25 strikes on 2 cores).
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


PROBE_SPEEDS_MPS = (0.75, 1.0, 1.5, 2.0, 2.25)  # the box's puck speeds at 1 + e = 1.5
PHASE_TIMESTEPS_S = (1e-5, 2e-4)
N_PHASES = 12


def probe(dampratio: float, speed_mps: float, timestep_s: float, phase: float = 0.0) -> tuple[float, float]:
    """(e, contact time [s]) of the cell's calibration probe (the puck floating into a fixed striker).

    ``phase`` in [0, 1) shifts the puck's start by that fraction of one step's travel, so the
    contact begins at another overlap (what ``measure_restitution``'s fixed start does not vary).
    """
    import mujoco

    from dmpmanifold.tasks.strike.cell import _impact_probe_xml

    p = StrikeParams()
    model = mujoco.MjModel.from_xml_string(_impact_probe_xml(dampratio, timestep_s, p.puck_radius_m, p.puck_mass_kg))
    data = mujoco.MjData(model)
    data.qpos[0] += phase * speed_mps * timestep_s
    data.qvel[0] = -speed_mps
    steps_in_contact = 0
    for _ in range(int(1.0 / timestep_s)):
        mujoco.mj_step(model, data)
        if data.ncon:
            steps_in_contact += 1
        elif steps_in_contact:
            return float(data.qvel[0] / speed_mps), steps_in_contact * timestep_s
    raise RuntimeError("the probe did not separate")


def wrist_at_contact(task: StrikeTask, engine, meta_si: np.ndarray) -> dict[str, float]:
    """B's armature, its joint-space inertia (armature included) and its axis's distance from the tool
    point, at the planned contact of one strike: the light wrist the effective mass reflects."""
    import mujoco

    from dmpmanifold.robots.hp6 import check_trajectory
    from dmpmanifold.tasks.strike.cell import joint_space_inertia

    motion = task.rollout(meta_si)
    rep = check_trajectory(motion.t, motion.position, task.orientation, arm=task.arm,
                           max_speed_ratio=task.max_speed_ratio, keep_trajectory=True)
    gap = np.hypot(motion.position[:, 0] - task.puck_m[0], motion.position[:, 1] - task.puck_m[1]) - task.contact_distance_m
    i = int(np.flatnonzero(gap <= 0)[0])
    m, d = engine.model, mujoco.MjData(engine.model)
    d.qpos[:6] = rep.trajectory.q[i]
    mujoco.mj_forward(m, d)
    full = joint_space_inertia(mujoco, m, d)
    b = 4  # S L U R B T
    jid = int(m.dof_jntid[b])
    return {"tau_s": float(meta_si[0]), "psi_deg": float(np.degrees(meta_si[1])), "B_armature_kgm2": float(m.dof_armature[b]),
            "B_inertia_kgm2": float(full[b, b]),
            "B_axis_to_tool_m": float(np.linalg.norm(d.site_xpos[engine.tool] - d.xanchor[jid]))}


def details(task: StrikeTask, engine, rows: list[dict]) -> dict:
    """What docs/strike_task.md derives from the runs, and the restitution probe behind the calibration."""
    e, m = task.params.restitution, task.params.puck_mass_kg
    ok = [r for r in rows if r["ok"]]
    single = [r for r in ok if r["n_contacts"] == 1]
    span = lambda v: [float(np.min(v)), float(np.max(v))]  # noqa: E731
    gain = np.array([r["puck_gain"] for r in ok])
    M = np.array([r["effective_mass_kg"] for r in ok])
    dv = np.array([r["tool_speed_error_pct"] for r in ok]) / 100.0
    zeta = engine.dampratio
    at_speed = [probe(zeta, v, PHASE_TIMESTEPS_S[0]) for v in PROBE_SPEEDS_MPS]
    rng = np.random.default_rng(0)
    phases = rng.uniform(0.0, 1.0, N_PHASES)
    scatter = {}
    for dt in PHASE_TIMESTEPS_S:
        es = np.array([probe(zeta, 1.0, dt, ph)[0] for ph in phases])
        scatter[f"{dt:g}"] = {"mean": float(es.mean()), "max_rel_dev": float(np.max(np.abs(es / es.mean() - 1)))}
    return {
        "d_rel_pct_single_contact": span([r["d_rel_pct"] for r in single]),
        "slide_shortened_by_gain_pct": span(100 * (1 - (gain / (1 + e)) ** 2)),
        "free_mass_gain": span((1 + e) * M / (M + m)),
        "slide_added_by_servo_pct": span(100 * ((1 + dv) ** 2 - 1)),
        "probe": {"dampratio": zeta, "speeds_mps": list(PROBE_SPEEDS_MPS), "e": [a for a, _ in at_speed],
                  "contact_s": [c for _, c in at_speed], "phase_scatter": scatter, "n_phases": N_PHASES},
        "wrist": wrist_at_contact(task, engine, np.array([float(task.meta_space.low[0]), 0.0])),
    }


def print_details(x: dict, restitution: float) -> None:
    pr = x["probe"]
    print("details (--details):")
    print(f"  single-contact strikes: d {x['d_rel_pct_single_contact'][0]:+.2f} .. {x['d_rel_pct_single_contact'][1]:+.2f} % "
          f"of forward; the puck / tool speed alone shortens the slide by {x['slide_shortened_by_gain_pct'][0]:.1f} .. "
          f"{x['slide_shortened_by_gain_pct'][1]:.1f} % (1 - (v/V / (1 + e))^2)")
    print(f"  free-mass gain (1 + e) M / (M + m) at the measured M: {x['free_mass_gain'][0]:.3f} .. {x['free_mass_gain'][1]:.3f}; "
          f"the servo's tool-speed error adds {x['slide_added_by_servo_pct'][0]:+.2f} .. {x['slide_added_by_servo_pct'][1]:+.2f} % "
          f"to the slide ((1 + dV)^2 - 1)")
    print(f"  restitution probe at dampratio {pr['dampratio']:.4f}, 1e-5 s steps: e "
          + ", ".join(f"{e:.4f} at {v:g}" for v, e in zip(pr["speeds_mps"], pr["e"]))
          + f" m/s (target {restitution:g}); contact {1e3 * min(pr['contact_s']):.2f} .. {1e3 * max(pr['contact_s']):.2f} ms")
    print(f"  the contact's start phase, {pr['n_phases']} random phases at 1 m/s: e scatters by "
          + ", ".join(f"+-{100 * s['max_rel_dev']:.2f} % at {dt} s steps" for dt, s in pr["phase_scatter"].items()))
    w = x["wrist"]
    print(f"  wrist at the planned contact (tau {w['tau_s']:g} s, psi {w['psi_deg']:+.0f} deg): B's armature "
          f"{w['B_armature_kgm2']:.3f} kg m^2, its joint-space inertia {w['B_inertia_kgm2']:.3f} kg m^2 (armature included), "
          f"its axis {w['B_axis_to_tool_m']:.3f} m from the tool point")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--q", type=int, default=5, help="values per meta axis (default 5: 25 strikes)")
    ap.add_argument("--json", action="store_true", help="print one JSON record instead of text")
    ap.add_argument("--details", action="store_true",
                    help="also print what docs/strike_task.md derives from the runs (slide shortening, free-mass gain, "
                         "the wrist's inertia) and the restitution probe (e over speed and contact phase; ~5 s more)")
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
    if args.details:
        record["details"] = details(task, engine, rows)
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
    if args.details:
        print_details(record["details"], task.params.restitution)


if __name__ == "__main__":
    main()
