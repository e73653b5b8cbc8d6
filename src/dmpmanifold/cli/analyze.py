"""``dmpmanifold analyze``: PCA/LLE analysis of a data set, with summary.json and Figs. 4-6."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..analysis.manifold import DEFAULT_LLE_NEIGHBORS, analyze, read_data
from ..analysis.output import check_analysis_folder, save_analysis
from ..core.file_task import FileTask
from ..errors import ValidationError
from ..tasks.throw.columns import MAP_INPUTS, MAP_OUTPUTS, PARAMETER_COLUMNS, POSITIVE_COLUMNS
from ._commands import COMMAND_HELP
from ._common import check_estimator_seed
from .fit import resolve_task


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``analyze`` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        "analyze",
        help=COMMAND_HELP["analyze"],
        description=(
            "Standardise the parameters of a data set, run PCA and LLE, estimate the intrinsic "
            "dimension and the dispersion of the embeddings, suggest which inputs feed which "
            "output's regression, and write summary.json, embedding.csv and three PNG figures."
        ),
    )
    p.add_argument("--task", help="a task file (TOML) or a registered task's name (throw, strike): analyse its "
                   "meta and task parameters (outputs = meta, inputs = task; see docs/your_own_task.md)")
    p.add_argument("--data", required=True, type=Path, help="CSV (# comments allowed) or Parquet file")
    p.add_argument("--out", required=True, help="folder for summary.json, embedding.csv and figures: new, empty or "
                   "one analyze wrote")
    p.add_argument("--columns", help="comma-separated columns (default: R_m,beta_deg,h_m,r_m,alpha_deg present, else all numeric)")
    p.add_argument("--outputs", help="comma-separated outputs of the regressions (default: R_m,beta_deg present)")
    p.add_argument("--inputs", help="comma-separated inputs of the regressions (default: r_m,alpha_deg,h_m present)")
    p.add_argument("--lle-neighbors", type=int, default=DEFAULT_LLE_NEIGHBORS, help=f"LLE/local-PCA neighbours (default {DEFAULT_LLE_NEIGHBORS})")
    p.add_argument("--lle-components", type=int, default=None, help="LLE dimension (default: PCA components for 95 %%)")
    p.add_argument("--seed", type=int, default=0, help="random state of the LLE eigen-solver (default 0)")
    p.add_argument("--label", help="name shown in figure titles, e.g. ballistic (default: the file's 'flight' metadata)")
    p.add_argument("--color-by", help="column colouring the Fig. 6 scatter (default R_m if analysed)")
    p.add_argument("--member", help="library data (a 'member' column, dmpmanifold dataset): analyse the rows of "
                   "this member only (default: all rows together, said in a note)")
    p.add_argument("--json", action="store_true", help="print summary.json's content instead of the text report")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the analysis described by ``args``; returns the exit status."""
    columns = [c.strip() for c in args.columns.split(",")] if args.columns else None
    task = resolve_task(args.task) if args.task is not None else None
    if task is not None:
        # the task says which columns are which; explicit flags still win
        columns = columns or [*task.meta_space.names, *task.task_space.names]
        args.outputs = args.outputs or ",".join(task.meta_space.names)
        args.inputs = args.inputs or ",".join(task.task_space.names)
    # refuse a bad --out, --seed or --color-by before the analysis runs and before anything is created
    check_estimator_seed(args.seed)
    check_analysis_folder(args.out, "--out")  # new, empty or an analysis folder: never a folder of the user's files
    if args.color_by is not None and columns is not None and args.color_by not in columns:
        raise ValidationError(f"--color-by {args.color_by!r} is not one of the analysed columns {columns}")
    table, meta = read_data(args.data, columns, positive=POSITIVE_COLUMNS if task is None else ())
    if isinstance(task, FileTask):  # a column of its data named 'member' is its own (ignore_columns)
        if args.member is not None:
            raise ValidationError(f"--member applies to the throw's library data, not to task {task.name!r}")
        note = None
    else:
        table, note = _member_rows(table, args)
    if task is None:
        # no task named: a throwing table is read with the paper's roles (Eq. 9), any other
        # table by all its numeric columns
        if columns is None:
            paper = [c for c in PARAMETER_COLUMNS if c in table.columns]
            columns = paper if len(paper) >= 2 else None
        present = columns or [str(c) for c in table.columns]
        args.outputs = args.outputs or ",".join(c for c in MAP_OUTPUTS if c in present) or None
        args.inputs = args.inputs or ",".join(c for c in MAP_INPUTS if c in present) or None
    else:
        task.check_data(table, str(args.data))
        task.meta_space.check(table, str(args.data), bounds=True)
        task.task_space.check(table, str(args.data), bounds=True)
    label = args.label or (task.name if task is not None else None) or (str(meta["flight"]) if meta.get("flight") else None)
    result = analyze(
        table,
        columns=columns,
        lle_neighbors=args.lle_neighbors,
        random_state=args.seed,
        n_components_lle=args.lle_components,
        outputs=args.outputs,
        inputs=args.inputs,
    )
    paths = save_analysis(result, args.out, label=label, color_by=args.color_by)
    print(f"analysed {result.n_samples} rows of column(s) {', '.join(result.columns)}", file=sys.stderr)
    if args.json:
        print(paths["summary"].read_text(), end="")
    else:
        print(result.describe(label))
        print()
        print("wrote " + ", ".join(str(p) for p in paths.values()))
    if note:
        print(note, file=sys.stderr if args.json else sys.stdout)
    return 0


def _member_rows(table, args: argparse.Namespace):
    """``(table, note)``: the rows of ``--member`` of library data, or all with a note.

    Each member of the throw's library is a typical throw of its own, turned to its aim: its
    rows lie on a manifold of their own. Pooled, the nine were analysed as one data set
    (4 components for 95 % instead of a member's 3) without a word that they were nine.
    """
    from ..core.library import MEMBER_COLUMN

    if MEMBER_COLUMN not in table.columns:
        if args.member is not None:
            raise ValidationError(f"--member {args.member} needs library data (a {MEMBER_COLUMN!r} column, "
                                  f"dmpmanifold dataset); {args.data} has none")
        return table, None
    names = list(dict.fromkeys(table[MEMBER_COLUMN].astype(str)))
    if args.member is not None:
        rows = table[MEMBER_COLUMN].astype(str) == args.member
        if not rows.any():
            raise ValidationError(f"--member {args.member!r}: {args.data} has no rows of it (column "
                                  f"{MEMBER_COLUMN!r} names {', '.join(names)})")
        return table.loc[rows].drop(columns=MEMBER_COLUMN).reset_index(drop=True), None
    if len(names) < 2:
        return table, None
    return table, (f"note: {args.data} holds the throws of {len(names)} library members (column {MEMBER_COLUMN!r}), "
                   f"each a typical throw of its own: analysed together; --member NAME analyses one "
                   f"({', '.join(names)})")
