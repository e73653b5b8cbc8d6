"""Search for the typical throw: differential evolution, then Nelder-Mead (seeded).

The typical throw (``dmpmanifold.tasks.throw.throw.ThrowConfig``) is a cubic Bezier path in the
vertical plane through the base axis, ``start -> c1 -> c2 -> goal`` (goal fixed at the box
centre, R 0.6 m, h 0.9 m), timed by the profile ``u^a (1 - u)^b``. This script searches the
eight free numbers (start x, z; c1 x, z; c2 x, z; a; b) for the throw whose landings spread
widest over the meta box, subject to the arm following it everywhere.

Objective (minimised): ``-(r_max - r_min)``, the spread of the ballistic landing radius over a
3^3 factorial grid of the box, plus penalties (each zero when met, growing with the violation):

- the HP6 follows the throw to every corner of the box (the 8 corners hold the largest and
  smallest transform scales): every sample reachable, inside the joint limits, joint speeds
  <= 95 % of their limits (5 % reserve, as the test of the 27 box points keeps);
- the ball lands beyond its endpoint (``r - R >= 0.02 m``) everywhere on the grid;
- the path keeps >= 0.45 m from the base axis while below 0.5 m (clear of the robot's base);
- ``a, b >= 2`` (the bounds): at rest with zero acceleration at both ends, as a DMP needs.

Speed: the TDMP's motion to an endpoint is exactly ``start + S (typical - start)`` (the
similarity transform; the DMP reproduces the typical path to < 1 um), so candidates are scored
on the Bezier path itself, sampled at 200 Hz for the inverse kinematics and 1 kHz for the
release (peak speed), without fitting a DMP. The winner is then verified on the real task
(DMP fit, 1 kHz, every sample): ``arm_box_check`` on 3^3 points and ``task_ranges``.

Usage::

    python tools/design/search_typical_throw.py --quick   # 3 generations + 80 Nelder-Mead steps, ~7 s
    python tools/design/search_typical_throw.py           # the full search: <= 14,928 evaluations,
                                                          # ~35 ms each here (2026-12-25), so <= ~9 min
    python tools/design/search_typical_throw.py --score-shipped   # only score ThrowConfig()'s design

It prints the shipped design's score beside the search's best, and the best as ThrowConfig
fields. The shipped constants came from an earlier run of this search (its random history
was not kept); a run of this script need not land on the same numbers, only on a design that
scores as well under the same objective.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
from scipy.optimize import differential_evolution, minimize

from dmpmanifold.tasks.throw.designs import factorial
from dmpmanifold.dmp.tdmp import similarity_transforms
from dmpmanifold.robots.hp6 import check_trajectory
from dmpmanifold.tasks.throw.flight import ballistic_landing
from dmpmanifold.tasks.throw.holder import HOLDER_ORIENTATION
from dmpmanifold.tasks.throw.throw import ThrowConfig, endpoint_position, typical_throw

#          start x, start z, c1 x, c1 z, c2 x, c2 z,    a,    b
BOUNDS = [(0.35, 0.60), (0.10, 0.40), (0.6, 1.6), (0.0, 1.2), (0.3, 1.4), (0.5, 1.5), (2.0, 30.0), (2.0, 30.0)]
SPEED_RESERVE = 0.95
BEYOND_M = 0.02
CLEARANCE_M, LOW_M = 0.45, 0.5
PENALTY = 10.0  # per unit of violation: larger than any spread (~1 m)


def config_of(x: np.ndarray, base: ThrowConfig = ThrowConfig()) -> ThrowConfig:
    """The ThrowConfig of a parameter vector (y = 0: the typical throw lies in the x-z plane)."""
    sx, sz, c1x, c1z, c2x, c2z, a, b = (float(v) for v in x)
    return replace(base, start_m=(sx, 0.0, sz), control1_m=(c1x, 0.0, c1z), control2_m=(c2x, 0.0, c2z), profile_a=a, profile_b=b)


def params_of(c: ThrowConfig) -> np.ndarray:
    return np.array([c.start_m[0], c.start_m[2], c.control1_m[0], c.control1_m[2], c.control2_m[0], c.control2_m[2], c.profile_a, c.profile_b])


class Scorer:
    """The objective, with the fixed grids built once."""

    def __init__(self, base: ThrowConfig = ThrowConfig()):
        self.base = base
        self.t_fine = np.arange(0.0, base.tau_s + 0.5e-3, 1e-3)  # release: 1 kHz
        self.t_ik = self.t_fine[::5]  # inverse kinematics: 200 Hz
        R, beta, h = factorial(3, base.box)
        self.grid = (R, beta, h)
        box = base.box
        Rc, bc, hc = np.meshgrid(box["R_m"], np.deg2rad(box["beta_deg"]), box["h_m"], indexing="ij")
        self.corners = (Rc.ravel(), bc.ravel(), hc.ravel())
        self.n_evals = 0

    def details(self, x: np.ndarray) -> dict:
        c = config_of(x, self.base)
        start, goal = np.asarray(c.start_m), np.asarray(c.typical_goal_m)
        p = typical_throw(self.t_fine, c)  # (n, 3)
        v = np.gradient(p, self.t_fine, axis=0)
        k = int(np.argmax(np.einsum("ij,ij->i", v, v)))
        p_rel, v_rel = p[k], v[k]
        # landings over the grid: the release is S applied to the typical release state
        R, beta, h = self.grid
        S = similarity_transforms(goal - start, endpoint_position(R, beta, h) - start)  # (m, 3, 3)
        land = ballistic_landing(start + (S @ (p_rel - start)), S @ v_rel)
        r = np.hypot(land.position_m[:, 0], land.position_m[:, 1])
        # the arm at the corners, on the transformed path
        Rc, bc, hc = self.corners
        Sc = similarity_transforms(goal - start, endpoint_position(Rc, bc, hc) - start)  # (8, 3, 3)
        p_ik = p[::5]
        paths = start + np.einsum("kij,nj->kni", Sc, p_ik - start)  # (8, n_ik, 3)
        rep = check_trajectory(self.t_ik, paths, HOLDER_ORIENTATION, keep_trajectory=False)
        speed = float(np.max(rep.speed_ratio))
        margin = float(np.nanmin(rep.limit_margin)) if np.any(np.isfinite(rep.limit_margin)) else -1.0
        n_ik_failed = int(np.sum(rep.n_ik_failed))
        radial = np.hypot(p[:, 0], p[:, 1])
        low = p[:, 2] < LOW_M
        clearance = float(radial[low].min()) if low.any() else np.inf
        return {"spread_m": float(r.max() - r.min()), "r_m": (float(r.min()), float(r.max())),
                "beyond_min_m": float((r - R).min()), "speed_ratio": speed, "limit_margin_rad": margin,
                "n_ik_failed": n_ik_failed, "clearance_m": clearance, "release_time_s": float(self.t_fine[k]),
                "release_speed_mps": float(np.linalg.norm(v_rel))}

    def __call__(self, x: np.ndarray) -> float:
        self.n_evals += 1
        x = np.clip(x, [b[0] for b in BOUNDS], [b[1] for b in BOUNDS])  # Nelder-Mead may step out
        try:
            d = self.details(x)
        except Exception:  # a degenerate candidate (e.g. start at the goal): worst score
            return 1e3
        pen = (
            max(0.0, d["speed_ratio"] - SPEED_RESERVE)
            + max(0.0, -d["limit_margin_rad"])
            + d["n_ik_failed"] / 100.0
            + max(0.0, BEYOND_M - d["beyond_min_m"])
            + max(0.0, CLEARANCE_M - d["clearance_m"])
        )
        return -d["spread_m"] + PENALTY * pen


def verify(c: ThrowConfig) -> dict:
    """The design on the real task: DMP fit, 1 kHz motion, IK at every sample."""
    from dmpmanifold.tasks.throw.ranges import arm_box_check, task_ranges
    from dmpmanifold.tasks.throw.throw import ThrowingTask

    task = ThrowingTask(c)
    return {"arm": arm_box_check(q=3, task=task), "ballistic": task_ranges(q=5, flights=("ballistic",), task=task)["ballistic"]}


def show(label: str, scorer: Scorer, x: np.ndarray) -> None:
    d = scorer.details(x)
    print(f"{label}: objective {scorer(x):+.4f}; spread {d['spread_m']:.3f} m (r {d['r_m'][0]:.3f}-{d['r_m'][1]:.3f} m), "
          f"r - R >= {100 * d['beyond_min_m']:.1f} cm, peak joint speed {100 * d['speed_ratio']:.0f} %, "
          f"limit margin {np.degrees(d['limit_margin_rad']):.0f} deg, IK failures {d['n_ik_failed']}, "
          f"clearance {d['clearance_m']:.3f} m, release {d['release_time_s']:.2f} s at {d['release_speed_mps']:.2f} m/s")


def evaluation_budget(popsize: int, maxiter: int, nm_evals: int) -> int:
    """Most objective evaluations of the search (DE may stop earlier at its tol).

    scipy's ``init="sobol"`` rounds the population ``popsize * len(BOUNDS)`` up to a power of
    two (8 parameters, popsize 15: 128 members, not 120), and every generation evaluates each
    member once, after the initial population's own round.
    """
    members = 1 << (popsize * len(BOUNDS) - 1).bit_length()
    return members * (maxiter + 1) + nm_evals


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 generations: checks the search runs (~10 s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--score-shipped", action="store_true", help="only score the shipped ThrowConfig()")
    args = ap.parse_args()
    scorer = Scorer()
    shipped = params_of(ThrowConfig())
    show("shipped ThrowConfig()", scorer, shipped)
    if args.score_shipped:
        return
    popsize, maxiter, nm_evals = (3, 3, 80) if args.quick else (15, 100, 2000)
    print(f"budget: at most {evaluation_budget(popsize, maxiter, nm_evals)} evaluations")
    t0, n0 = time.perf_counter(), scorer.n_evals  # the shipped design's score is not the search's
    de = differential_evolution(scorer, BOUNDS, seed=args.seed, popsize=popsize, maxiter=maxiter, tol=1e-6,
                                polish=False, init="sobol", updating="immediate")
    t_de, n_de = time.perf_counter() - t0, scorer.n_evals - n0
    nm = minimize(scorer, de.x, method="Nelder-Mead", options={"maxfev": nm_evals, "xatol": 1e-4, "fatol": 1e-6})
    best = np.clip(nm.x, [b[0] for b in BOUNDS], [b[1] for b in BOUNDS])
    elapsed = time.perf_counter() - t0
    print(f"search ({'quick' if args.quick else 'full'}, seed {args.seed}): differential evolution {n_de} evaluations "
          f"in {t_de:.1f} s ({1e3 * t_de / max(n_de, 1):.0f} ms each), Nelder-Mead {scorer.n_evals - n0 - n_de} more; "
          f"{elapsed:.1f} s in all")
    show("search best", scorer, best)
    c = config_of(best)
    print("as ThrowConfig fields: " + ", ".join(f"{k}={getattr(c, k)!r}" for k in ("start_m", "control1_m", "control2_m"))
          + f", profile_a={c.profile_a:.2f}, profile_b={c.profile_b:.2f}")
    v = verify(c)
    arm, bal = v["arm"], v["ballistic"]
    print(f"verified on the task (DMP fit, 1 kHz, 3^3 points): arm follows {arm['n_ok']} of {arm['n']}, "
          f"fastest {arm['fastest']['joint']} {100 * arm['fastest']['speed_ratio']:.0f} %; ballistic r "
          f"{bal['r_m'][0]:.3f}-{bal['r_m'][1]:.3f} m, alpha +-{bal['alpha_deg'][1]:.1f} deg, r - R >= {100 * bal['beyond_endpoint_m'][0]:.1f} cm")


if __name__ == "__main__":
    main()
