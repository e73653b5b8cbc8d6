"""A task written as a file (TOML) and a typical trajectory (CSV): no code needed.

::

    name = "reach2d"
    typical = "typical.csv"     # columns t_s, then one per axis: x_m, y_m (and z_m, ... if 3-D)
                                # (+ qw_nd, qx_nd, qy_nd, qz_nd: an orientation track, 3-D only)
    landmarks = "goal"          # meta parameters goal_<axis> are the goal's coordinates
    [meta]
    goal_x_m = [0.8, 1.2]       # bounds
    goal_y_m = [0.3, 0.7]
    [task]
    d_m = [0.9, 1.8]
    phi_deg = [10.0, 45.0]

Optional keys: ``description`` (text); ``ignore_columns`` (data columns that are neither meta
nor task parameters, e.g. a trial number: without it such a column is refused, because a
parameter the file forgot is the likelier cause); ``[dmp]`` with ``n_basis`` (default 30) and
``transform`` (``"similarity"``, default, or ``"per_axis"``); ``landmarks`` may be a table
(see :mod:`dmpmanifold.core.landmarks`). Paths are relative to the task file.

The typical CSV may carry the tool's orientation: the four columns ``qw_nd, qx_nd, qy_nd,
qz_nd`` (a unit quaternion, scalar first; all four or none) beside 3-D position axes
``x_m, y_m, z_m``. The adapter then plans a pose (:class:`~dmpmanifold.core.adapter.TaskAdapter`);
it needs ``transform = "similarity"`` (a per-axis scale has no rotation to turn it by).

A file task has no forward model and no feasibility check: the map is learned from measured
tuples only. :meth:`FileTask.to_record` embeds the whole definition and the typical trajectory
in a model bundle, so a fitted model needs no task file at run time.
"""

from __future__ import annotations

import os
import re
import tomllib
import warnings
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from ..data.tables import data_row, header_hints, read_csv_as_written
from ..dmp.tdmp import TDMP
from ..errors import ModelFileError, UnitSlipWarning, ValidationError
from .landmarks import LandmarkRule, make_rule
from .spaces import UNITS, ParameterSpace, target_slip_hint, unit_of
from .task import ORIENTATION_COLUMNS, Task, Typical, get_task

__all__ = ["FileTask", "read_typical_csv", "TIME_COLUMN", "load_task", "is_task_file"]

TIME_COLUMN = "t_s"
_KEYS = {"name", "description", "typical", "landmarks", "meta", "task", "dmp", "ignore_columns"}
_DMP_KEYS = {"n_basis": int, "transform": str}
_MAX_TYPICAL_ROWS = 1_000_000


def read_typical_csv(path: str | os.PathLike) -> Typical:
    """Read a typical trajectory: column ``t_s``, then one column per axis with a unit suffix.

    Optionally the orientation columns ``qw_nd, qx_nd, qy_nd, qz_nd`` (unit quaternions, scalar
    first, all four or none), which need the position axes ``x_m, y_m, z_m``.

    Raises
    ------
    ValidationError
        Missing or unreadable file, no ``t_s``, no axis column, an axis without a unit
        suffix, non-numeric/NaN values, fewer than 2 rows, or time not strictly increasing;
        one to three of the four orientation columns, a non-unit quaternion, or an
        orientation with other than 3-D x, y, z axes.
    """
    p = Path(path)
    if not p.is_file():
        raise ValidationError(f"typical trajectory {p} {_not_a_file(p)}")
    try:
        # the names are stripped below, so ' x_m' beside 'x_m' is one name written twice
        df = read_csv_as_written(p, f"typical trajectory {p}", strip_names=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError) as exc:
        raise ValidationError(f"typical trajectory {p} cannot be read as CSV: {exc}") from None
    cols = [str(c).strip() for c in df.columns]
    df.columns = cols
    if TIME_COLUMN not in cols:
        raise ValidationError(f"typical trajectory {p}: no time column {TIME_COLUMN!r}; found {cols}")
    has_q = [c for c in ORIENTATION_COLUMNS if c in cols]
    if has_q and len(has_q) < len(ORIENTATION_COLUMNS):
        missing = [c for c in ORIENTATION_COLUMNS if c not in cols]
        raise ValidationError(f"typical trajectory {p}: an orientation needs all four columns "
                              f"{', '.join(ORIENTATION_COLUMNS)}; missing {', '.join(missing)}")
    axes = tuple(c for c in cols if c != TIME_COLUMN and c not in ORIENTATION_COLUMNS)
    if not axes:
        raise ValidationError(f"typical trajectory {p}: no axis columns beside {TIME_COLUMN}")
    if len(df) > _MAX_TYPICAL_ROWS:
        raise ValidationError(f"typical trajectory {p}: {len(df):,} rows exceeds {_MAX_TYPICAL_ROWS:,}")
    units = [unit_of(a, f"typical trajectory {p}: axis") for a in axes]
    values = {}
    for c in cols:
        v = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
        if pd.api.types.is_bool_dtype(df[c]) or not np.all(np.isfinite(v)):
            row = int(np.flatnonzero(~np.isfinite(v))[0]) if not np.all(np.isfinite(v)) else 0
            raise ValidationError(f"typical trajectory {p}: column {c} has a missing or non-numeric value at {data_row(row)}")
        values[c] = v
    t = values[TIME_COLUMN]
    if len(t) >= 2 and not np.all(np.diff(t) > 0):
        row = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 1
        raise ValidationError(f"typical trajectory {p}: time {TIME_COLUMN} must increase strictly; it does not at {data_row(row)}")
    pos = np.column_stack([values[a] * u.to_si_factor for a, u in zip(axes, units)])
    quat = np.column_stack([values[c] for c in ORIENTATION_COLUMNS]) if has_q else None  # (T, 4) or None
    try:
        return Typical(t, pos, axes, quat)
    except ValidationError as exc:
        raise ValidationError(f"typical trajectory {p}: {str(exc).removeprefix('typical trajectory: ')}") from None


def _not_a_file(path: Path) -> str:
    """What is at ``path`` instead of a typical trajectory's CSV file, for the error."""
    if path.is_dir():
        return "is a folder, not a CSV file"
    if path.exists():
        return "is not a regular file (a CSV file is needed)"
    return "does not exist"


class FileTask(Task):
    """A :class:`~dmpmanifold.core.task.Task` defined by a task file (module docstring).

    Parameters
    ----------
    name : str
    meta_space, task_space : ParameterSpace
    typical : Typical
    landmarks : str or mapping
        The landmark rule (``"goal"``, ``"cylindrical"`` or a table with ``rule``).
    dmp_params : mapping, optional
    ignore_columns : list or tuple of str, optional
        Data columns that are neither meta nor task parameters (a string is refused: it is
        no list of names).
    description : str, optional
    """

    def __init__(self, name: str, meta_space: ParameterSpace, task_space: ParameterSpace, typical: Typical,
                 landmarks: str | Mapping[str, Any] = "goal", dmp_params: Mapping[str, Any] | None = None,
                 ignore_columns: tuple[str, ...] = (), description: str = "") -> None:
        if not isinstance(name, str) or not name.strip():
            raise ValidationError(f"task name must be a non-empty string, got {name!r}")
        clash = sorted(set(meta_space.names) & set(task_space.names))
        if clash:
            raise ValidationError(f"parameter(s) {clash} are both meta and task parameters")
        self.name = name
        self.meta_space = meta_space
        self.task_space = task_space
        self.typical = typical
        self.description = _check_description(description)
        self.ignore_columns = _check_ignore_columns(ignore_columns)
        self.dmp_params = _check_dmp(dict(dmp_params or {}))
        if typical.has_orientation and self.dmp_params.get("transform", "similarity") != "similarity":
            raise ValidationError("[dmp] transform = 'per_axis' cannot carry the typical orientation track "
                                  "(a per-axis scale has no rotation to turn it by); use 'similarity'")
        self.rule: LandmarkRule = make_rule(landmarks, meta_space, typical.axes, typical.start, typical.goal)

    def landmarks(self, meta_si: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.rule.landmarks(np.asarray(meta_si, dtype=np.float64))

    # ------------------------------------------------------------------ data
    def check_data(self, table: pd.DataFrame, source: str = "data") -> None:
        """Refuse a data table that does not match this task (missing or undeclared columns).

        Raises
        ------
        ValidationError
            A declared parameter missing from the data, or a data column declared nowhere.
        """
        declared = set(self.meta_space.names) | set(self.task_space.names)
        missing = [n for n in (*self.meta_space.names, *self.task_space.names) if n not in table.columns]
        if missing:
            raise ValidationError(f"{source}: missing column(s) {missing} that the task {self.name!r} declares; "
                                  f"found {[str(c) for c in table.columns]}{_missing_hint(missing, table.columns)}")
        extra = [str(c) for c in table.columns if str(c) not in declared and str(c) not in self.ignore_columns]
        if extra:
            raise ValidationError(f"{source}: column(s) {extra} are in neither [meta] nor [task] of task {self.name!r}; "
                                  "declare them, drop them, or list them in ignore_columns")

    # ------------------------------------------------------------------ files
    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> "FileTask":
        """Read a task file; relative paths in it are relative to the file.

        Raises
        ------
        ValidationError
            One line naming the file and the problem.
        """
        p = Path(path)
        if not p.is_file():
            raise ValidationError(f"task file {p} does not exist")
        try:
            # utf-8-sig: Windows editors (Notepad) save UTF-8 with a byte-order mark, which
            # tomllib reads as an "Invalid statement (at line 1, column 1)"
            doc = tomllib.loads(p.read_text(encoding="utf-8-sig"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ValidationError(f"task file {p} is not valid TOML: {exc}") from None
        except RecursionError:  # arrays nested past the parser's recursion limit: a traceback
            raise ValidationError(f"task file {p} is nested too deeply to be a task file") from None
        try:
            return cls._from_doc(doc, p.parent)
        except ValidationError as exc:
            raise ValidationError(f"task file {p}: {exc}") from None

    @classmethod
    def _from_doc(cls, doc: Mapping[str, Any], base: Path) -> "FileTask":
        unknown = sorted(set(doc) - _KEYS)
        if unknown:
            raise ValidationError(f"unknown key(s) {unknown}; allowed: {sorted(_KEYS)}")
        for key in ("name", "typical", "meta", "task"):
            if key not in doc:
                raise ValidationError(f"missing key {key!r}{_inside_section(doc, key)}")
        for key in ("meta", "task"):
            if not isinstance(doc[key], Mapping):
                raise ValidationError(f"[{key}] must be a table of name = [low, high]")
        if not isinstance(doc["typical"], str):
            raise ValidationError("typical must be the path of a CSV file")
        meta = _space(doc["meta"], "meta")
        task = _space(doc["task"], "task")
        where = base / doc["typical"]
        if not where.is_file():
            # the path as written first: Path("v") / "." is "v", which read like a garbled message
            raise ValidationError(f"typical = {doc['typical']!r} {_not_a_file(where)} ({where}; paths in a task "
                                  "file are relative to the task file)")
        typical = read_typical_csv(where)
        _check_dmp_fits(typical, doc.get("dmp", {}), where)
        _warn_typical_goal_units(typical, meta, where)
        dmp = doc.get("dmp", {})
        if not isinstance(dmp, Mapping):
            raise ValidationError("[dmp] must be a table")
        return cls(doc["name"], meta, task, typical, doc.get("landmarks", "goal"), dmp,
                   doc.get("ignore_columns", []), doc.get("description", ""))

    def to_record(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """The whole definition (JSON) and the typical trajectory (arrays) for a model bundle."""
        rec = {
            "source": "file",
            "name": self.name,
            "description": self.description,
            "meta": self.meta_space.to_record(),
            "task": self.task_space.to_record(),
            "landmarks": self.rule.to_record(),
            "axes": list(self.typical.axes),
            "dmp": dict(self.dmp_params),
            "ignore_columns": list(self.ignore_columns),
        }
        arrays = {"typical_times": np.asarray(self.typical.times), "typical_positions": np.asarray(self.typical.positions)}
        if self.typical.has_orientation:
            # only when present: a bundle of a task without orientation is byte-for-byte as before
            rec["orientation"] = list(ORIENTATION_COLUMNS)
            arrays["typical_orientation"] = np.asarray(self.typical.orientation)
        return rec, arrays

    @classmethod
    def from_record(cls, record: Mapping[str, Any], arrays: Mapping[str, np.ndarray], where: Any = "model") -> "FileTask":
        """Rebuild from :meth:`to_record`'s output; a malformed record is a ModelFileError.

        The orientation track is validated as a task file's is (unit quaternions, 3-D axes):
        an edited bundle with a non-unit quaternion is refused naming the sample.
        """
        try:
            landmarks = dict(record["landmarks"])
            if set(landmarks) == {"rule"}:
                landmarks = landmarks["rule"]
            with_q = "orientation" in record
            if with_q != ("typical_orientation" in arrays):
                raise ValueError("the record and the arrays disagree on whether the typical trajectory has an "
                                 "orientation track (field 'orientation', array 'typical_orientation')")
            if with_q and list(record["orientation"]) != list(ORIENTATION_COLUMNS):
                raise ValueError(f"field 'orientation' must be {list(ORIENTATION_COLUMNS)}, got {record['orientation']!r}")
            quat = np.asarray(arrays["typical_orientation"], float) if with_q else None
            typical = Typical(np.asarray(arrays["typical_times"], float), np.asarray(arrays["typical_positions"], float),
                              tuple(record["axes"]), quat)
            return cls(record["name"], ParameterSpace.from_record(record["meta"]), ParameterSpace.from_record(record["task"]), typical,
                       landmarks, record.get("dmp", {}), record.get("ignore_columns", []),
                       record.get("description", ""))
        except (KeyError, TypeError, ValueError, ValidationError) as exc:
            raise ModelFileError(f"{where}: the embedded task is malformed ({exc})") from None


def _what(value: Any) -> str:
    """``value`` for an error: its repr and, for a mistaken type, what it is (``'trial_nd' (a string)``)."""
    kind = {str: "a string", bool: "a boolean", int: "an integer", float: "a number", dict: "a table"}
    for t, word in kind.items():
        if type(value) is t:
            return f"{value!r} ({word})"
    return f"{value!r} (a {type(value).__name__})"


def _check_ignore_columns(value: Any) -> tuple[str, ...]:
    """``ignore_columns`` as a tuple of names; a string is refused, not read as its characters.

    ``tuple("trial_nd")`` is the eight one-letter names t, r, i, ...: the column meant went on
    being refused as undeclared, and an edited model bundle carried the letters silently.
    """
    must = 'ignore_columns must be a list of column names, e.g. ["trial_nd"]'
    if not isinstance(value, (list, tuple)):
        raise ValidationError(f"{must}; got {_what(value)}")
    bad = next((c for c in value if not isinstance(c, str)), None)
    if bad is not None:
        raise ValidationError(f"{must}; got {list(value)!r}, whose {_what(bad)} is no name")
    return tuple(value)


def _check_description(value: Any) -> str:
    """``description`` as given; anything but text is refused (``description = 5`` was kept as ``'5'``)."""
    if not isinstance(value, str):
        raise ValidationError(f"description must be text (a string in quotes), got {_what(value)}")
    return value


def _missing_hint(missing: list[str], columns: Any) -> str:
    """The likely cause of declared columns missing from a data table, for the error ("" if none seen).

    The plain "found [...]" list left the user to spot a semicolon-separated file (one column
    'a_m;b_m'), spaces around a name (' d_m', which the typical CSV's reader strips but the
    data's does not) or a parameter in another unit (phi_rad for phi_deg).
    """
    found = [str(c) for c in columns]
    hints = header_hints(missing, found)
    for name in missing:
        unit = unit_of(name).suffix
        base = name[: -len(unit)]
        for col in found:
            if col.strip() == name:
                continue  # header_hints named it
            if col == base:
                hints.append(f"{col} carries no unit: if it is in {unit[1:]}, name it {name}")
            elif _UNIT_SUFFIX.sub("", col) == base and col != name:
                hints.append(f"{col} is {base} in another unit: convert it to {unit[1:]} and name it {name}")
    return f" ({'; '.join(hints)})" if hints else ""


# a unit suffix, ours (UNITS) or one a measured file plausibly carries instead (R_mm, t_ms): a
# typo such as phi_dge is not "phi in another unit"
_UNIT_SUFFIX = re.compile("(" + "|".join(sorted(UNITS, key=len, reverse=True))
                          + r"|_(mm|cm|km|ms|us|min|h|in|ft|kmh))$")


def _inside_section(doc: Mapping[str, Any], key: str) -> str:
    """Why a top-level ``key`` is missing when a section holds it, for the error ("" if none does)."""
    for section in ("meta", "task", "dmp"):
        if isinstance(doc.get(section), Mapping) and key in doc[section]:
            return _AFTER_SECTION.format(key=key, section=section)
    return ""


# TOML puts every key after a [section] header into that section: a top-level key written at
# the end of the file (ignore_columns below [task], say) becomes a parameter of the section
_AFTER_SECTION = (" ({key} is read as part of [{section}] because it comes after the [{section}] header; "
                  "write the top-level keys before the first [section])")


def _space(table: Mapping[str, Any], section: str) -> ParameterSpace:
    if not table:
        raise ValidationError(f"[{section}] declares no parameter")
    for name, bounds in table.items():
        if name in _KEYS:
            raise ValidationError(f"[{section}] {name} = {bounds!r} is not a parameter"
                                  + _AFTER_SECTION.format(key=name, section=section))
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise ValidationError(f"[{section}] {name}: bounds must be [low, high], got {bounds!r}")
    try:
        return ParameterSpace(dict(table))
    except ValidationError as exc:
        raise ValidationError(f"[{section}] {exc}") from None


def _check_dmp_fits(typical: Typical, dmp: dict[str, Any], where: Path) -> None:
    """Refuse a typical trajectory the adapter's DMP cannot be fitted to, naming the file.

    ``fit`` never builds the DMP, ``adapt`` does (:class:`~dmpmanifold.core.adapter.TaskAdapter`):
    without this check a task file whose times are not uniformly sampled (a robot log with
    jitter, 30 Hz times rounded to milliseconds), or with fewer samples than ``n_basis``, gave
    a model that ``adapt`` could never use, refused there naming neither file, and with advice
    (``method='forcing'``) a task file cannot follow. Built as the adapter builds it, so the
    two cannot disagree; a bad ``[dmp]`` table is left to the FileTask's own check.
    """
    try:
        params = _check_dmp(dict(dmp))
    except (TypeError, ValueError):  # not a table, or a bad key: the FileTask's own check names it
        return
    try:
        TDMP(typical.times, typical.positions, **params)
    except ValidationError as exc:
        uneven = _uneven_step(typical.times) if str(exc).startswith("times must be uniformly sampled") else ""
        reason = uneven or str(exc).replace(", or use method='forcing')", ")")
        raise ValidationError(f"typical trajectory {where}: the DMP cannot be fitted to it: {reason}") from None


def _warn_typical_goal_units(typical: Typical, meta: ParameterSpace, where: Path) -> None:
    """Warn (UnitSlipWarning) when the typical's goal lies far outside a ``goal_<axis>`` bound
    and inside it in another unit: a typical CSV in mm beside goal bounds in m planned a reach
    from (200, 100) m to (1.0, 0.47) m, without a word (the typical's axes have no bounds)."""
    for p in meta:
        axis = p.name[len("goal_"):] if p.name.startswith("goal_") else ""
        if axis not in typical.axes:
            continue
        factor = unit_of(axis).to_si_factor / p.unit.to_si_factor
        x = float(typical.goal[typical.axes.index(axis)]) / unit_of(axis).to_si_factor  # in the axis's unit
        span = p.high - p.low
        if p.low - span <= x * factor <= p.high + span:
            continue  # near the bounds as written: no slip
        hint = target_slip_hint(p.name, x * factor, p.low - span, p.high + span, shown=axis, inside="near those bounds")
        if hint:
            warnings.warn(f"typical trajectory {where}: its goal {axis} = {x:g} lies far outside the bounds "
                          f"[{p.low:g}, {p.high:g}] of {p.name}{hint}. "
                          "If so, convert the typical trajectory's columns", UnitSlipWarning, stacklevel=4)


def _uneven_step(t: np.ndarray) -> str:
    """Where the sample step of ``t`` strays most from the mean step, for the error ("" if nowhere)."""
    steps = np.diff(t)
    dt = float(t[-1] - t[0]) / (len(t) - 1)
    i = int(np.argmax(np.abs(steps - dt)))
    if abs(steps[i] - dt) <= 1e-6 * dt:
        return ""
    return (f"{TIME_COLUMN} is not uniformly sampled (a constant step, which the fit needs): the step from "
            f"{data_row(i)} to the next ({t[i]:.9g} -> {t[i + 1]:.9g} s) is {steps[i]:.6g} s, the mean step {dt:.6g} s; "
            "resample the trajectory onto a uniform time grid")


def _check_dmp(d: dict[str, Any]) -> dict[str, Any]:
    unknown = sorted(set(d) - set(_DMP_KEYS))
    if unknown:
        raise ValidationError(f"[dmp] unknown key(s) {unknown}; allowed: {sorted(_DMP_KEYS)}")
    if "n_basis" in d and (isinstance(d["n_basis"], bool) or not isinstance(d["n_basis"], int) or not 1 <= d["n_basis"] <= 10_000):
        raise ValidationError(f"[dmp] n_basis must be an integer in 1 .. 10000, got {d['n_basis']!r}")
    if "transform" in d and d["transform"] not in ("similarity", "per_axis"):
        raise ValidationError(f"[dmp] transform must be 'similarity' or 'per_axis', got {d['transform']!r}")
    return d


def load_task(spec: str | os.PathLike) -> Task:
    """A task from a task file (``*.toml`` or any existing file) or by its registered name.

    ``dmpmanifold fit --task strike`` and ``--task my_task.toml`` both come through here.

    Raises
    ------
    ValidationError
        Neither a task file nor a registered task (the error names the known tasks).
    """
    text = os.fspath(spec)
    if is_task_file(text):
        return FileTask.from_toml(text)
    return get_task(text)


def is_task_file(spec: str | os.PathLike) -> bool:
    """Whether ``--task SPEC`` names a task file (``*.toml`` or any existing file), not a registered task."""
    path = Path(spec)
    return path.suffix.lower() == ".toml" or path.is_file()
