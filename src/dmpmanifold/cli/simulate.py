"""``dmpmanifold simulate``: one throw from its endpoint meta parameters.

``--flight`` names the throw executor (:func:`~dmpmanifold.tasks.throw.executors.executor_for`):
an analytic flight model or ``mujoco``, the simulated cell.
"""

from __future__ import annotations

import argparse

import numpy as np

from ..tasks.throw.flight import THROW_MODELS as FLIGHT_MODELS
from ._common import print_json


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("simulate", help="simulate one throw: endpoint (R, beta, h) -> landing (r, alpha)")
    p.add_argument("--flight", choices=FLIGHT_MODELS, default="ballistic", help="flight model or executor (default: ballistic; mujoco: the simulated cell)")
    p.add_argument("--R-m", type=float, required=True, help="endpoint radius from the base axis [m]")
    p.add_argument("--beta-deg", type=float, required=True, help="endpoint azimuth [deg], 0 = straight ahead")
    p.add_argument("--h-m", type=float, required=True, help="endpoint height above the floor [m]")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)
    return p


def throw_record(res, i: int = 0) -> dict:
    """The JSON record of throw ``i`` of a :class:`~dmpmanifold.tasks.throw.simulate.ThrowResult`."""
    return {
        "flight": res.flight,
        "meta": {"R_m": res.R[i], "beta_deg": float(np.rad2deg(res.beta[i])), "h_m": res.h[i]},
        "release": {
            "time_s": res.release_time[i],
            "position_m": res.release_position[i],
            "velocity_mps": res.release_velocity[i],
            "speed_mps": float(np.linalg.norm(res.release_velocity[i])),
        },
        "landing": {
            "r_m": res.r[i],
            "alpha_deg": float(np.rad2deg(res.alpha[i])),
            "position_m": res.landing_position[i],
            "flight_time_s": res.flight_time[i],
        },
    }


def run(args: argparse.Namespace) -> int:
    # imported here, not at the top: the parser must come up without loading the task code
    from ..tasks.throw.executors import executor_for
    from ..tasks.throw.simulate import simulate_throws

    executor = executor_for(args.flight)
    res = simulate_throws([args.R_m], [np.deg2rad(args.beta_deg)], [args.h_m], executor=executor)
    rec = throw_record(res)
    if args.json:
        print_json(rec)
    else:
        rel, landing = rec["release"], rec["landing"]
        print(f"flight model: {res.flight}")
        print(f"endpoint:     R = {args.R_m:.4f} m, beta = {args.beta_deg:.3f} deg, h = {args.h_m:.4f} m")
        print(f"release:      t = {rel['time_s']:.4f} s at {np.round(rel['position_m'], 4).tolist()} m, "
              f"speed {rel['speed_mps']:.4f} m/s")
        print(f"landing:      r = {landing['r_m']:.4f} m, alpha = {landing['alpha_deg']:.3f} deg "
              f"after {landing['flight_time_s']:.4f} s of flight")
    return 0
