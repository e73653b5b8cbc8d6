#!/usr/bin/env python3
"""Compare two study results (``results.json``) value by value, timings left out.

    python3 tools/diff_results.py before/results.json after/results.json

Prints how many values differ out of how many were compared, then the first differences
(path, before, after), and exits 1 if any differ. Wall-clock fields (``timings_s``, any
``*_time_s``, the cache's hit counts, the run's date) are not results and are skipped.
Standard library only, so it runs before anything is installed.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

SKIP_KEYS = frozenset({"timings_s", "cache", "date", "generated", "elapsed_s"})


def _skipped(key: str) -> bool:
    return key in SKIP_KEYS or key.endswith("_time_s")


def compare(a: Any, b: Any, path: str = "") -> tuple[int, list[tuple[str, Any, Any]]]:
    """``(number of values compared, [(path, a, b) differing])``."""
    if isinstance(a, dict) and isinstance(b, dict):
        n, diffs = 0, []
        for key in sorted(set(a) | set(b)):
            if _skipped(key):
                continue
            if key not in a or key not in b:
                diffs.append((f"{path}/{key}", a.get(key, "<absent>"), b.get(key, "<absent>")))
                n += 1
                continue
            k, d = compare(a[key], b[key], f"{path}/{key}")
            n, diffs = n + k, diffs + d
        return n, diffs
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return 1, [(path, f"{len(a)} items", f"{len(b)} items")]
        n, diffs = 0, []
        for i, (u, v) in enumerate(zip(a, b)):
            k, d = compare(u, v, f"{path}[{i}]")
            n, diffs = n + k, diffs + d
        return n, diffs
    return 1, ([] if a == b else [(path, a, b)])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("before")
    p.add_argument("after")
    p.add_argument("--show", type=int, default=20, help="differences to print (default 20)")
    args = p.parse_args(argv)
    with open(args.before, encoding="utf-8") as fa, open(args.after, encoding="utf-8") as fb:
        n, diffs = compare(json.load(fa), json.load(fb))
    print(f"{len(diffs)} of {n} values differ (skipped: {', '.join(sorted(SKIP_KEYS))}, *_time_s)")
    for path, a, b in diffs[: args.show]:
        print(f"  {path}: {a!r} -> {b!r}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
