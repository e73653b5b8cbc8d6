"""``dmpmanifold reproduce``: the paper's whole study in one command, written as a report.

Without ``--task`` (or with ``--task throw``) it is the throw's study (:mod:`dmpmanifold.tasks.throw.study.run`).
``--task NAME`` runs the generic task study (:mod:`dmpmanifold.study.task_study`) on a built-in
or registered task with a forward model, whose data simulator :mod:`dmpmanifold.cli._tasks`
finds (as for ``dataset --task``): the task object's ``simulate_dataset`` method, a built-in
package's ``simulate_NAME_dataset``, else a design run by the forward model; its settings are
the package's ``study.toml`` (else the generic ``study/task_default.toml``) unless ``--config``
names a file.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Any, Callable

from ..tasks.throw.flight import THROW_MODELS as FLIGHT_MODELS
from ._commands import COMMAND_HELP
from ._common import check_jobs
from ._tasks import THROW, resolve_simulated_task


def _ints(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not values:  # an empty list must not fall back to the defaults silently
        raise argparse.ArgumentTypeError(f"expected at least one integer, got {text!r}")
    return values


def _flights(text: str) -> tuple[str, ...]:
    names = tuple(v.strip() for v in text.split(",") if v.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"expected at least one flight model, got {text!r}")
    for n in names:
        if n not in FLIGHT_MODELS:
            raise argparse.ArgumentTypeError(f"unknown flight model {n!r} (choose from {', '.join(FLIGHT_MODELS)})")
    return names


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("reproduce", help=COMMAND_HELP["reproduce"])
    p.add_argument("--task", help="the task to study: throw (the default) or a built-in task such as strike")
    p.add_argument("--out", default="report", help="report folder: new, empty or one reproduce wrote, which it "
                   "resumes in (default: report)")
    p.add_argument("--config", help="study settings (TOML); default: the shipped ones (the throw's default.toml, "
                   "a --task's own study.toml)")
    p.add_argument("--quick", action="store_true", help="reduced grids and sets: a smoke run of every step (< 2 min)")
    p.add_argument("--flight", type=_flights, help="comma-separated flight models to study (default: ballistic,attenuated)")
    p.add_argument("--sizes", type=_ints, help="comma-separated q values (q^d training tuples for d meta parameters: "
                   "q^3 for the throw, q^2 for the strike), e.g. 2,3,5")
    p.add_argument("--kernels", type=_ints, help="comma-separated kernels per axis, e.g. 2,3,4")
    p.add_argument("--seed", type=int, help="seed of every random draw (default from the config: 0)")
    p.add_argument("--robot-train", help="measured robot throws (CSV/Parquet with unit columns) to train Table I's robot map")
    p.add_argument("--robot-test", help="measured robot throws to test Table I's maps on (instead of the engine's 12)")
    p.add_argument("--jobs", type=int, default=-1, help="parallel workers through joblib (default -1: every core)")
    p.add_argument("--fresh", action="store_true", help="ignore cached results and recompute everything")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the study's units on this running Dask scheduler's workers (needs the dask extra; "
                        "same results as a local run, same cache)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)
    return p


_THROW_ONLY = (("flight", "--flight"), ("robot_train", "--robot-train"), ("robot_test", "--robot-test"))


def _resolve_task(name: str) -> tuple[Any, Callable[..., Any], str, str]:
    """``(task, simulator, config text, config source)`` of a studyable task; a ValidationError naming the choices otherwise."""
    from importlib import resources

    task, simulator, module = resolve_simulated_task(
        name, no_forward="so it cannot be studied",
        task_file="--task: unknown task {name!r}; available: {choices} (a task file has no forward model to simulate "
                  "the study's data sets with; fit, evaluate and adapt take it)")
    own = resources.files(module.__name__).joinpath("study.toml") if module is not None else None
    if own is not None and own.is_file():
        return task, simulator, own.read_text(encoding="utf-8"), f"{name}/study.toml"
    generic = resources.files("dmpmanifold.study").joinpath("task_default.toml")
    return task, simulator, generic.read_text(encoding="utf-8"), "task_default.toml"


def _written_line(out: Any, results: dict[str, Any], spec: str) -> str:
    """The command's closing line: where the report is, and the study's steps' time (``spec``)."""
    from ..study.task_report import cache_text  # the study has imported it (its report) by now

    return (f"report written to {out}/index.html and {out}/report.md (the study's steps took "
            f"{results['timings_s']['total']:{spec}} s; {cache_text(results)})")


def _run_task(args: argparse.Namespace) -> int:
    from ..errors import ValidationError
    from ..study.report_folder import check_report_folder
    from ..study.task_study import TaskStudyConfig, run_task_study

    given = [flag for attr, flag in _THROW_ONLY if getattr(args, attr) is not None]
    if given:
        verb = "applies" if len(given) == 1 else "apply"
        raise ValidationError(f"{' and '.join(given)} only {verb} to the throw's study, not to --task {args.task}")
    check_jobs(args.jobs)
    check_report_folder(args.out, "--out")  # before any work: new, empty or a report folder
    task, simulator, text, source = _resolve_task(args.task)
    cfg = TaskStudyConfig.from_toml(args.config) if args.config else TaskStudyConfig.from_toml_text(text, source)
    if args.quick:
        cfg = cfg.with_quick()
    over = {key: value for key, value in (("sizes_q", args.sizes), ("kernels_k", args.kernels), ("seed", args.seed))
            if value is not None}
    if over:
        cfg = replace(cfg, **over)
    from .._distributed import use_scheduler

    with use_scheduler(getattr(args, "scheduler", None)):  # connects (or fails, exit 2) before any unit
        results = run_task_study(task, simulator, cfg, args.out, jobs=args.jobs, fresh=args.fresh,
                                 progress=not args.no_progress)
    print(_written_line(args.out, results, ".1f"))
    for key, rec in results["findings"].items():
        if "holds" in rec:
            print(f"  {key.replace('_', ' ')}: paper yes, ours {'yes' if rec['ours'] else 'no'} ("
                  + ", ".join(f"{n} {'yes' if v else 'no'}" for n, v in rec["holds"].items()) + ")")
    _print_not_checked(results["findings"])
    return 0


def _print_not_checked(findings: dict[str, Any]) -> None:
    for key, why in findings.get("not_checked", {}).items():
        print(f"  {key.replace('_', ' ')}: not checked, {why}")


def run(args: argparse.Namespace) -> int:
    if args.task is not None and args.task != THROW:
        return _run_task(args)
    return _run_throw(args)


def _run_throw(args: argparse.Namespace) -> int:
    from ..study.report_folder import check_report_folder
    from ..tasks.throw.study.config import StudyConfig
    from ..tasks.throw.study.run import run_study

    check_jobs(args.jobs)
    check_report_folder(args.out, "--out")  # before any work: new, empty or a report folder
    cfg = StudyConfig.from_toml(args.config)
    if args.quick:
        if args.config and not cfg.quick_overrides:
            # without a [quick] table a file's --quick reduced nothing: the settings it leaves out
            # (the full study's defaults) ran in full, minutes long, in a report saying "quick
            # mode"; the shipped [quick] reduces those, the file's own settings stay as written
            given = StudyConfig.written_fields(args.config)
            shipped = StudyConfig.from_toml().quick_overrides
            cfg = replace(cfg, quick_overrides={k: v for k, v in shipped.items() if k not in given})
        cfg = cfg.with_quick()
    over = {}
    if args.flight is not None:
        over["flights"] = args.flight
    if args.sizes is not None:
        over["sizes_q"] = args.sizes
    if args.kernels is not None:
        over["kernels_k"] = args.kernels
    if args.seed is not None:
        over["seed"] = args.seed
    for flag, key in ((args.robot_train, "table1_robot_train_csv"), (args.robot_test, "table1_robot_test_csv")):
        if flag:
            from ..data.tables import read_table
            from ..tasks.throw.columns import PARAMETER_COLUMNS, POSITIVE_COLUMNS

            read_table(flag, PARAMETER_COLUMNS, POSITIVE_COLUMNS)  # a bad file is refused before the study starts
            over[key] = str(flag)
    if over:
        cfg = replace(cfg, **over)
    from .._distributed import use_scheduler

    with use_scheduler(getattr(args, "scheduler", None)) as client:  # connects (or fails, exit 2) before any unit
        if client is not None:
            # Table I's units read the measured sets on the workers: the same bytes there, or no run
            from .._distributed import check_files_on_workers

            check_files_on_workers(client, args.scheduler, {
                "--robot-train" if args.robot_train else "[table1] robot_train_csv": cfg.table1_robot_train_csv,
                "--robot-test" if args.robot_test else "[table1] robot_test_csv": cfg.table1_robot_test_csv})
        results = run_study(cfg, args.out, jobs=args.jobs, fresh=args.fresh, progress=not args.no_progress)
    f = results["findings"]
    print(_written_line(args.out, results, ".0f"))
    from ..tasks.throw.study.findings import holds_text

    for key, rec in f.items():
        if isinstance(rec, dict) and "holds" in rec:
            print(f"  {key.replace('_', ' ')}: paper {'yes' if rec['paper'] else 'no'}, "
                  f"ours {'yes' if rec['ours'] else 'no'} ({holds_text(rec['holds'])})")
    _print_not_checked(f)
    return 0
