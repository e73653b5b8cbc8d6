"""``dmpmanifold fit``: learn a task->meta map from a data-set file.

A table with a ``member`` column (``dmpmanifold dataset --member ...``), or ``--library``,
fits the throw's library instead (:class:`~dmpmanifold.core.library.TaskLibrary`: one map
per member, of the member's own task ``throw_member``), saved as a library folder
(:meth:`~dmpmanifold.core.library.TaskLibrary.save`).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..core.file_task import FileTask, is_task_file, load_task
from ..core.task import Task, available_tasks
from ..errors import ValidationError
from ..estimators.methods import METHOD_SUMMARIES, METHODS
from ._commands import COMMAND_HELP
from ._common import check_estimator_seed


def _columns(text: str | None, flag: str = "--inputs") -> tuple[str, ...] | None:
    if text is None:
        return None
    names = tuple(c.strip() for c in text.split(",") if c.strip())
    if not names:  # "" or ",," (an empty shell variable) fitted the default columns, unsaid
        raise ValidationError(f"{flag} {text!r} names no column; give comma-separated column names or leave {flag} out")
    return names


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("fit", help=COMMAND_HELP["fit"])
    p.add_argument("--method", choices=tuple(METHODS), default="kernel",
                   help="estimator (default: kernel): " + "; ".join(f"{m}: {d}" for m, d in METHOD_SUMMARIES.items()))
    p.add_argument("--task", help="a task file (TOML) or a registered task's name (throw, strike): learn its "
                   "task -> meta map from --data (see docs/your_own_task.md)")
    p.add_argument("--data", required=True, help="training data set (.csv or .parquet)")
    p.add_argument("--out", required=True, help="model folder to write")
    p.add_argument("--inputs", help="comma-separated input columns (default by method)")
    p.add_argument("--outputs", help="comma-separated output columns (default by method)")
    p.add_argument("--n-kernels", type=int, help="kernel: kernels per input axis (default 3)")
    p.add_argument("--input-groups", choices=("auto", "analysis", "all"), default="auto",
                   help="kernel: which inputs feed which output: chosen by 5-fold validation among the paper's "
                        "Eq. 9 (every input for every output) and the PCA grouping of the training data "
                        "(auto, default), the PCA grouping itself (analysis; refused when the analysis cannot "
                        "run on the data, e.g. too few rows) or Eq. 9 (all)")
    p.add_argument("--seed", type=int, default=0, help="random seed (validation split, initialisation)")
    p.add_argument("--library", action="store_true",
                   help="fit the throw's library (one map per member) from a table with a 'member' column; "
                        "implied by such a column")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from ..data.tables import read_table
    from ..tasks.throw.map import DEFAULT_COLUMNS, FALLBACK_COLUMNS, TaskMetaMap, estimator_for
    from ..tasks.throw.columns import POSITIVE_COLUMNS
    from ..persistence import check_bundle_target

    if args.out == "":  # Path("") is the working folder, which holds the training data
        raise ValidationError("--out is empty; give a folder path")
    _refuse_data_as_out(args.data, args.out)
    check_estimator_seed(args.seed)  # before any work: NumPy's own error came after the analysis, naming no flag
    # a task file's data may have a column named 'member' of its own (in its ignore_columns):
    # it is no throw library, and was refused with "--task does not apply to a library fit"
    if args.library or (_has_member_column(args.data) and not (args.task is not None and is_task_file(args.task))):
        return _fit_library(args)
    _refuse_other_kind_of_model(args.out, library=False)
    check_bundle_target(args.out, what="--out")  # refuse a foreign target before fitting, not after
    if args.task is not None:
        return _fit_task(args)

    inputs = _columns(args.inputs) or DEFAULT_COLUMNS.get(args.method, FALLBACK_COLUMNS)[0]
    outputs = _columns(args.outputs, "--outputs") or DEFAULT_COLUMNS.get(args.method, FALLBACK_COLUMNS)[1]
    try:
        table, meta = read_table(args.data, required=tuple(inputs) + tuple(outputs), positive=POSITIVE_COLUMNS)
    except ValidationError as exc:
        raise ValidationError(f"{exc}{_another_task_hint(args.data, (*inputs, *outputs))}") from None
    params = {"random_state": args.seed}
    if args.n_kernels is not None:
        if args.method != "kernel":
            raise ValueError("--n-kernels applies to --method kernel only")
        params["n_kernels"] = args.n_kernels
    info = {"data": str(args.data), "data_metadata": meta}
    if args.method == "kernel" and args.input_groups == "auto" and args.n_kernels is None:
        model = _default_map(table, meta, inputs, outputs, info, args.seed, str(args.data))
    else:
        if args.method == "kernel" and args.input_groups == "analysis":
            params["input_groups"], info["equations"] = _analysis_groups(table, inputs, outputs, required=True)
        model = TaskMetaMap(estimator_for(args.method, **params), inputs, outputs)
        model.fit(table, info=info, source=str(args.data))
    path = model.save(args.out)
    print(f"fitted {args.method} map {','.join(inputs)} -> {','.join(outputs)} on {len(table)} rows; wrote {path}")
    if model.endpoint_missing:  # fitted as asked, but a user would expect to adapt with it
        print(f"note: {model.endpoint_missing_text()}, so it plans no throw: adapt refuses it, and evaluate needs "
              "--no-rethrow")
    return 0


def resolve_task(spec: str) -> Task:
    """The task of ``--task``: a task file (``*.toml`` or an existing file) or a registered name.

    Raises
    ------
    ValidationError
        Neither: one line naming the spec and the known tasks.
    """
    if not is_task_file(spec) and spec not in available_tasks():
        raise ValidationError(f"--task {spec!r} is neither a task file (.toml) nor a registered task; "
                              f"known tasks: {', '.join(available_tasks()) or 'none'}")
    return load_task(spec)


def _fit_task(args: argparse.Namespace) -> int:
    """``fit --task``: the generic map of a task (file or registered name), saved with the task.

    A file task is embedded in the model whole; a registered task by its name, so that
    ``adapt`` and ``evaluate`` rebuild it with :func:`~dmpmanifold.core.task.get_task`.
    """
    from ..core.task_map import TaskMap
    from ..data.tables import read_table

    for flag, value in (("--inputs", args.inputs), ("--outputs", args.outputs)):
        if value is not None:
            raise ValidationError(f"{flag} does not apply with --task: the task names the inputs and outputs")
    if args.n_kernels is not None:  # the reason above ("the task names the inputs") is not this flag's
        raise ValidationError(f"--n-kernels {args.n_kernels} does not apply with --task: a task's kernel map has the "
                              "default map's 3 kernels per input axis (in Python, TaskMap(task, "
                              "KernelEstimator(n_kernels=...)) sets them)")
    if args.input_groups != "auto":
        raise ValidationError("--input-groups does not apply with --task (the kernel map chooses its groups by validation)")
    task = resolve_task(args.task)
    table, meta = read_table(args.data, required=())
    is_file = isinstance(task, FileTask)
    if not is_file:
        task = _task_of_data_flight(task, meta, args.data)
    info = {"data": str(args.data), ("task_file" if is_file else "task"): str(args.task), "data_metadata": meta}
    model = TaskMap(task, args.method, random_state=args.seed)
    model.fit(table, info=info, source=str(args.data))
    path = model.save(args.out)
    print(f"fitted {args.method} map of task {task.name!r} {','.join(model.inputs)} -> {','.join(model.outputs)} "
          f"on {len(table)} rows; wrote {path}")
    return 0


def _task_of_data_flight(task: Task, meta: dict, data: str) -> Task:
    """A registered task with a flight model (``--task throw``), built with the data's flight.

    It was built with its default (ballistic) whatever the data file said: attenuated throws
    were refused as outside the ballistic bounds, and drag throws fitted under a ballistic
    forward model. Data without a recorded flight keep the task's default.
    """
    from ..core.task import get_task
    from ..tasks.throw.task import TASK_FLIGHTS

    options = task.options()
    flight = meta.get("flight") if isinstance(meta, dict) else None
    if "flight" not in options or flight is None or flight == options["flight"]:
        return task
    if flight not in TASK_FLIGHTS:
        raise ValidationError(f"{data}: flight {flight!r} of the data is not an analytic model "
                              f"({', '.join(TASK_FLIGHTS)}); task {task.name!r}'s forward model needs one "
                              "(fit without --task fits a throw map of these data)")
    return get_task(task.name, **{**options, "flight": flight})


def _has_member_column(data: str) -> bool:
    """Whether the data-set file's header names a ``member`` column (False if it cannot be read)."""
    from ..core.library import MEMBER_COLUMN
    from ..data.tables import read_table

    try:
        table, _ = read_table(data, required=())
    except (ValidationError, OSError, ValueError):
        return False  # the ordinary fit reads it again and says what is wrong
    return MEMBER_COLUMN in table.columns


def _fit_library(args: argparse.Namespace) -> int:
    """``fit`` of a table with a ``member`` column: the throw's library, one map per member.

    Each member's map is the generic :class:`~dmpmanifold.core.task_map.TaskMap` of its
    :class:`~dmpmanifold.tasks.throw.members.ThrowMember` (flight from the file's metadata),
    so the saved library rebuilds its members by name.
    """
    from ..core.library import MEMBER_COLUMN, TaskLibrary, is_task_library
    from ..data.tables import read_table
    from ..persistence import check_output_folder
    from ..tasks.throw.members import MEMBERS, ThrowMember
    from ..tasks.throw.task import DEFAULT_FLIGHT, TASK_FLIGHTS

    for flag, value in (("--inputs", args.inputs), ("--outputs", args.outputs), ("--n-kernels", args.n_kernels),
                        ("--task", args.task)):
        if value is not None:
            raise ValidationError(f"{flag} does not apply to a library fit: each member's task names its inputs "
                                  "and outputs")
    if args.input_groups != "auto":
        raise ValidationError("--input-groups does not apply to a library fit")
    out = Path(args.out)
    _refuse_other_kind_of_model(out, library=True)
    if out.exists() and not (out.is_dir() and (is_task_library(out) or not any(out.iterdir()))):
        raise ValidationError(f"--out {args.out} exists and is not a task library; choose another path or remove it")
    check_output_folder(args.out, "--out")  # a folder that cannot be made (/proc/x) failed after the fit
    table, meta = read_table(args.data, required=())  # the member column is text: checked here
    if MEMBER_COLUMN not in table.columns:
        raise ValidationError(f"--library needs a {MEMBER_COLUMN!r} column naming each row's member "
                              f"(dmpmanifold dataset --member all); {args.data} has {list(table.columns)}")
    names = list(dict.fromkeys(str(v) for v in table[MEMBER_COLUMN]))  # in the file's order
    unknown = [n for n in names if n not in MEMBERS]
    if unknown:
        raise ValidationError(f"column {MEMBER_COLUMN!r} names unknown throw member(s) {unknown}; "
                              f"members: {', '.join(MEMBERS)}")
    flight = meta.get("flight", DEFAULT_FLIGHT) if isinstance(meta, dict) else DEFAULT_FLIGHT
    if flight not in TASK_FLIGHTS:
        raise ValidationError(f"{args.data}: flight {flight!r} of the data is not an analytic model "
                              f"({', '.join(TASK_FLIGHTS)}); a member's forward model needs one")
    library = TaskLibrary({n: ThrowMember(n, flight=flight) for n in names}, estimator=args.method,
                          random_state=args.seed)
    library.fit(table, info={"data": str(args.data), "data_metadata": meta})
    path = library.save(args.out)
    print(f"fitted {args.method} library of {len(names)} member(s) ({', '.join(names)}) on {len(table)} rows; "
          f"wrote {path}")
    return 0


def _refuse_other_kind_of_model(out: str | Path, library: bool) -> None:
    """A library folder is not replaced by one map, nor a map's folder by a library.

    Both were refused, but a library as "not a dmpmanifold model folder" and a map's folder as
    "not a task library": a model ``fit`` wrote, named as if it were a stranger's folder.
    """
    from ..core.library import is_task_library
    from ..persistence import is_model_folder

    p = Path(out)
    if not p.is_dir() or p.is_symlink():
        return
    if not library and is_task_library(p):
        raise ValidationError(f"--out {out} is a library model (fit of data with a 'member' column wrote it); "
                              "a single map does not replace a library: choose another path or remove it")
    if library and not is_task_library(p) and any(p.iterdir()) and is_model_folder(p)[0]:
        raise ValidationError(f"--out {out} is a single map's model folder; a library (data with a 'member' "
                              "column) does not replace it: choose another path or remove it")


def _another_task_hint(data: str, wanted: tuple[str, ...]) -> str:
    """For a throw fit refused on its data: a pointer to ``--task`` when the file holds none of the
    throw map's columns (another task's data, fitted without naming the task), else ""."""
    from ..data.tables import header_hints, read_table

    try:
        columns = set(read_table(data)[0].columns)
    except (ValidationError, OSError):
        return ""
    # a ';'-separated file or spaced names hold the throw's columns, the error already says so
    if columns.isdisjoint(wanted) and not header_hints(wanted, columns):
        return ("; the file holds none of the throw map's columns: for another task's data, name the task "
                "(fit --task task.toml or --task NAME)")
    return ""


def _refuse_data_as_out(data: str, out: str) -> None:
    """The training file (or a folder holding it) is never a place to write the model."""
    d, o = Path(data), Path(out)
    try:
        same = d.exists() and o.exists() and (os.path.samefile(d, o) or d.resolve().is_relative_to(o.resolve()))
    except OSError:
        same = False
    if same or d.absolute() == o.absolute():
        raise ValidationError(f"--out {out} is the training data (--data {data}); write the model elsewhere")


def _default_map(table, meta, inputs, outputs, info, seed, source):
    """:func:`~dmpmanifold.tasks.throw.selection.fit_default_map`, saying what it chose."""
    from ..tasks.throw.selection import fit_default_map

    groups, info["equations"] = _analysis_groups(table, inputs, outputs, label="candidate input groups")
    flight = meta.get("flight") if isinstance(meta, dict) else None
    model, report = fit_default_map(table, inputs, outputs, flight=flight, groups=groups, random_state=seed, info=info,
                                    source=source)
    if report is not None:
        print(f"default map: {report['chosen']} (cross-validated re-thrown landing error, {report['fold_kind']} folds)")
    return model


def _analysis_groups(table, inputs, outputs, label="input groups from the analysis", required=False):
    """The PCA grouping of the training table and its equations, said on stdout (None if
    unavailable; ``required``, as for ``--input-groups analysis``: a ValidationError)."""
    from ..tasks.throw.selection import analysis_groups

    try:
        groups = analysis_groups(table, inputs, outputs)
    except ValidationError as exc:
        if required:
            raise ValidationError(f"--input-groups analysis: the PCA grouping of the training data is unavailable "
                                  f"({exc}); use --input-groups auto (which then takes Eq. 9) or all") from None
        print(f"analysis grouping unavailable ({exc}); every input feeds every output")
        return None, None
    equations = {o: [inputs[j] for j in g] for o, g in zip(outputs, groups)}
    print(f"{label}: " + "; ".join(f"{o} <- {', '.join(v)}" for o, v in equations.items()))
    return groups, equations
