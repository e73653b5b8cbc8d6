"""The meta box, measured: can the HP6 follow every throw, and where do the balls land?

Prints what the README's "The arm can follow every throw of the box" and "Ranges beside the
paper's" sentences say, re-made from the code:

0. the typical throw's release (time, distance from the base axis, speed, elevation);
1. the arm check on a q^3 factorial grid (default 6^3 = 216 throws, 5 s at 1 kHz, analytic
   IK at every sample): how many throws are reachable and within the joint limits and
   speeds, the smallest distance of each joint to its limits over the grid, the highest
   joint speed as a fraction of its limit, and the throw where the fastest joint peaks;
2. the landing ranges on an 11^3 grid per flight model (``dmpmanifold ranges --member single`` prints the
   same spread), and how far beyond its endpoint each ball lands (``r - R``), smallest where;
3. how much a 1 % error in R near R_max changes Eq. 6's speed factor.

Run: ``python benchmarks/check_arm_box.py [--q 6] [--json]`` (~10 s on 2 cores for 6^3).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from dmpmanifold.tasks.throw.flight import attenuation_factor
from dmpmanifold.tasks.throw.ranges import arm_box_check, task_ranges
from dmpmanifold.tasks.throw.throw import default_task


def eq6_sensitivity(rel_error: float = 0.01) -> dict[str, float]:
    """Relative change of Eq. 6's speed factor when R = R_max is off by ``rel_error`` (beta 0)."""
    R_max = default_task().R_max_m
    at_max = attenuation_factor(np.array([R_max]), np.array([0.0]), R_max)[0]
    short = attenuation_factor(np.array([R_max * (1 - rel_error)]), np.array([0.0]), R_max)[0]
    return {"R_max_m": R_max, "dR_m": R_max * rel_error, "speed_change": float(1 - short / at_max)}


def typical_release() -> dict[str, float]:
    """Release state of the typical throw (the box centre, where the TDMP transform is the identity)."""
    task = default_task()
    g = task.config.typical_goal_m
    rel = task.release(float(np.hypot(g[0], g[1])), float(np.arctan2(g[1], g[0])), g[2])
    p, v = rel.position_m[0], rel.velocity_mps[0]
    horiz = np.hypot(v[0], v[1])
    return {"time_s": float(rel.time_s[0]), "radius_m": float(np.hypot(p[0], p[1])), "height_m": float(p[2]),
            "speed_mps": float(np.linalg.norm(v)), "elevation_deg": float(np.degrees(np.arctan2(v[2], horiz))),
            "outward": bool(p[:2] @ v[:2] > 0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--q", type=int, default=6, help="grid values per axis of the arm check (default 6)")
    ap.add_argument("--json", action="store_true", help="print one JSON record instead of text")
    args = ap.parse_args()
    t0 = time.perf_counter()
    typ = typical_release()
    arm = arm_box_check(q=args.q)
    t_arm = time.perf_counter() - t0
    ranges = task_ranges(q=11, flights=("ballistic", "attenuated", "drag"))
    eq6 = eq6_sensitivity()
    if args.json:
        print(json.dumps({"typical_release": typ, "arm": arm, "ranges": ranges, "eq6": eq6}, indent=1))
        return
    print(f"typical throw (endpoint R 0.6 m, beta 0, h 0.9 m): release {typ['time_s']:.2f} s into the motion, "
          f"{typ['radius_m']:.2f} m from the base axis, {typ['height_m']:.2f} m up, {typ['speed_mps']:.2f} m/s at "
          f"{typ['elevation_deg']:.0f} deg elevation, {'outward' if typ['outward'] else 'inward'}")
    print(f"arm check, {arm['q']}^3 = {arm['n']} throws (5 s at 1 kHz, IK at every sample), {t_arm:.1f} s:")
    print(f"  within reach, joint limits and speeds: {arm['n_ok']} of {arm['n']}" + (f"; failures: {arm['reasons']}" if arm["reasons"] else ""))
    print("  smallest joint-limit margin [deg]: " + ", ".join(f"{k} {v:.1f}" for k, v in arm["min_limit_margin_deg"].items()))
    print("  highest joint speed [% of limit]:  " + ", ".join(f"{k} {100 * v:.1f}" for k, v in arm["max_speed_ratio"].items()))
    f = arm["fastest"]
    print(f"  fastest: {f['joint']} at {100 * f['speed_ratio']:.1f} %, throw R {f['R_m']:.2f} m, beta {f['beta_deg']:+.0f} deg, h {f['h_m']:.2f} m")
    print("landing, 11^3 grid:")
    for flight, rec in ranges.items():
        c = rec["closest_landing"]
        print(f"  {flight:10s} speed {rec['speed_mps'][0]:.2f}-{rec['speed_mps'][1]:.2f} m/s, r {rec['r_m'][0]:.3f}-{rec['r_m'][1]:.3f} m, "
              f"alpha {rec['alpha_deg'][0]:+.1f}..{rec['alpha_deg'][1]:+.1f} deg; r - R >= {100 * rec['beyond_endpoint_m'][0]:.1f} cm "
              f"(at R {c['R_m']:.2f} m, beta {c['beta_deg']:+.0f} deg, h {c['h_m']:.2f} m)")
    print(f"Eq. 6 at R_max = {eq6['R_max_m']:.3f} m: a 1 % error in R ({1e3 * eq6['dR_m']:.0f} mm) changes the speed factor by "
          f"{100 * eq6['speed_change']:.1f} %")


if __name__ == "__main__":
    main()
