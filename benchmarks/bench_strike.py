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

``--physics`` prints instead the forward model's checks against independent calculations
(docs/strike_task.md, "Agreement with independent calculations"): the slide and the table-edge
flag against scipy's ``solve_ivp``, the impact against a spring-dashpot contact, momentum and
energy bookkeeping, V ~ 1/tau on a real DMP roll-out, the slide's air-drag error, and the time
of one batch of 100,000 strikes.

Run: ``python benchmarks/bench_strike.py [--json] [--physics]`` (~8 s on 2 cores; ``--physics`` ~3 s).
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
from dmpmanifold.tasks.strike.task import TASK_BOX_MARGIN_ND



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


# ----------------------------------------------------------------------------- --physics
#: air at 20 degC, sea level (the throw's constant, docs/constants.md) and the drag coefficient
#: taken for a puck seen edge-on (a short cylinder across the flow: C_d ~ 1, an assumption)
PUCK_DRAG_COEFFICIENT = 1.0
DRAG_SPEEDS_MPS = (1.0, 2.0, 2.5)


def random_strikes(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Impact points on the default table's near half and tool velocities 0.2-1.6 m/s, +-40 deg
    (the draws of tests/test_strike_physics.py, which takes them from here)."""
    rng = np.random.default_rng(seed)
    p0 = np.column_stack([rng.uniform(0.5, 1.2, n), rng.uniform(-0.3, 0.3, n)])  # (n, 2)
    speed = rng.uniform(0.2, 1.6, n)  # (n,)
    ang = rng.uniform(-0.7, 0.7, n)  # (n,)
    v = np.column_stack([speed * np.cos(ang), speed * np.sin(ang), rng.uniform(-0.1, 0.1, n)])  # (n, 3)
    return p0, v


def integrate_slide(p0, v0, deceleration_mps2: float, table=None) -> tuple[np.ndarray, float, bool]:
    """The slide integrated: dp/dt = v, dv/dt = -a v/|v| (solve_ivp DOP853, rtol 1e-12) until
    |v| = 1e-9 m/s (the remaining slide is (1e-9)^2 / (2a) ~ 1e-19 m) or an edge of ``table``
    ((x0, x1), (y0, y1)) is crossed. Returns the end point, the end time and whether the puck
    left the table. The reference of tests/test_strike_physics.py."""
    from scipy.integrate import solve_ivp

    a = deceleration_mps2

    def rhs(_t, s):
        speed = math.hypot(s[2], s[3])
        return [s[2], s[3], -a * s[2] / speed, -a * s[3] / speed]

    def stopped(_t, s):
        return math.hypot(s[2], s[3]) - 1e-9

    stopped.terminal, stopped.direction = True, -1
    events = [stopped]
    if table is not None:
        (x0, x1), (y0, y1) = table
        for f in (lambda t, s: s[0] - x0, lambda t, s: x1 - s[0], lambda t, s: s[1] - y0, lambda t, s: y1 - s[1]):
            f.terminal, f.direction = True, -1
            events.append(f)
    sol = solve_ivp(rhs, (0.0, 2.0 * math.hypot(*v0) / a + 1.0), [p0[0], p0[1], v0[0], v0[1]], method="DOP853",
                    rtol=1e-12, atol=1e-14, events=events)
    if sol.status != 1:  # no event: the slide did not end within the span
        raise RuntimeError(f"the slide's integration ended without an event: {sol.message}")
    return sol.y[:2, -1], float(sol.t[-1]), any(len(te) for te in sol.t_events[1:])


def slide_differences(p0, res, params) -> tuple[list[float], list[float]]:
    """Per strike, how far the closed-form rest point ``res`` (a ``strike_outcome`` of ``p0``
    without a table) lies from :func:`integrate_slide`'s [m], and its stop time from the
    integration's [s]."""
    errs, terrs = [], []
    for i in range(len(p0)):
        v0 = res.puck_speed_mps[i] * np.array([math.cos(res.direction_rad[i]), math.sin(res.direction_rad[i])])
        rest, t_stop, _ = integrate_slide(p0[i], v0, params.mu_k * params.gravity_mps2)
        errs.append(float(np.linalg.norm(rest - res.rest_point_m[i])))
        terrs.append(abs(t_stop - float(res.slide_time_s[i])))
    return errs, terrs


def integrate_contact(V: float, M: float, m: float, e: float) -> tuple[float, float]:
    """Puck and striker speeds after a linear spring-dashpot contact of restitution e.

    Striker (mass M, or driven at constant V if M is inf) and puck (m, at rest) touch at
    t = 0; the overlap delta = x_s - x_p feels F = k delta + c ddelta/dt (k 1e5 N/m: the
    contact lasts pi sqrt(mu/k) ~ 4 ms) until delta returns to 0. For this contact
    e = exp(-zeta pi / sqrt(1 - zeta^2)). The reference of tests/test_strike_physics.py.
    """
    from scipy.integrate import solve_ivp

    mu = m if math.isinf(M) else M * m / (M + m)  # reduced mass
    k = 1e5
    zeta = -math.log(e) / math.sqrt(math.pi**2 + math.log(e) ** 2) if e < 1 else 0.0
    c = 2.0 * zeta * math.sqrt(k * mu)

    def rhs(_t, s):  # x_s, v_s, x_p, v_p
        F = k * (s[0] - s[2]) + c * (s[1] - s[3])
        return [s[1], 0.0 if math.isinf(M) else -F / M, s[3], F / m]

    def apart(_t, s):
        return s[0] - s[2]

    apart.terminal, apart.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1.0), [0.0, V, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14,
                    events=[apart], first_step=1e-7)
    if sol.status != 1:
        raise RuntimeError(f"the contact's integration ended without separation: {sol.message}")
    return float(sol.y[3, -1]), float(sol.y[1, -1])


def _drag_slide(v0: float, a: float, k: float) -> float:
    """Slide length under dv/dt = -a - k v^2 (solve_ivp DOP853 to v = 0)."""
    from scipy.integrate import solve_ivp

    def stopped(_t, s):
        return s[1]

    stopped.terminal, stopped.direction = True, -1
    sol = solve_ivp(lambda _t, s: [s[1], -a - k * s[1] ** 2], (0.0, 2.0 * v0 / a + 1.0), [0.0, v0], method="DOP853",
                    rtol=1e-12, atol=1e-14, events=[stopped])
    return float(sol.y[0, -1])


def physics(repeats: int = 30) -> dict[str, Any]:
    """The forward model against independent calculations: what docs/strike_task.md quotes of them."""
    from dmpmanifold.dmp import DMP, minimum_jerk_arc
    from dmpmanifold.tasks.strike import StrikeParams, impact_velocities
    from dmpmanifold.tasks.strike import constants as C
    from dmpmanifold.tasks.throw.constants import AIR_DENSITY_KGPM3

    out: dict[str, Any] = {}
    # the slide against the integrated friction ODE (the test's 100 strikes, seed 3, no table)
    p = StrikeParams(table_x_m=None, table_y_m=None)
    p0, v = random_strikes(100, seed=3)
    res = strike_outcome(p0, v, p)
    errs, terrs = slide_differences(p0, res, p)
    out["slide"] = {"n": len(p0), "slide_m": [float(res.slide_distance_m.min()), float(res.slide_distance_m.max())],
                    "rest_diff_max_m": max(errs), "rest_diff_median_m": float(np.median(errs)), "time_diff_max_s": max(terrs)}
    # the table-edge flag against the integration with edge events (the test's 40 strikes, seed 11)
    p = StrikeParams()
    rng = np.random.default_rng(11)
    p0 = np.column_stack([rng.uniform(0.4, 2.9, 40), rng.uniform(-0.7, 0.7, 40)])
    ang = rng.uniform(-math.pi, math.pi, 40)
    v = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(0.5, 2.5, 40)[:, None]
    res = strike_outcome(p0, v, p)
    same = 0
    for i in range(40):
        v0 = res.puck_speed_mps[i] * np.array([math.cos(res.direction_rad[i]), math.sin(res.direction_rad[i])])
        same += integrate_slide(p0[i], v0, p.mu_k * p.gravity_mps2, (p.table_x_m, p.table_y_m))[2] == (not res.on_table[i])
    out["table_edge"] = {"n": 40, "n_off_table": int((~res.on_table).sum()), "n_same_flag": int(same)}
    # the impact against a spring-dashpot contact
    cases, worst = [], 0.0
    for e in (0.3, 0.5, 0.8, 1.0):
        for M in (0.5, 5.0, math.inf):
            puck, striker = impact_velocities([1.2], StrikeParams(restitution=e, striker_mass_kg=M))
            ref_p, ref_s = integrate_contact(1.2, M, C.PUCK_MASS_KG, e)
            rel = max(abs(puck[0] / ref_p - 1), abs(striker[0] / ref_s - 1) if ref_s else abs(striker[0]))
            worst = max(worst, rel)
            cases.append({"e": e, "M_kg": M, "puck_mps": float(puck[0]), "puck_ref_mps": ref_p,
                          "striker_mps": float(striker[0]), "striker_ref_mps": ref_s, "rel_error": rel})
    out["impact"] = {"V_mps": 1.2, "max_rel_error": worst, "cases": cases}
    # bookkeeping over the test's grid: momentum, Newton's law, the energy loss
    mom = newton = energy = 0.0
    V = np.array([0.1, 0.7, 2.0])
    m = C.PUCK_MASS_KG
    for e in (0.0, 0.25, 0.5, 0.75, 1.0):
        for M in (0.05, 0.163, 1.0, 30.0):
            vp, Va = impact_velocities(V, StrikeParams(restitution=e, striker_mass_kg=M))
            mom = max(mom, float(np.max(np.abs(M * Va + m * vp - M * V) / (M * V))))
            newton = max(newton, float(np.max(np.abs(vp - Va - e * V))))
            lost = 0.5 * M * V**2 - 0.5 * M * Va**2 - 0.5 * m * vp**2
            ref = 0.5 * (1 - e**2) * M * m / (M + m) * V**2
            energy = max(energy, float(np.max(np.abs(lost - ref) / (0.5 * M * V**2))))
    heavy, _ = impact_velocities([0.5, 1.0, 1.5], StrikeParams(restitution=1.0, striker_mass_kg=1e9))
    gain_25 = impact_velocities([1.0], StrikeParams(striker_mass_kg=2.5))[0][0] / impact_velocities([1.0])[0][0]
    out["bookkeeping"] = {"momentum_max_rel": mom, "newton_max_abs_mps": newton, "energy_loss_max_rel": energy,
                          "e1_M1e9_max_rel_from_2V": float(np.max(np.abs(heavy / (2 * np.array([0.5, 1.0, 1.5])) - 1))),
                          "puck_speed_M2p5_over_Minf": float(gain_25)}
    # tau scaling on a real DMP roll-out
    t, x = minimum_jerk_arc(duration=1.0, dt=0.001)
    dmp = DMP(3, n_basis=30).fit(t, x)
    fast, slow = dmp.rollout(tau=1.0, dt=0.001), dmp.rollout(tau=2.0, dt=0.001)
    pf, ps = float(np.linalg.norm(fast.velocity, axis=1).max()), float(np.linalg.norm(slow.velocity, axis=1).max())
    out["tau_scaling"] = {"n_basis": 30, "peak_speed_tau1_mps": pf, "peak_speed_tau2_mps": ps, "ratio": pf / ps,
                          "max_position_diff_m": float(np.abs(slow.position[::2] - fast.position).max())}
    # air drag, neglected by the model: a = -mu_k g - k v^2, k = rho C_d A / (2 m), the puck edge-on
    area = 2.0 * C.PUCK_RADIUS_M * C.PUCK_THICKNESS_M
    k = 0.5 * AIR_DENSITY_KGPM3 * PUCK_DRAG_COEFFICIENT * area / C.PUCK_MASS_KG
    a = C.KINETIC_FRICTION * C.GRAVITY_MPS2
    out["drag"] = {"rho_kgpm3": AIR_DENSITY_KGPM3, "C_d": PUCK_DRAG_COEFFICIENT, "area_m2": area, "k_per_m": k,
                   "rows": [{"speed_mps": s, "shortened": 1.0 - _drag_slide(s, a, k) / (s * s / (2 * a))}
                            for s in DRAG_SPEEDS_MPS]}
    # speed: one batch of 100,000 strikes (the test's draw, seed 6)
    p0, v = random_strikes(100_000, seed=6)
    strike_outcome(p0, v)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        strike_outcome(p0, v)
        times.append(time.perf_counter() - t0)
    out["speed"] = {"n": 100_000, "repeats": repeats, "median_s": float(np.median(times)), "min_s": min(times), "max_s": max(times)}
    return out


def print_physics(r: dict[str, Any]) -> None:
    s = r["slide"]
    print(f"slide vs solve_ivp (DOP853, rtol 1e-12), {s['n']} random strikes (seed 3), slides "
          f"{s['slide_m'][0]:.2f}-{s['slide_m'][1]:.2f} m: rest point max {s['rest_diff_max_m']:.1e} m "
          f"(median {s['rest_diff_median_m']:.1e} m), stop time max {s['time_diff_max_s']:.1e} s")
    t = r["table_edge"]
    print(f"table-edge flag vs integration with edge events, {t['n']} strikes (seed 11, {t['n_off_table']} fall off): "
          f"{t['n_same_flag']} of {t['n']} flags identical")
    im = r["impact"]
    ex = next(c for c in im["cases"] if c["e"] == 0.5 and c["M_kg"] == 5.0)
    print(f"impact vs spring-dashpot contact (k 1e5 N/m), V {im['V_mps']:g} m/s, e in {{0.3, 0.5, 0.8, 1}}, "
          f"M in {{0.5, 5, inf}} kg: largest relative difference {im['max_rel_error']:.1e}; "
          f"e 0.5, M 5 kg: puck {ex['puck_mps']:.9f} / {ex['puck_ref_mps']:.9f} m/s")
    b = r["bookkeeping"]
    print(f"bookkeeping (e 0-1, M 0.05-30 kg, V 0.1-2 m/s): momentum {b['momentum_max_rel']:.1e} relative, "
          f"Newton's law {b['newton_max_abs_mps']:.1e} m/s, energy loss vs (1-e^2)/2 mu V^2 "
          f"{b['energy_loss_max_rel']:.1e} of the KE; e 1, M 1e9 kg: v/2V - 1 <= {b['e1_M1e9_max_rel_from_2V']:.1e}")
    print(f"striker mass M 2.5 kg: puck speed {b['puck_speed_M2p5_over_Minf']:.4f} x that of M = inf "
          f"({100 * (1 - b['puck_speed_M2p5_over_Minf']):.1f} % slower)")
    ts = r["tau_scaling"]
    print(f"tau scaling, DMP with {ts['n_basis']} basis functions on a 1 s minimum_jerk_arc: peak speed tau 1 s "
          f"{ts['peak_speed_tau1_mps']:.5f} m/s, tau 2 s {ts['peak_speed_tau2_mps']:.5f} m/s, ratio {ts['ratio']:.6f}; "
          f"|x(t; 2 tau) - x(t/2; tau)| <= {ts['max_position_diff_m']:.1e} m")
    d = r["drag"]
    print(f"air drag (neglected): a = -mu_k g - k v^2, k = rho C_d A / (2 m) = {d['k_per_m']:.5f} 1/m "
          f"(rho {d['rho_kgpm3']:g} kg/m^3, C_d {d['C_d']:g}, A {1e4 * d['area_m2']:.2f} cm^2 edge-on): slide shortened by "
          + ", ".join(f"{100 * row['shortened']:.2f} % at {row['speed_mps']:g} m/s" for row in d["rows"]))
    sp = r["speed"]
    print(f"speed: {sp['n']:,} strikes in one strike_outcome call, {sp['repeats']} repeats: median "
          f"{1e3 * sp['median_s']:.1f} ms (range {1e3 * sp['min_s']:.1f}-{1e3 * sp['max_s']:.1f} ms), "
          f"{sp['n'] / sp['median_s']:.1e} strikes per second")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON record")
    ap.add_argument("--physics", action="store_true",
                    help="print instead the forward model's checks against independent calculations (slide and "
                         "impact vs integration, bookkeeping, tau scaling on a DMP, air drag, batch speed; ~3 s)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if args.physics:
        phys = physics()
        if args.json:
            print(json.dumps(phys, indent=1, default=float))
        else:
            print_physics(phys)
            print(f"({time.perf_counter() - t0:.1f} s)")
        return
    res = run()
    if args.json:
        print(json.dumps(res, indent=1))
        return
    r = res["ranges"]
    print("meta box: " + ", ".join(f"{n} [{lo:g}, {hi:g}]" for n, lo, hi in res["meta_box"])
          + f"; task box (computed, +-{100 * TASK_BOX_MARGIN_ND:g} %): " + ", ".join(f"{n} [{lo:.4f}, {hi:.4f}]" for n, lo, hi in res["task_box"]))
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
