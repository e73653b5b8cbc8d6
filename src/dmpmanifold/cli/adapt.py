"""``dmpmanifold adapt``: a landing target -> the throw (meta parameters, predicted landing, files)."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..errors import RefusedTargetError, ValidationError
from ._commands import COMMAND_HELP
from ._common import (StagedOutputs, check_distinct_outputs, check_file_output, check_finite_flags, check_int_range,
                      print_json)


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("adapt", help=COMMAND_HELP["adapt"])
    p.add_argument("--model", required=True, help="map folder (from `fit`) or adapter bundle")
    p.add_argument("--r-m", type=float, help="target landing radius from the base axis [m] (throw models; required there)")
    p.add_argument("--alpha-deg", type=float, help="target landing azimuth [deg] (throw models; required there)")
    p.add_argument("--target", action="append", metavar="NAME=VALUE",
                   help="task models (`fit --task`): one task parameter in its file unit, e.g. --target d_m=1.3; "
                        "repeat for each parameter")
    p.add_argument("--h-m", type=float, help="endpoint height [m] (required by maps that take it, e.g. kernel)")
    p.add_argument("--refine", type=int, default=None,
                   help="Newton steps through the forward model (default 0; a library: 1 when every member "
                        "has a forward model)")
    p.add_argument("--allow-extrapolation", action="store_true", help="plan outside the learned region (flagged)")
    p.add_argument("--trajectory", help="write the Cartesian trajectory CSV here (a task with an orientation track "
                                        "adds qw_nd..qz_nd and wx_radps..wz_radps)")
    p.add_argument("--joint-trajectory", help="write the ROS JointTrajectory here (.json or .yaml)")
    p.add_argument("--stride", type=int, default=None, help="keep every n-th sample in --joint-trajectory (default 1)")
    p.add_argument("--plot", help="write a picture of the throw here (.png, .pdf or .svg)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)
    return p


PLOT_SUFFIXES: tuple[str, ...] = (".png", ".pdf", ".svg")


def run(args: argparse.Namespace) -> int:
    from ..core.library import is_task_library
    from ..core.task_map import is_task_model
    from ..tasks.throw.adaptation.adapter import Adapter

    if args.stride is not None and args.joint_trajectory is None:  # else it would be ignored without a word
        raise ValidationError("--stride thins --joint-trajectory; it needs --joint-trajectory")
    args.stride = 1 if args.stride is None else args.stride
    if is_task_library(args.model):
        return _run_library(args)
    # a task model given throw flags is told so by _run_task (which names its parameters), not
    # "model holds a 'TaskMap', expected 'Adapter' or 'TaskMetaMap'" by the throw's loader
    if args.target is not None or (args.r_m is None and args.alpha_deg is None) or is_task_model(args.model):
        return _run_task(args)
    missing = [flag for flag, v in (("--r-m", args.r_m), ("--alpha-deg", args.alpha_deg)) if v is None]
    if missing:
        raise ValidationError(f"the following arguments are required for a throw model: {', '.join(missing)} (see dmpmanifold adapt --help)")
    # named as typed: the adapter sees alpha in radians and would name alpha_rad
    check_finite_flags(r_m=args.r_m, alpha_deg=args.alpha_deg, h_m=args.h_m)

    # every output is checked before any work, and all are written or none
    check_distinct_outputs(trajectory=args.trajectory, joint_trajectory=args.joint_trajectory, plot=args.plot)
    if args.trajectory is not None:
        check_file_output(args.trajectory, "--trajectory", "motion CSV", suffixes=(".csv",), inputs={"--model": args.model})
    if args.joint_trajectory is not None:
        check_file_output(args.joint_trajectory, "--joint-trajectory", "joint trajectory",
                          suffixes=(".json", ".yaml", ".yml"), inputs={"--model": args.model})
    if args.plot is not None:
        check_file_output(args.plot, "--plot", "figure", suffixes=PLOT_SUFFIXES, inputs={"--model": args.model})
    check_int_range(args.stride, "--stride", 1, 1_000_000)
    refine = 0 if args.refine is None else args.refine  # the adapter names its own limit
    adapter = Adapter.load(args.model)
    try:
        plan = adapter.plan(args.r_m, np.deg2rad(args.alpha_deg), args.h_m, refine=refine,
                            allow_extrapolation=args.allow_extrapolation)
    except RefusedTargetError as exc:
        return _refused(exc, args.json)
    with StagedOutputs() as out:
        if args.joint_trajectory:
            from ..tasks.throw.adaptation.export import plan_joint_message, write_joint_trajectory

            write_joint_trajectory(plan_joint_message(plan, stride=args.stride), out.stage(args.joint_trajectory))
        if args.trajectory:
            from ..tasks.throw.adaptation.export import write_trajectory_csv

            write_trajectory_csv(plan.trajectory, out.stage(args.trajectory))
        if args.plot:
            from ..tasks.throw.adaptation.plot import plot_plan

            plot_plan(plan, out.stage(args.plot))
    rec = plan.to_dict()
    if args.json:
        print_json(rec)
        return 0
    m, pl = rec["meta"], rec["predicted_landing"]
    print(f"target:    r = {args.r_m:.4f} m, alpha = {args.alpha_deg:.3f} deg" + (f", h = {args.h_m:.3f} m" if args.h_m else ""))
    print(f"endpoint:  R = {m['R_m']:.4f} m, beta = {m['beta_deg']:.3f} deg, h = {m['h_m']:.4f} m")
    print(f"predicted: r = {pl['r_m']:.4f} m, alpha = {pl['alpha_deg']:.3f} deg ({pl['flight']})")
    if plan.extrapolated:
        print("flagged:   " + "; ".join(plan.reasons))
    return 0


def _parse_targets(items: list[str] | None) -> dict[str, float]:
    """``["d_m=1.3", "phi_deg=20"]`` -> ``{"d_m": 1.3, "phi_deg": 20.0}``; a malformed item is refused."""
    if not items:
        raise ValidationError("give the target with --target NAME=VALUE for a task model "
                              "(or --r-m and --alpha-deg for a throw model)")
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValidationError(f"--target {item!r}: expected NAME=VALUE, e.g. --target d_m=1.3")
        if name in out:
            raise ValidationError(f"--target {name} is given twice")
        try:
            out[name] = float(value)
        except ValueError:
            raise ValidationError(f"--target {item!r}: {value.strip()!r} is not a number") from None
    return out


def _run_task(args: argparse.Namespace) -> int:
    """``adapt --target``: plan a motion of a task model (``fit --task``)."""
    from ..core.adapter import TaskAdapter
    from ..core.motion_io import write_motion_csv
    from ..core.task_map import TaskMap

    for flag, value in (("--r-m", args.r_m), ("--alpha-deg", args.alpha_deg), ("--h-m", args.h_m)):
        if value is not None:
            raise ValidationError(f"{flag} applies to throw models only; a task model takes --target NAME=VALUE"
                                  + _task_targets_hint(args.model))
    for flag, value in (("--joint-trajectory", args.joint_trajectory), ("--plot", args.plot)):
        if value is not None:  # both are of the HP6's throw; a task's motion is --trajectory
            raise ValidationError(f"{flag} applies to throw models only (the HP6's throw); a task model writes its "
                                  "motion with --trajectory FILE.csv")
    if args.allow_extrapolation:
        raise ValidationError("--allow-extrapolation applies to throw models only")
    targets = _parse_targets(args.target)
    if args.trajectory is not None:
        check_file_output(args.trajectory, "--trajectory", "motion CSV", suffixes=(".csv",), inputs={"--model": args.model})
    refine = check_int_range(0 if args.refine is None else args.refine, "--refine", 0, 50)
    adapter = TaskAdapter(TaskMap.load(args.model))
    try:
        plan = adapter.plan(targets, refine=refine)
    except RefusedTargetError as exc:
        return _refused(exc, args.json)
    if args.trajectory:
        write_motion_csv(plan.motion, plan.axes, args.trajectory)
    rec = plan.to_dict()
    if args.json:
        print_json(rec)
        return 0
    print("target:  " + ", ".join(f"{k} = {v:.6g}" for k, v in rec["target"].items()))
    print("meta:    " + ", ".join(f"{k} = {v:.6g}" for k, v in rec["meta"].items()))
    if rec["predicted"] is not None:
        print("predicted: " + ", ".join(f"{k} = {v:.6g}" for k, v in rec["predicted"].items()))
    if "goal_orientation" in rec:  # a pose task: the orientation it ends in, turned by the landmark rotation
        print("goal orientation: " + ", ".join(f"{k} = {v:.6g}" for k, v in rec["goal_orientation"].items())
              + f" (turned {rec['landmark_rotation_deg']:.3f} deg from the typical)")
    return 0


def _task_targets_hint(model: str) -> str:
    """`` (task 'reach2d': --target d_m=VALUE --target phi_deg=VALUE)`` for a task model that
    loads, "" otherwise (a model that does not load is named by the loader when it is used)."""
    from ..core.task_map import TaskMap
    from ..errors import ModelFileError

    try:
        task = TaskMap.load(model).task
    except (ModelFileError, ValidationError, OSError):
        return ""
    return f" (task {task.name!r}: " + " ".join(f"--target {n}=VALUE" for n in task.task_space.names) + ")"


def _run_library(args: argparse.Namespace) -> int:
    """``adapt`` with a library of typical trajectories (``fit --library``): the member whose
    support holds the target plans it, and the output names the member and why."""
    from ..core.library import LibraryAdapter, TaskLibrary
    from ..core.motion_io import write_motion_csv

    if args.h_m is not None:
        raise ValidationError("--h-m does not apply to a library model: each member's map gives every meta "
                              "parameter, the endpoint height too")
    if args.plot is not None:
        raise ValidationError("--plot does not apply to a library model; use --trajectory for the motion")
    if args.allow_extrapolation:
        raise ValidationError("--allow-extrapolation does not apply to a library model: a target no member holds "
                              "is refused with the nearest supported one")
    if args.target is not None:
        if args.r_m is not None or args.alpha_deg is not None:
            raise ValidationError("give the target either as --target NAME=VALUE or as --r-m/--alpha-deg, not both")
        targets = _parse_targets(args.target)
    else:
        missing = [flag for flag, v in (("--r-m", args.r_m), ("--alpha-deg", args.alpha_deg)) if v is None]
        if missing:
            raise ValidationError(f"a throw library needs {', '.join(missing)} (or --target NAME=VALUE)")
        check_finite_flags(r_m=args.r_m, alpha_deg=args.alpha_deg)  # named as typed, as for a throw model
        targets = {"r_m": args.r_m, "alpha_deg": args.alpha_deg}
    check_distinct_outputs(trajectory=args.trajectory, joint_trajectory=args.joint_trajectory)
    if args.trajectory is not None:
        check_file_output(args.trajectory, "--trajectory", "motion CSV", suffixes=(".csv",), inputs={"--model": args.model})
    if args.joint_trajectory is not None:
        check_file_output(args.joint_trajectory, "--joint-trajectory", "joint trajectory",
                          suffixes=(".json", ".yaml", ".yml"), inputs={"--model": args.model})
    check_int_range(args.stride, "--stride", 1, 1_000_000)
    library = TaskLibrary.load(args.model)
    if args.joint_trajectory is not None and not _is_throw_library(library):
        raise ValidationError("--joint-trajectory needs a library of the throw's members (the HP6 and its ball "
                              "holder); use --trajectory for this library's motion")
    # no --refine: the library's own default, one Newton step through the member's forward
    # model when every member has one (LibraryAdapter.default_refine)
    refine = None if args.refine is None else check_int_range(args.refine, "--refine", 0, 50)
    try:
        lplan = LibraryAdapter(library).plan(targets, refine=refine)
    except RefusedTargetError as exc:
        return _refused(exc, args.json)
    with StagedOutputs() as out:  # all written or none
        if args.joint_trajectory:
            from ..tasks.throw.adaptation.export import motion_joint_message, write_joint_trajectory

            arm = library[lplan.member].task.arm
            write_joint_trajectory(motion_joint_message(lplan.plan.motion, arm=arm, stride=args.stride),
                                   out.stage(args.joint_trajectory))
        if args.trajectory:
            write_motion_csv(lplan.plan.motion, lplan.plan.axes, out.stage(args.trajectory))
    rec = lplan.to_dict()
    if args.json:
        print_json(rec)
        return 0
    print(f"member:  {lplan.member}")
    print("target:  " + ", ".join(f"{k} = {v:.6g}" for k, v in rec["target"].items()))
    print("meta:    " + ", ".join(f"{k} = {v:.6g}" for k, v in rec["meta"].items()))
    if rec.get("predicted") is not None:
        print("predicted: " + ", ".join(f"{k} = {v:.6g}" for k, v in rec["predicted"].items()))
    return 0


def _is_throw_library(library) -> bool:
    """Whether every member is a member of the throw's library (the HP6 with its ball holder)."""
    from ..tasks.throw.members import ThrowMember

    return all(isinstance(library[name].task, ThrowMember) for name in library.names)


def _refused(exc: RefusedTargetError, as_json: bool) -> int:
    """A refused target: the reason and the nearest supported target (JSON too), exit 2."""
    if as_json:
        print_json({"refused": True, "error": type(exc).__name__, "reason": exc.reason,
                    "target": exc.target, "nearest_supported": exc.nearest, "message": str(exc)})
    print(f"dmpmanifold adapt: refused: {exc}", file=sys.stderr)
    return 2
