"""The ``dmpmanifold`` command line: one sub-command per module in this package.

Each sub-command module defines ``register(subparsers) -> argparse.ArgumentParser`` and sets
``func`` on its parser; ``func(args) -> int`` returns the exit status. Errors the user caused
(:class:`~dmpmanifold.errors.DmpManifoldError`, ``ValueError``) print one line and exit 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from .. import __version__
from ..errors import DmpManifoldError

# order = order in --help; each is dmpmanifold.cli.<name>
SUBCOMMANDS: tuple[str, ...] = ("reproduce", "simulate", "dataset", "ranges", "analyze", "fit", "evaluate", "adapt", "detect_landing")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dmpmanifold",
        description="Learn the task/DMP meta-parameter manifold of a throwing robot and adapt throws at run time.",
    )
    parser.add_argument("--version", action="version", version=f"dmpmanifold {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        return int(args.func(args) or 0)
    except (DmpManifoldError, ValueError, FileNotFoundError) as exc:
        print(f"dmpmanifold {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
