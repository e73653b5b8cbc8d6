"""Data-set files: CSV or Parquet with units in every column name, and a metadata record.

A CSV starts with one comment line holding the metadata as JSON::

    # dmpmanifold-dataset {"flight": "ballistic", "design": "factorial", ...}
    R_m,beta_deg,h_m,r_m,alpha_deg,release_time_s,...

Parquet files keep the same record in the schema metadata under ``dmpmanifold``.
A user's own measured throws need only the columns; the comment line is optional.

Reading validates (:func:`validate_table`, which every table consumer calls): required columns
present (a column with the right quantity in another unit, such as ``beta_rad`` or ``R_mm``, is
named in the error), numeric (not booleans), finite, plausible for its unit (a radius of 600
"metres" is refused as likely millimetres: see :data:`PLAUSIBLE_MAX`), and positive where the
physics demands it (:data:`POSITIVE_COLUMNS`). The metadata record must be a JSON object.
Columns named with a unit read back as float64 from CSV and Parquet alike (:func:`read_table`).
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd

from ..errors import ValidationError
from ..persistence import atomic_write_bytes, atomic_write_text

CSV_MAGIC = "# dmpmanifold-dataset "
TABLE_SUFFIXES: tuple[str, ...] = (".csv", ".parquet", ".pq")

PLAUSIBLE_MAX: dict[str, float] = {"_m": 50.0, "_deg": 360.0, "_s": 1e4, "_mps": 100.0, "_rad": 2 * np.pi}
"""Largest plausible |value| per unit suffix: a throw happens within a few metres of the robot,
so 50 "metres" is almost surely millimetres (and 400 "degrees" radians times something)."""

_QUANTITY = re.compile(r"^(?P<base>[A-Za-z]+?)(?:_(?P<unit>[A-Za-z]+))?$")


def write_table(df: pd.DataFrame, path: str | os.PathLike, metadata: Mapping[str, Any] | None = None) -> Path:
    """Write ``df`` as CSV or Parquet (by extension) atomically, with ``metadata``.

    Parameters
    ----------
    df : pandas.DataFrame
        The table (a NumPy array has no column names, hence no units: wrap it in a DataFrame).
    path : path-like
        Target file, ending in ``.csv``, ``.parquet`` or ``.pq``.
    metadata : mapping, optional
        The metadata record (JSON-serialisable).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ValidationError
        ``df`` is not a DataFrame, ``metadata`` is not a JSON-serialisable mapping, or the
        extension is unknown.
    """
    # checked first: an array would fail deep inside as "no attribute 'to_csv'"
    if not isinstance(df, pd.DataFrame):
        raise ValidationError(f"df must be a pandas DataFrame (columns named with units), got {type(df).__name__}")
    if metadata is not None and not isinstance(metadata, Mapping):
        raise ValidationError(f"metadata must be a mapping (a JSON object) or None, got {type(metadata).__name__}")
    target = Path(path)
    meta = dict(metadata or {})
    try:
        meta_text = json.dumps(meta, sort_keys=True)
    except (TypeError, ValueError) as exc:  # an array, a non-string key beside string ones, ...
        raise ValidationError(f"metadata cannot be written as JSON: {exc}") from None
    suffix = target.suffix.lower()
    if suffix == ".csv":
        # the reader drops everything after a '#' (comment="#", for the metadata line and a
        # user's notes) unless it is quoted: a text cell or name holding one lost the rest of
        # its row. Quoted numbers still read as numbers
        quoting = csv.QUOTE_NONNUMERIC if _holds_hash(df) else csv.QUOTE_MINIMAL
        # no float_format: pandas then writes each float64 as its shortest repr that reads back
        # to the same bits ("-0.0", "3.0", "0.1"), where "%.17g" wrote -0.0 and 3.0 as "-0" and
        # "3", which read back as integers (a column of whole numbers as int64, -0.0 as +0.0).
        # A narrower float is widened first: its own shortest repr ("0.1" for float32 0.1)
        # would read back as another float64
        narrow = {c: np.float64 for c, t in df.dtypes.items()
                  if isinstance(t, np.dtype) and t.kind == "f" and t.itemsize < 8}
        body = (df.astype(narrow) if narrow else df).to_csv(index=False, quoting=quoting)
        text = CSV_MAGIC + meta_text + "\n" + body
        return atomic_write_text(target, text)
    if suffix in (".parquet", ".pq"):
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(df, preserve_index=False)
        schema_meta = dict(table.schema.metadata or {})
        schema_meta[b"dmpmanifold"] = meta_text.encode()
        table = table.replace_schema_metadata(schema_meta)
        buf = io.BytesIO()
        pq.write_table(table, buf)
        return atomic_write_bytes(target, buf.getvalue())
    raise ValidationError(f"{target}: data files must end in .csv or .parquet, got {suffix or 'no extension'!r}")


def _holds_hash(df: pd.DataFrame) -> bool:
    """Whether a column name or a text cell of ``df`` holds '#' (which the CSV reader takes for a comment)."""
    if any("#" in str(c) for c in df.columns):
        return True
    for col in range(df.shape[1]):
        raw = df.iloc[:, col]
        if not (pd.api.types.is_numeric_dtype(raw) or pd.api.types.is_bool_dtype(raw)):
            if raw.map(lambda v: isinstance(v, str) and "#" in v).any():
                return True
    return False


def read_table(
    path: str | os.PathLike, required: Iterable[str] = (), positive: Iterable[str] = ()
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read and validate a data-set file; returns ``(table, metadata)``.

    ``required`` and ``positive`` are checked by :func:`validate_table`. A column named with a
    unit suffix (:data:`dmpmanifold.core.spaces.UNITS`: every parameter of a task's spaces)
    reads back as float64 from either format, also when a CSV holds only whole numbers in it
    (pandas parsed those as int64, where Parquet keeps the float64 the table was written with).
    A CSV written by :func:`write_table` reads back bit for bit (-0.0 included), and its text
    cells as written: ``"NA"``, ``"nan"`` or an empty cell in a text column stay strings
    (:func:`_text_as_written`); in a numeric column they are NaN, refused where required.

    Raises
    ------
    FileNotFoundError
        No such file, or the path is a folder or another non-regular file (said so).
    ValidationError
        Unknown format, unreadable content, missing or misnamed columns, non-numeric values,
        NaN/inf, or values implausible for the unit in the column's name.
    """
    source = Path(path)
    if not source.is_file():
        # the type stays FileNotFoundError (callers catch it), the message says what is there
        if source.is_dir():
            raise FileNotFoundError(f"data file {source} is a folder, not a file")
        if source.exists():
            raise FileNotFoundError(f"data file {source} is not a regular file")
        raise FileNotFoundError(f"data file {source} does not exist")
    suffix = source.suffix.lower()
    meta: dict[str, Any] = {}
    try:
        if suffix == ".csv":
            # utf-8-sig: an editor that saves with a byte-order mark (Excel, Notepad) put it
            # before the metadata line, which was then not recognised and silently dropped
            # (a map of attenuated throws was then checked with the ballistic flight)
            with source.open("r", encoding="utf-8-sig") as fh:
                first = fh.readline()
            if first.startswith(CSV_MAGIC):
                meta = json.loads(first[len(CSV_MAGIC):])
            df = read_csv_as_written(source, str(source), text_as_written=True)
        elif suffix in (".parquet", ".pq"):
            import pyarrow.parquet as pq

            # from the schema, before reading: pyarrow's reader fails on a repeated name with
            # a multi-line "Multiple matches for FieldRef.Name(d_m)"
            refuse_duplicate_columns(pq.read_schema(source).names, str(source))
            table = pq.read_table(source)
            raw = (table.schema.metadata or {}).get(b"dmpmanifold")
            meta = json.loads(raw) if raw else {}
            df = table.to_pandas()
        else:
            raise ValidationError(f"{source}: data files must end in .csv or .parquet")
    except (UnicodeDecodeError, json.JSONDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError,
            RecursionError, OSError) as exc:
        raise ValidationError(f"{source} cannot be read as a data set: {exc}") from None
    except Exception as exc:  # pyarrow raises its own error types for corrupt files
        if type(exc).__module__.startswith("pyarrow"):
            raise ValidationError(f"{source} cannot be read as Parquet: {exc}") from None
        raise
    if not isinstance(meta, dict):
        raise ValidationError(
            f"{source}: the dataset metadata must be a JSON object ({{...}}), got {type(meta).__name__}"
        )
    df = _unit_columns_as_float(df)
    validate_table(df, required, source=str(source), positive=positive)
    return df, meta


UNIT_SUFFIXES: tuple[str, ...] = ("_m", "_s", "_mps", "_rad", "_deg", "_nd")
"""The unit suffixes of quantity columns: the keys of :data:`dmpmanifold.core.spaces.UNITS`,
which gives their meaning. Spelled here because core imports this module, not the other way
(tests/test_table_float_columns.py checks the two agree)."""


def _unit_columns_as_float(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with its integer columns named with a unit suffix (``psi_deg``, ``count_nd``) as float64.

    A CSV keeps no type: a column of whole numbers (``--q 25 5`` gives psi_deg -30, -15, 0,
    15, 30) parsed as int64 where the Parquet file of the same table kept float64, so the two
    files of one data set read back as different tables. A quantity is a real number
    (:mod:`dmpmanifold.core.spaces`), whatever its text looks like; other columns (a member's
    name, a user's run counter without a unit) are left as read.
    """
    whole = [c for c in df.columns
             if _is_unit_column(c) and isinstance(df[c], pd.Series) and isinstance(df[c].dtype, np.dtype)
             and df[c].dtype.kind in "iu"]
    if not whole:
        return df
    return df.astype({c: np.float64 for c in whole})


def read_csv_as_written(path: str | os.PathLike, source: str, *, strip_names: bool = False,
                        text_as_written: bool = False) -> pd.DataFrame:
    """``pd.read_csv(path, comment="#")``, its header checked as the file writes it.

    pandas renames a repeated header name (``d_m, d_m`` -> ``d_m, d_m.1``) and names an empty
    one ``Unnamed: k``: the errors would then name columns the user never wrote. So the names
    as written (:func:`csv_header`) are checked instead: a repeated one is refused
    (:func:`refuse_duplicate_columns`), a column with neither name nor values (a trailing
    comma) dropped (:func:`drop_unnamed_empty_columns`). The one reading of a CSV's header
    for a data set (:func:`read_table`) and a typical trajectory
    (:func:`dmpmanifold.core.file_task.read_typical_csv`).

    Parameters
    ----------
    path : path-like
        The CSV file.
    source : str
        What the file is, leading the errors (``"typical trajectory t.csv"``).
    strip_names : bool
        Compare the names without surrounding spaces (``x_m`` and `` x_m`` are then one name
        twice), for a reader that strips them.
    text_as_written : bool
        Give a text column's cells as written (:func:`_text_as_written`): ``"NA"``, ``"nan"``
        or an empty cell beside other text stay strings, where pandas reads them as missing.

    Returns
    -------
    pandas.DataFrame
        The table, its columns as pandas named them (unstripped).

    Raises
    ------
    ValidationError
        A name repeated in the header, or a column without a name that holds values.
    pandas.errors.ParserError, pandas.errors.EmptyDataError, UnicodeDecodeError, OSError
        The file cannot be read as CSV (left to the caller, which names the file its way).
    """
    df = pd.read_csv(path, comment="#")
    if text_as_written:
        df = _text_as_written(path, df)
    header = csv_header(path, df.columns)
    if strip_names:
        header = [name.strip() for name in header]
    refuse_duplicate_columns(header, source)
    return drop_unnamed_empty_columns(df, header, source)


def _is_unit_column(name: Any) -> bool:
    return isinstance(name, str) and any(name.endswith(u) and len(name) > len(u) for u in UNIT_SUFFIXES)


def _text_as_written(path: str | os.PathLike, df: pd.DataFrame) -> pd.DataFrame:
    """``df`` (``pd.read_csv(path, comment="#")``) with its text columns' cells as the file holds them.

    pandas reads ``""``, ``"NA"``, ``"nan"``, ``"None"``, ... as missing in every column, so a
    member named ``"NA"`` or an empty note beside others came back as NaN. Numbers keep
    pandas' reading (a missing or ``nan`` cell in a numeric column is NaN, which
    :func:`validate_table` then names). A column is text when pandas read it as strings, or
    read it as all missing although a cell holds text (``"NA"``) and its name has no unit
    suffix (a quantity's column of ``"nan"`` stays NaN). A column of empty cells only stays
    missing: nothing was written in it. Text that reads as a number (``"1"``) is a number, as
    before.
    """
    candidates = [i for i in range(df.shape[1])
                  if pd.api.types.is_string_dtype(df.iloc[:, i]) or
                  (not _is_unit_column(df.columns[i]) and df.iloc[:, i].isna().all())]
    if not candidates:
        return df  # an all-numeric file (the usual data set) is read once
    # the same parser and comment handling, every cell kept as its text: the same shape
    raw = pd.read_csv(path, comment="#", dtype=str, keep_default_na=False, na_filter=False)
    if raw.shape != df.shape:
        return df
    out = df.copy()
    for i in candidates:
        cells = raw.iloc[:, i]
        if (cells != "").any():
            out.isetitem(i, cells)
    return out


# a name pandas made of a repeated header name: "d_m.1" for the second "d_m"
_MANGLED = re.compile(r"^(?P<base>.*)\.(?P<k>[0-9]+)$")


def csv_header(path: str | os.PathLike, parsed: Iterable[Any]) -> list[str]:
    """The header names of a CSV as written, given the columns ``pd.read_csv(path, comment="#")`` made.

    ``read_csv`` renames a repeated name (``d_m, d_m`` -> ``d_m, d_m.1``) and cannot be told
    not to. Only when a parsed name looks renamed (``X.k`` beside ``X``) is the header line read
    again as a row of text (same parser, same comment handling), so an ordinary file costs no
    second read.

    Parameters
    ----------
    path : path-like
        The CSV file.
    parsed : iterable
        The columns of the DataFrame read from it.

    Returns
    -------
    list of str
        The names in the file's order.
    """
    names = [str(c) for c in parsed]
    present = set(names)
    if not any(((m := _MANGLED.match(c)) and m.group("base") in present) or _UNNAMED.match(c) for c in names):
        return names
    row = pd.read_csv(path, comment="#", header=None, nrows=1, dtype=str, keep_default_na=False, na_filter=False)
    return [str(v) for v in row.iloc[0].tolist()] if len(row) else names


def drop_unnamed_empty_columns(df: pd.DataFrame, header: list[str], source: str) -> pd.DataFrame:
    """``df`` without the columns that have neither a name nor a value (a trailing comma).

    ``header`` is the names as written (:func:`csv_header`). A comma at the end of every line,
    as spreadsheets export, makes a column pandas calls ``Unnamed: k``, which the errors then
    named although the file holds no such name; it carries nothing, so it is dropped.

    Raises
    ------
    ValidationError
        A column without a name that holds values (which quantity is it?).
    """
    unnamed = [i for i, name in enumerate(header) if not str(name).strip()]
    if not unnamed or len(header) != df.shape[1]:
        return df
    with_values = [i + 1 for i in unnamed if df.iloc[:, i].notna().any()]
    if with_values:
        raise ValidationError(f"{source}: column {with_values[0]} has values but no name in the header; name it "
                              "(with its unit, as the other columns)")
    return df.drop(columns=[df.columns[i] for i in unnamed])


# what pandas names a column whose header cell is empty
_UNNAMED = re.compile(r"^Unnamed: [0-9]+$")


def refuse_duplicate_columns(names: Iterable[Any], source: str) -> None:
    """Refuse a header that names a column more than once, naming it as written.

    A repeated name is ambiguous (which of the two is the measurement?), and readers rename or
    reject it in their own words. Empty names are left to the reader (pandas calls them
    ``Unnamed: k``; the column checks then name them).

    Raises
    ------
    ValidationError
        ``"<source>: column d_m appears 2 times in the header (positions 3 and 5); name each
        column once"``.
    """
    seen: dict[str, list[int]] = {}
    for i, name in enumerate(names, start=1):
        if str(name).strip():
            seen.setdefault(str(name), []).append(i)
    for name, where in seen.items():
        if len(where) > 1:
            positions = ", ".join(map(str, where[:-1])) + f" and {where[-1]}"
            raise ValidationError(f"{source}: column {name} appears {len(where)} times in the header (positions "
                                  f"{positions}); name each column once")


def _ordinal(n: int) -> str:
    """``n`` as an English ordinal: 1st, 2nd, 3rd, 4th, 11th, 12th, 13th, 21st."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def data_row(i: int) -> str:
    """A table's row at 0-based position ``i`` as an error names it to a user: ``"data row 4
    (the 4th after the header)"`` for ``i`` 3.

    Rows count from 1, the first after the header, as a user opening the file counts them
    (a 0-based "row 3" read as the third; it was the fourth). Not a line number: the readers
    skip comment lines (``comment="#"``: the metadata line above the header) and blank
    lines, and a Parquet file has no lines.
    """
    n = int(i) + 1
    return f"data row {n} (the {_ordinal(n)} after the header)"


def validate_table(df: pd.DataFrame, required: Iterable[str] = (), source: str = "table",
                   positive: Iterable[str] = ()) -> None:
    """Check the columns and values of a task/meta table; raise :class:`ValidationError`.

    The one check of a table's meaning, for files (:func:`read_table`) and for tables passed
    in memory alike: every ``required`` column present, numeric and not boolean, finite,
    within :data:`PLAUSIBLE_MAX` for its unit suffix, and > 0 if named in ``positive`` (a task's
    lengths that are positive by construction, such as the throw's radii).
    The error names the column and the first offending row (:func:`data_row`: from 1, after
    the header).
    """
    if not isinstance(df, pd.DataFrame):
        raise ValidationError(f"{source}: expected a pandas DataFrame, got {type(df).__name__}")
    required = list(required)
    positive = frozenset(positive)
    missing = [c for c in required if c not in df.columns]
    if missing:
        hints = header_hints(missing, df.columns) + [_misnamed_hint(c, df.columns) for c in missing]
        detail = "; ".join(h for h in hints if h)
        raise ValidationError(
            f"{source}: missing column(s) {missing}" + (f" ({detail})" if detail else "")
            + f"; found {list(df.columns)}"
        )
    if len(df) == 0:
        raise ValidationError(f"{source}: has no rows")
    for col in required:
        if isinstance(df[col], pd.DataFrame):
            raise ValidationError(f"{source}: column {col} appears more than once")
        raw = df[col]
        # pd.to_numeric turns True into 1 (metre): a boolean is never a measurement
        if pd.api.types.is_bool_dtype(raw):
            raise ValidationError(f"{source}: column {col} holds booleans ({raw.iloc[0]} at {data_row(0)}), not numbers")
        if raw.dtype == object:
            is_bool = raw.map(lambda v: isinstance(v, (bool, np.bool_))).to_numpy(dtype=bool)
            if is_bool.any():
                row = int(np.flatnonzero(is_bool)[0])
                raise ValidationError(f"{source}: column {col} holds a boolean ({raw.iloc[row]}) at {data_row(row)}, not a number")
        if pd.api.types.is_complex_dtype(raw):
            raise ValidationError(f"{source}: column {col} holds complex numbers")
        values = pd.to_numeric(raw, errors="coerce")
        if values.isna().any():
            row = int(np.flatnonzero(values.isna().to_numpy())[0])
            raise ValidationError(f"{source}: column {col} has a missing or non-numeric value at {data_row(row)}")
        arr = values.to_numpy(dtype=float)
        if not np.all(np.isfinite(arr)):
            row = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise ValidationError(f"{source}: column {col} has an infinite value at {data_row(row)}")
        for suffix, limit in PLAUSIBLE_MAX.items():
            if col.endswith(suffix) and np.max(np.abs(arr)) > limit:
                raise ValidationError(
                    f"{source}: column {col} has |value| up to {np.max(np.abs(arr)):g}, implausible in "
                    f"{suffix[1:]} (limit {limit:g}); is it in another unit?"
                )
        if col in positive and np.any(arr <= 0):
            row = int(np.flatnonzero(arr <= 0)[0])
            raise ValidationError(f"{source}: column {col} must be > 0 (a length), got {arr[row]:g} at {data_row(row)}")


def header_hints(missing: Iterable[str], columns: Iterable[Any]) -> list[str]:
    """Why a header hides columns it seems to hold: another separator, or spaces around names.

    The one reading of these two causes for a throw table (:func:`validate_table`) and a file
    task's data (:meth:`dmpmanifold.core.file_task.FileTask.check_data`): the plain "missing
    column(s) [...]; found [...]" left the user to spot the single column ``'R_m;beta_deg;...'``
    that a ';'-separated file (a spreadsheet in a comma-decimal locale) reads as, or the
    ``'r_m '`` that a space after a comma makes.

    Parameters
    ----------
    missing : iterable of str
        The required names not among ``columns``.
    columns : iterable
        The table's columns as read.

    Returns
    -------
    list of str
        The hints, [] if neither cause is seen; the separator's alone when the header is one
        column (every name is then inside it).
    """
    found = [str(c) for c in columns]
    if len(found) == 1 and (sep := next((c for c in ";\t|" if c in found[0]), None)):
        return [f"the header is one column: is the file separated by {sep!r}? a data CSV is comma-separated"]
    return [f"{col!r} has spaces around its name" for name in missing for col in found
            if col != name and col.strip() == name]


def _misnamed_hint(wanted: str, columns: Iterable[str]) -> str:
    base = wanted.rsplit("_", 1)[0]
    for col in columns:
        m = _QUANTITY.match(str(col))
        if m and m.group("base") == base and str(col) != wanted:
            return f"{wanted} expected but found {col}: convert it to {wanted.rsplit('_', 1)[1]} and rename it"
    return ""
