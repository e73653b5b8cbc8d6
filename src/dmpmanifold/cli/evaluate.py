"""``dmpmanifold evaluate``: errors of a saved map on a test data set."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ValidationError
from ..tasks.throw.flight import THROW_MODELS as FLIGHT_MODELS
from ._commands import COMMAND_HELP
from ._common import print_json

if TYPE_CHECKING:
    import pandas as pd


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("evaluate", help=COMMAND_HELP["evaluate"])
    p.add_argument("--model", required=True,
                   help="model folder written by `dmpmanifold fit`: one map (a library's member is "
                        "LIBRARY/members/NAME, scored on the test rows of that member)")
    p.add_argument("--data", required=True, help="test data set (.csv or .parquet)")
    p.add_argument("--flight", choices=FLIGHT_MODELS, help="throw models: flight model to re-throw with (default: the test file's)")
    p.add_argument("--no-rethrow", action="store_true", help="meta-parameter errors only")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from ..data.tables import read_table
    from ..tasks.throw.evaluation import map_meta_errors, task_errors
    from ..tasks.throw.map import TaskMetaMap
    from ..tasks.throw.columns import POSITIVE_COLUMNS

    from ..core.task_map import is_task_model

    _check_model_folder(args.model)
    if is_task_model(args.model):
        return _run_task(args)
    model = TaskMetaMap.load(args.model)
    table, meta = read_table(args.data, required=tuple(model.inputs) + tuple(model.outputs), positive=POSITIVE_COLUMNS)
    _refuse_library_data(args, table, "single-throw data (dmpmanifold dataset --member single)")
    flight, fitted_flight = None, _fitted_flight(model)
    if not args.no_rethrow:
        if model.endpoint_missing:  # before the flight: without the endpoint nothing is thrown
            raise ValueError(f"{args.model}: {model.endpoint_missing_text()}, so its plans cannot be re-thrown; pass "
                             "--no-rethrow for its meta errors")
        flight = args.flight or meta.get("flight")
        if flight not in FLIGHT_MODELS:
            raise ValueError("the test file names no known flight model; pass --flight or --no-rethrow")
    report = {"model": str(args.model), **({"flight": flight} if flight else {}),
              **({"fitted_flight": fitted_flight} if fitted_flight else {}),
              "method": model.method, "n": len(table), "meta_errors": map_meta_errors(model, table, str(args.data))}
    if flight:
        report["task_errors"] = task_errors(model, table, flight, source=str(args.data))
    if args.json:
        print_json(report)
        return 0
    data_flight = meta.get("flight") if isinstance(meta, dict) else None
    print(f"{model.method} map on {len(table)} test rows" + _flight_words(flight, fitted_flight, flight or data_flight))
    for col, errs in report["meta_errors"].items():
        # MSAE is relative (a fraction in the JSON, printed in %), MAE in the column's unit, as
        # the re-thrown line below
        unit = col.rsplit("_", 1)[-1]
        print(f"  {col:<10} " + "  ".join(f"MSAE {100 * v:.4f} %" if k == "msae" else f"{k.upper()} {v:.6g} {unit}"
                                          for k, v in errs.items()))
    if "task_errors" in report:
        te = report["task_errors"]
        print(f"  re-thrown ({te['flight']}): MSAE_r {100 * te['r_m']['msae']:.4f} %  MAE_alpha {te['alpha_deg']['mae']:.4f} deg")
    return 0


def _flight_words(rethrown: str | None, fitted: str | None, scored: str | None) -> str:
    """The first output line's flight words: ``, re-thrown with X flight`` and, when the rows
    are of another flight than the map was fitted on, ``(the map was fitted on Y throws)``.

    Said for every map: a ballistic map scored on attenuated throws is off by 80 % in R, which
    without a word reads as a bad map rather than as another flight.
    """
    text = f", re-thrown with {rethrown} flight" if rethrown else ""
    if fitted and scored and scored != fitted:
        what = f"the map was fitted on {fitted} throws"
        text += f" ({what})" if rethrown else f" (the test data are {scored} throws; {what})"
    return text


def _fitted_flight(model: Any) -> str | None:
    """The flight model of a throw map's training data, as ``fit`` recorded it (None if unknown).

    The data file's metadata (``dataset`` writes its ``flight``) as ``fit`` saved it, else a
    ``flight`` entry of the training info; measured data name none.
    """
    info = model.training_info if isinstance(model.training_info, dict) else {}
    data_meta = info.get("data_metadata")
    flight = (data_meta.get("flight") if isinstance(data_meta, dict) else None) or info.get("flight")
    return flight if isinstance(flight, str) else None


def _check_model_folder(model: str) -> None:
    """A missing path or a file is named as such; a library is refused naming its members' folders.

    A library is not evaluated whole: each member is one map, evaluated on its own rows
    (:func:`_run_task` selects them by the data's member column).
    """
    from ..core.library import MEMBERS_FOLDER, TaskLibrary, is_task_library
    from ..persistence import ARRAYS_NPZ, MODEL_JSON

    p = Path(model)
    if not p.exists():
        raise ValidationError(f"--model {model} does not exist (a model is the folder `dmpmanifold fit` writes)")
    if not p.is_dir():
        raise ValidationError(f"--model {model} is not a folder (a model is the folder `dmpmanifold fit` writes)")
    if is_task_library(p):  # a damaged index raises naming it
        names = TaskLibrary.load(p).names  # every member checked loadable before it is suggested
        raise ValidationError(f"{model} is a library model ({len(names)} members); evaluate takes one map: "
                              f"--model {p / MEMBERS_FOLDER / 'NAME'} (NAME one of {', '.join(names)}; "
                              "it is scored on the rows of that member)")
    if not any((p / name).exists() or (p / name).is_symlink() for name in (MODEL_JSON, ARRAYS_NPZ)):
        # an analysis folder or a library's members/ was called an incomplete model
        held = sorted(c.name for c in p.iterdir())
        shown = ", ".join(held[:8]) + (", ..." if len(held) > 8 else "") if held else "nothing"
        raise ValidationError(f"--model {model} is not a model folder (it holds {shown}; a model is the folder "
                              "`dmpmanifold fit` writes, with model.json)")


def _refuse_library_data(args: argparse.Namespace, table: pd.DataFrame, own_data: str) -> None:
    """Refuse library data (a ``member`` column) for a map that is no library member's.

    Each member is a typical motion of its own (its own path, meta box and frame; none is the
    paper's single typical throw), so its rows test its own map only: scored by another map
    they give numbers that mean nothing (a single-throw map on a library's rows: R off by
    0.25 m, beta by 31 deg), and mixed members cannot be sorted out. A member's map
    (``--model LIBRARY/members/NAME``) is scored on its own rows (:func:`_run_task`).
    """
    from ..core.library import MEMBER_COLUMN, MEMBERS_FOLDER

    if MEMBER_COLUMN not in table.columns:
        return
    found = ", ".join(dict.fromkeys(table[MEMBER_COLUMN].astype(str)))
    raise ValidationError(f"--data {args.data} is library data (column {MEMBER_COLUMN!r} names members {found}) and "
                          f"--model {args.model} is not a library member's map: each member is a typical motion of "
                          f"its own, and its rows test its own map only; evaluate --model LIBRARY/{MEMBERS_FOLDER}/NAME "
                          f"on these data (scored on the rows of member NAME), or {args.model} on {own_data}")


def _run_task(args: argparse.Namespace) -> int:
    """Errors of a task model (``fit --task``) in the task's units; task errors if it has a forward model."""
    from ..core.evaluation import evaluate_task_map
    from ..core.file_task import FileTask
    from ..core.library import MEMBER_COLUMN
    from ..core.task_map import TaskMap
    from ..data.tables import read_table

    model = TaskMap.load(args.model)
    table, data_meta = read_table(args.data, required=())
    fitted_flight = model.task.options().get("flight")
    flight = _task_flight(args, model, data_meta)
    member = model.info_.get("member")  # a library member's map (`fit` on library data)
    # a file task is never a library member: a column of its data named 'member' is its own
    # (in its ignore_columns, else refused by its check_data), not a library's
    if MEMBER_COLUMN not in table.columns or isinstance(model.task, FileTask):
        data_task = data_meta.get("task") if isinstance(data_meta, dict) else None
        if isinstance(member, str) and data_task is not None and data_task != model.task.name:
            # the single throw's rows (dataset --member single) are another typical throw:
            # they were scored, or refused as outside the member's bounds, naming a value
            raise ValidationError(f"--data {args.data} holds throws of another task (not of library member "
                                  f"{member!r}: no {MEMBER_COLUMN!r} column); evaluate --model {args.model} on "
                                  f"library data (dmpmanifold dataset --member {member} or all)")
        member = None
    elif not isinstance(member, str):
        own = ("single-throw data (dmpmanifold dataset --member single)" if model.task.name == "throw"
               else f"data of its task {model.task.name!r}")
        _refuse_library_data(args, table, own)
    else:  # library data: this member's rows (the others are other throws, outside its box)
        rows = table[MEMBER_COLUMN].astype(str) == member
        if not rows.any():
            found = ", ".join(dict.fromkeys(table[MEMBER_COLUMN].astype(str)))
            raise ValidationError(f"--data {args.data} has no rows of member {member!r} (column {MEMBER_COLUMN!r} "
                                  f"names {found})")
        table = table.loc[rows].drop(columns=MEMBER_COLUMN).reset_index(drop=True)
    report = {"model": str(args.model), **({"member": member} if member else {}),
              **({"flight": flight} if flight else {}), **({"fitted_flight": fitted_flight} if fitted_flight else {}),
              **evaluate_task_map(model, table, source=str(args.data))}
    if args.json:
        print_json(report)
        return 0
    print(f"task {report['task']!r} map" + (f" of member {member!r}" if member else "") + f" on {report['n']} test rows"
          + _flight_words(flight if model.task.has_forward else None, fitted_flight, flight))
    for section in ("meta_errors", "task_errors"):
        for col, errs in report.get(section, {}).items():
            rel = errs.get("mean_relative_error")
            print(f"  {col:<12} MAE {errs['mae']:.6g} {errs['unit']}" + (f"  mean relative error {100 * rel:.4f} %" if rel is not None else ""))
    missing = report.get("rows_without_outcome", [])
    if missing:
        shown = ", ".join(map(str, missing[:10])) + (", ..." if len(missing) > 10 else "")
        print(f"  {len(missing)} of {report['n']} rows have no outcome and are not in the task errors (the map's "
              f"meta parameters for them are outside the task's domain, or its forward model gives none): rows {shown}")
    return 0


def _task_flight(args: argparse.Namespace, model: Any, data_meta: dict[str, Any]) -> str | None:
    """The flight a throw task model (a library member, ``fit --task throw``) re-throws with.

    As for a throw map: ``--flight``, else the test file's, else the one it was fitted on; the
    model's task is rebuilt with it. The task's saved flight used to be taken whatever the test
    file said, so attenuated test targets were scored by ballistic re-throws without a word,
    and ``--flight`` was refused as if the model were no throw model. None for a task without
    a flight (``--flight`` refused).
    """
    from ..core.task import get_task
    from ..tasks.throw.task import TASK_FLIGHTS

    options = model.task.options()
    if "flight" not in options:
        if args.flight is not None:
            raise ValueError(f"--flight applies to throw models only; task {model.task.name!r} has no flight model")
        return None
    data_flight = data_meta.get("flight") if isinstance(data_meta, dict) else None
    flight = args.flight or data_flight or options["flight"]
    if flight not in TASK_FLIGHTS:
        source = f"--flight {flight}" if args.flight else f"{args.data}: flight {flight!r} of the test data"
        raise ValidationError(f"{source} is not an analytic flight model ({', '.join(TASK_FLIGHTS)}), which a "
                              f"{model.task.name} model re-throws with; pass --flight with one of them")
    if flight != options["flight"]:
        model.task = get_task(model.task.name, **{**options, "flight": flight})
    return flight
