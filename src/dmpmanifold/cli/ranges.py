"""``dmpmanifold ranges``: where the throws land, beside the paper's ranges.

By default the throw's library (:mod:`dmpmanifold.tasks.throw.members`): each member's box,
landing ranges and HP6 check, and the union's coverage of the paper's ballistic region
(r 0.5-1.8 m, alpha +-72 deg) by the members' learned supports. ``--member single``: the
paper's single typical throw, release speeds and landing ranges per flight model.
"""

from __future__ import annotations

import argparse

from ..errors import ValidationError
from ._commands import COMMAND_HELP
from ._common import check_int_range, print_json

MAX_RANGES_Q: int = 51
"""Largest grid of ``ranges`` (51^3 = 132,651 throws per flight model, about a minute)."""
MAX_ARM_Q: int = 11
"""Largest arm-check grid of ``ranges`` for the library (11^3 motions per member)."""


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("ranges", help=COMMAND_HELP["ranges"])
    p.add_argument("--q", type=int, default=11, help="values per axis of the factorial grid (default 11)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--member", choices=("all", "single"), default="all",
                   help="all (default): the library, each member's ranges and HP6 check and the union's coverage of "
                        "the paper's region; single: the paper's single typical throw per flight model")
    p.add_argument("--library", action="store_true", help="the library: the same as --member all")
    p.add_argument("--train-q", type=int, default=None,
                   help="library: factorial levels of each member's training data for the coverage (default 7)")
    p.add_argument("--arm-q", type=int, default=None, help="library: arm-check grid per axis of each member's box (default 3)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from ..tasks.throw.ranges import PAPER_RANGES, task_ranges

    check_int_range(args.q, "--q", 2, MAX_RANGES_Q, f"{MAX_RANGES_Q}^3 throws per flight model")
    if args.library and args.member == "single":
        raise ValidationError("--library is --member all; it contradicts --member single")
    if args.member == "all":
        return _run_library(args)
    # given but unused would read as if they had shaped the result
    unused = [flag for flag, v in (("--train-q", args.train_q), ("--arm-q", args.arm_q)) if v is not None]
    if unused:
        verb = "apply" if len(unused) > 1 else "applies"
        raise ValidationError(f"{' and '.join(unused)} {verb} to the library (--member all), not to --member single")
    ours = task_ranges(q=args.q)
    if args.json:
        print_json({"ours": ours, "paper": PAPER_RANGES})
        return 0
    print(f"{'model':<16} {'quantity':<12} {'ours':>18} {'paper':>18}")
    for flight, rec in ours.items():
        for key in ("speed_mps", "r_m", "alpha_deg"):
            lo, hi = rec[key]
            paper = PAPER_RANGES.get(flight, {}).get(key)
            ptxt = f"{paper[0]:g} .. {paper[1]:g}" if paper else "-"
            print(f"{flight:<16} {key:<12} {lo:8.3f} .. {hi:<8.3f} {ptxt:>18}")
    return 0


def _run_library(args: argparse.Namespace) -> int:
    """``ranges`` (the library): the members (ballistic flight, as the paper's region) and the union's coverage."""
    from ..tasks.throw.members import MEMBERS, PAPER_REGION, library_coverage, member_ranges, throw_library

    args.train_q = 7 if args.train_q is None else args.train_q
    args.arm_q = 3 if args.arm_q is None else args.arm_q
    check_int_range(args.train_q, "--train-q", 2, 15, "15^3 training throws per member")
    check_int_range(args.arm_q, "--arm-q", 2, MAX_ARM_Q, f"{MAX_ARM_Q}^3 motions per member")
    members = {m: member_ranges(m, "ballistic", q=args.q, arm_q=args.arm_q) for m in MEMBERS}
    coverage = library_coverage(throw_library("ballistic", q=args.train_q))
    rec = {"flight": "ballistic", "q": args.q, "train_q": args.train_q, "members": members, "coverage": coverage,
           "paper": {k: list(v) for k, v in PAPER_REGION.items()}}
    if args.json:
        print_json(rec)
        return 0
    print(f"{'member':<10} {'aim':>6} {'beta box [deg]':>16} {'r [m]':>13} {'alpha [deg]':>16} "
          f"{'HP6 ' + str(args.arm_q) + '^3':>9} {'coverage':>9}")
    for name, m in members.items():
        b, arm = m["box"]["beta_deg"], m["arm"]
        print(f"{name:<10} {m['aim_deg']:+6.1f} {b[0]:+7.1f}..{b[1]:+6.1f} {m['r_m'][0]:6.3f}-{m['r_m'][1]:<6.3f} "
              f"{m['alpha_deg'][0]:+7.1f}..{m['alpha_deg'][1]:+7.1f} {arm['n_ok']:>4}/{arm['n']:<4} "
              f"{100 * coverage['per_member'][name]:8.1f}%")
    r, a = PAPER_REGION["r_m"], PAPER_REGION["alpha_deg"]
    n_r, n_a = coverage["grid"]
    print(f"union: {100 * coverage['fraction']:.2f} % of the paper's region r {r[0]:g}-{r[1]:g} m x alpha "
          f"{a[0]:+g}..{a[1]:+g} deg ({n_r}x{n_a} grid) held by some member's learned support"
          + (f"; missed {coverage['n_missed']}, e.g. {coverage['missed'][:3]}" if coverage["n_missed"] else ""))
    return 0
