"""``dmpmanifold ranges``: release speeds and landing ranges per flight model, beside the paper's."""

from __future__ import annotations

import argparse

from ._common import check_int_range, print_json

MAX_RANGES_Q: int = 51
"""Largest grid of ``ranges`` (51^3 = 132,651 throws per flight model, about a minute)."""


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("ranges", help="print release-speed and landing ranges over the meta box per flight model")
    p.add_argument("--q", type=int, default=11, help="values per axis of the factorial grid (default 11)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from ..tasks.throw.ranges import PAPER_RANGES, task_ranges

    check_int_range(args.q, "--q", 2, MAX_RANGES_Q, f"{MAX_RANGES_Q}^3 throws per flight model")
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
