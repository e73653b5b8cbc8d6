"""``dmpmanifold simulate``: one throw from its endpoint meta parameters.

``--flight`` names the throw executor (:func:`~dmpmanifold.tasks.throw.executors.executor_for`):
an analytic flight model, ``mujoco`` (the ideal simulated cell) or ``cell`` (the robot cell
that errs like a real one). ``--seed S`` seeds the cell's throw-to-throw variation (throw ``i``
draws from ``default_rng([S, i])``, so the single throw is trial 0 of ``--trials N --seed S``;
``dataset --flight cell --cell-seed S`` seeds a data set's throws so, its own ``--seed`` being
the design's); default 0. It is refused for any other flight and for ``--member``: they draw no
noise, and a seed given would claim a draw no throw made. ``--trials N`` throws the endpoint N
times and prints each trial's release and landing beside the plan's.

``--member NAME`` throws a member of the throw's library (:mod:`dmpmanifold.tasks.throw.members`)
instead: its own typical throw turned by its aim, world-frame endpoint and landing, under an
analytic flight model (the member's forward model, as ``adapt`` re-throws its plans); that
throw is the same every time, so ``--trials`` does not apply to it (refused). ``--member
single`` is the paper's single typical throw, what ``simulate`` throws without ``--member``
(the value ``dataset --member`` takes for it). ``--member all`` is refused: ``simulate``
throws one endpoint with one typical throw, and each member's typical throw makes a different
motion of the same endpoint (and many members' boxes do not hold it); ``dmpmanifold ranges``
reports every member.
"""

from __future__ import annotations

import argparse

import numpy as np

from .._validation import distinct_numbers
from ..data.designs import check_seed
from ..errors import ValidationError
from ..tasks.throw.flight import CELL_FLIGHT
from ..tasks.throw.flight import THROW_MODELS as FLIGHT_MODELS
from ._commands import COMMAND_HELP
from ._common import check_finite_flags, print_json
from .dataset import SINGLE  # one spelling of the single throw's --member value for both commands


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("simulate", help=COMMAND_HELP["simulate"])
    p.add_argument("--flight", choices=FLIGHT_MODELS, default="ballistic", help="flight model or executor (default: ballistic; mujoco: the simulated cell)")
    p.add_argument("--R-m", type=float, required=True, help="endpoint radius from the base axis [m]")
    p.add_argument("--beta-deg", type=float, required=True, help="endpoint azimuth [deg], 0 = straight ahead")
    p.add_argument("--h-m", type=float, required=True, help="endpoint height above the floor [m]")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--trials", type=int, default=None, metavar="N",
                   help="throw the endpoint N times (an executor with throw-to-throw variation, e.g. cell, gives N "
                        "different throws) and print each trial beside the plan's release and ballistic landing")
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help="--flight cell: seed of the cell's throw-to-throw variation, a non-negative integer (default "
                        "0; throw i draws from default_rng([N, i]), with or without --trials); refused for the other "
                        "flights and --member, which draw no noise")
    p.add_argument("--member", metavar="NAME|single", help="throw this member of the throw's library (e.g. far_l57) "
                   "instead of the paper's single typical throw; single: that throw (the default)")
    p.set_defaults(func=run)
    return p


def throw_record(res, i: int = 0) -> dict:
    """The JSON record of throw ``i`` of a :class:`~dmpmanifold.tasks.throw.simulate.ThrowResult`.

    ``reason`` is why the throw has no outcome (the executor's words), None where it has one.
    """
    failed = not bool(res.ok[i])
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
        "reason": (res.reason[i] or "no reason given") if failed else None,
    }


def _release_text(rel: dict) -> str:
    if not np.isfinite(rel["time_s"]):
        return "none (the throw has no release state)"
    return f"t = {rel['time_s']:.4f} s at {np.round(rel['position_m'], 4).tolist()} m, speed {rel['speed_mps']:.4f} m/s"


def run(args: argparse.Namespace) -> int:
    # imported here, not at the top: the parser must come up without loading the task code
    from ..tasks.throw.executors import executor_for
    from ..tasks.throw.results import reason_class
    from ..tasks.throw.simulate import simulate_throws

    # named as typed, before --beta-deg becomes radians (the library would name beta_rad)
    check_finite_flags(R_m=args.R_m, beta_deg=args.beta_deg, h_m=args.h_m)
    if args.member == "all":
        # one endpoint means a different motion for each member, and many members' boxes do
        # not hold it: there is no one throw "all" could stand for
        raise ValidationError("--member all does not apply to simulate: it throws one endpoint with one typical "
                              "throw; name one member (e.g. far_c0) or single (the paper's single typical throw, "
                              "the default); dmpmanifold ranges reports every member")
    if args.member == SINGLE:
        args.member = None  # the paper's single typical throw: what simulate throws without --member
    if args.seed is not None:
        # as dataset --cell-seed: a seed no throw drew from would read as noise that was drawn
        if args.member is not None:
            raise ValidationError(f"--member {args.member} draws no noise, so it does not use --seed: a member "
                                  "throws with an analytic flight model, the same throw every time")
        if args.flight != CELL_FLIGHT:
            raise ValidationError(f"--flight {args.flight} draws no noise, so it does not use --seed: only "
                                  f"--flight {CELL_FLIGHT} draws throw-to-throw noise")
        check_seed(args.seed, "--seed")  # named as typed: the library's own check would say "seed"
    args.seed = 0 if args.seed is None else int(args.seed)  # the cell's default; recorded as before
    if args.member is not None:
        if args.trials is not None:
            raise ValidationError("--trials does not apply to --member: a member throws with an analytic flight "
                                  "model, the same throw every time (--trials is for an executor that varies, "
                                  "e.g. --flight cell)")
        return _run_member(args)
    if args.trials is not None:
        return _run_trials(args)
    executor = executor_for(args.flight)
    # the seed reaches the executor as with --trials: the same seed gives trial 0's throw
    res = simulate_throws([args.R_m], [np.deg2rad(args.beta_deg)], [args.h_m], executor=executor,
                          seed=int(args.seed))
    rec = throw_record(res)
    if args.json:
        print_json(rec)
    else:
        rel, landing = rec["release"], rec["landing"]
        print(f"flight model: {res.flight}")
        print(f"endpoint:     R = {args.R_m:.4f} m, beta = {args.beta_deg:.3f} deg, h = {args.h_m:.4f} m")
        print(f"release:      {_release_text(rel)}")
        if rec["reason"] is None:
            print(f"landing:      r = {landing['r_m']:.4f} m, alpha = {landing['alpha_deg']:.3f} deg "
                  f"after {landing['flight_time_s']:.4f} s of flight")
        else:
            print(f"landing:      none, {reason_class(rec['reason'])} ({rec['reason']})")
    return 0


def _run_trials(args: argparse.Namespace) -> int:
    """``simulate --trials N``: N throws to one endpoint, each beside the plan (peak-speed release, ballistic flight)."""
    from ..tasks.throw.executors import executor_for
    from ..tasks.throw.simulate import simulate_throws

    if args.trials < 1 or args.trials > 10_000:
        raise ValidationError(f"--trials must be 1 .. 10000, got {args.trials}")
    n = int(args.trials)
    R, beta, h = np.full(n, args.R_m), np.full(n, np.deg2rad(args.beta_deg)), np.full(n, args.h_m)
    plan = throw_record(simulate_throws(R[:1], beta[:1], h[:1], executor=executor_for("ballistic")))
    res = simulate_throws(R, beta, h, executor=executor_for(args.flight), seed=int(args.seed))
    trials = []
    for i in range(n):
        rec = throw_record(res, i)
        trials.append({"trial": i, "release": rec["release"], "landing": rec["landing"], "reason": rec["reason"]})
    out = {"flight": res.flight, "seed": int(args.seed), "meta": plan["meta"],
           "plan": {"release": plan["release"], "landing": plan["landing"], "flight": "ballistic"}, "trials": trials}
    if args.json:
        print_json(out)
        return 0
    p_rel, p_land = plan["release"], plan["landing"]
    print(f"executor: {res.flight}, seed {args.seed}; endpoint R = {args.R_m:.4f} m, beta = {args.beta_deg:.3f} deg, "
          f"h = {args.h_m:.4f} m")
    print(f"{'':>6} {'t_rel [s]':>10} {'speed [m/s]':>12} {'r [m]':>8} {'alpha [deg]':>12}")
    print(f"{'plan':>6} {p_rel['time_s']:10.4f} {p_rel['speed_mps']:12.4f} {p_land['r_m']:8.4f} {p_land['alpha_deg']:12.3f}")
    for t in trials:
        rel, land = t["release"], t["landing"]
        why = "" if t["reason"] is None else f"  no landing: {t['reason']}"
        print(f"{t['trial']:>6} {rel['time_s']:10.4f} {rel['speed_mps']:12.4f} {land['r_m']:8.4f} {land['alpha_deg']:12.3f}"
              f"{why}")
    return 0


def _run_member(args: argparse.Namespace) -> int:
    """``simulate --member NAME``: the member's motion to the endpoint (inside its box) and its throw."""
    from ..tasks.throw.members import ThrowMember, member_names
    from ..tasks.throw.task import TASK_FLIGHTS

    # "all" and "single" are resolved by run(): what is left names one member
    (name,) = member_names(args.member, also=(SINGLE,), flag="--member")
    if args.flight not in TASK_FLIGHTS:
        raise ValidationError(f"--member throws with an analytic flight model ({', '.join(TASK_FLIGHTS)}), "
                              f"not --flight {args.flight}")
    task = ThrowMember(name, flight=args.flight)
    meta_si = np.array([args.R_m, np.deg2rad(args.beta_deg), args.h_m])  # (3,) SI
    box = task.world_box
    for flag, key, v in (("--R-m", "R_m", args.R_m), ("--beta-deg", "beta_deg", args.beta_deg), ("--h-m", "h_m", args.h_m)):
        lo, hi = box[key]
        if not np.isfinite(v) or not lo - 1e-9 <= v <= hi + 1e-9:
            shown, lo_t, hi_t = distinct_numbers(v, lo, hi)  # :g, or the digits that differ
            unit = key.rsplit("_", 1)[1]
            raise ValidationError(f"{flag} {shown} {unit} is outside the box of member {name} [{lo_t}, {hi_t}] {unit}")
    motion = task.motion([args.R_m], [meta_si[1]], [args.h_m])  # checks the box, as adapt's plans
    shot = task.throw(meta_si)
    rel, landing = shot["release"], shot["landing"]
    rec = {"member": name, "flight": args.flight, "aim_deg": task.aim_deg,
           "meta": {"R_m": args.R_m, "beta_deg": args.beta_deg, "h_m": args.h_m},
           "motion": {"duration_s": float(motion.t[-1] - motion.t[0]), "n_samples": int(motion.t.shape[-1]),
                      "endpoint_m": np.asarray(motion.position)[..., -1, :].reshape(3)},
           "release": rel,
           "landing": {"r_m": landing["r_m"], "alpha_deg": float(np.rad2deg(landing["alpha_rad"])),
                       "position_m": landing["position_m"], "flight_time_s": landing["flight_time_s"]}}
    if args.json:
        print_json(rec)
        return 0
    print(f"member:       {name} (aim {task.aim_deg:+g} deg), flight model: {args.flight}")
    print(f"endpoint:     R = {args.R_m:.4f} m, beta = {args.beta_deg:.3f} deg, h = {args.h_m:.4f} m")
    print(f"release:      t = {rel['time_s']:.4f} s at {np.round(rel['position_m'], 4).tolist()} m, "
          f"speed {rel['speed_mps']:.4f} m/s")
    print(f"landing:      r = {rec['landing']['r_m']:.4f} m, alpha = {rec['landing']['alpha_deg']:.3f} deg "
          f"after {landing['flight_time_s']:.4f} s of flight")
    return 0
