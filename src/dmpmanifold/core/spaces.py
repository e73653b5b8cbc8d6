"""Named parameters whose unit is the suffix of their name, and spaces of them.

Units live here and nowhere else: a table, a file or a flag holds a value in the unit its
name says (``phi_deg`` in degrees); code works in SI and radians, and converts only through
:class:`Parameter` / :class:`ParameterSpace`.

========  ==========  ================  ===================================================
suffix    kind        SI factor         error measure (paper Eq. 7-8)
========  ==========  ================  ===================================================
``_m``    length      1                 mean relative error and MAE
``_s``    time        1                 mean relative error and MAE
``_mps``  speed       1                 mean relative error and MAE
``_rad``  angle       1                 MAE (a relative error of an angle near 0 is
``_deg``  angle       pi / 180           meaningless)
``_nd``   unitless    1                 MAE ("no dimension": counts, ratios, coefficients)
========  ==========  ================  ===================================================
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from .._validation import as_float_array, distinct_numbers
from ..data.tables import data_row
from ..errors import UnitSlipWarning, ValidationError

__all__ = ["UNITS", "Unit", "unit_of", "Parameter", "ParameterSpace", "unit_slip", "warn_unit_slip"]


@dataclass(frozen=True)
class Unit:
    """A unit suffix: its physical kind, the factor to SI, and the error measure it gets."""

    suffix: str
    kind: str
    to_si_factor: float
    metric: str  # "relative" (Eq. 8 + MAE) or "mae" (Eq. 7)
    si_suffix: str = ""  # the suffix of the same value in SI; "" for a unit that is SI already

    def si_name(self, name: str) -> str:
        """``name`` (ending in this suffix) with the suffix of its SI value: ``beta_deg`` ->
        ``beta_rad``; a name already in SI is returned as it is."""
        return name[: -len(self.suffix)] + self.si_suffix if self.si_suffix else name


UNITS: dict[str, Unit] = {
    "_m": Unit("_m", "length", 1.0, "relative"),
    "_s": Unit("_s", "time", 1.0, "relative"),
    "_mps": Unit("_mps", "speed", 1.0, "relative"),
    "_rad": Unit("_rad", "angle", 1.0, "mae"),
    "_deg": Unit("_deg", "angle", math.pi / 180.0, "mae", si_suffix="_rad"),
    "_nd": Unit("_nd", "unitless", 1.0, "mae"),
}
"""Known unit suffixes (see the module table)."""

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def unit_of(name: str, what: str = "parameter") -> Unit:
    """The :class:`Unit` of ``name`` from its suffix; a name without one is refused.

    Raises
    ------
    ValidationError
        Naming ``name`` and the suffixes allowed.
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValidationError(f"{what} name {name!r} must be letters, digits and '_' (starting with a letter)")
    # longest suffix first, so that '_mps' is not read as some '..._s'
    for suffix in sorted(UNITS, key=len, reverse=True):
        if name.endswith(suffix) and len(name) > len(suffix):
            return UNITS[suffix]
    raise ValidationError(
        f"{what} {name!r} has no unit suffix; end its name in one of {', '.join(UNITS)} "
        "(_nd for a unitless value)"
    )


#: The units a column is plausibly written in instead of its name's, per suffix: (that unit,
#: the factor from it to the name's unit). Degrees <-> radians and the metric prefixes a
#: measured file carries (mm, cm, ms).
COLUMN_SLIPS: dict[str, tuple[tuple[str, float], ...]] = {
    "_deg": (("radians", 180.0 / math.pi),),
    "_rad": (("degrees", math.pi / 180.0),),
    "_m": (("mm", 1e-3), ("cm", 1e-2)),
    "_s": (("ms", 1e-3),),
}
# a slip is named only when the converted values lie in the declared range (this share of its
# span beyond either bound allowed: rounding, a range declared a little tight) and fill at
# least SLIP_FILL of it. Converted by x57.3 and filling a quarter of the range, the values as
# written span 0.4-2 % of it: a data set that small is a unit slip far more often than a
# study of a fraction of a degree, and both are told apart by the user, not here (a warning)
_SLIP_MARGIN = 0.05
_SLIP_FILL = 0.25


def unit_slip(name: str, values: Any, low: float, high: float) -> tuple[str, float, float] | None:
    """The unit ``values`` (a column named ``name``, declared in ``[low, high]``) are likely in, if not the name's.

    A clear signal only: converted from that unit (:data:`COLUMN_SLIPS`) the values lie in
    the declared range (within 5 % of its span) and fill at least a quarter of it; radians
    are named only for values all within +-2 pi. Values that fill the range as written are
    never a slip.

    Parameters
    ----------
    name : str
        The column, with its unit suffix.
    values : array_like
        Its finite values, in the unit the name says.
    low, high : float
        The declared range, in that unit.

    Returns
    -------
    (unit, converted_low, converted_high) or None
        The likely unit and the values' range converted to the name's unit.
    """
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size == 0 or not np.all(np.isfinite(v)) or not high > low:
        return None
    span = high - low
    margin = _SLIP_MARGIN * span
    for suffix, slips in COLUMN_SLIPS.items():
        if not name.endswith(suffix) or name.endswith("_mps"):
            continue
        for unit, factor in slips:
            if unit == "radians" and np.max(np.abs(v)) > 2 * math.pi:
                continue
            c_lo, c_hi = float(np.min(v)) * factor, float(np.max(v)) * factor
            if c_lo >= low - margin and c_hi <= high + margin and c_hi - c_lo >= _SLIP_FILL * span:
                return unit, c_lo, c_hi
    return None


def unit_slip_text(name: str, unit: str, c_lo: float, c_hi: float) -> str:
    """What a refusal or warning says of a column likely in ``unit``: ``"is it in radians?
    In degrees its values would span -45 .. 45"``."""
    suffix = unit_of(name).suffix
    shown = {"_deg": "degrees", "_rad": "radians"}.get(suffix, suffix[1:])
    return f"is {name} in {unit}? In {shown} its values would span {c_lo:.4g} .. {c_hi:.4g}"


_UNIT_WORD = {"radians": "rad", "degrees": "deg"}  # COLUMN_SLIPS' unit names as a value's unit


def target_slip_hint(name: str, value: float, low: float, high: float, *, radians_asked: bool = False,
                     shown: str | None = None, inside: str = "inside the range") -> str:
    """What a target refused outside ``[low, high]`` is in another unit when it then lies inside
    (``""`` if in none): ``"; is r_m in mm? 1000 mm is 1 m, inside the range"``.

    The units of :data:`COLUMN_SLIPS`; with ``radians_asked`` (an API that takes the angle in
    radians, as ``Adapter.plan(alpha_rad=...)``) also degrees given for radians, for a
    ``_deg`` target: ``alpha_rad=20`` is 1146 deg, 20 deg is inside. ``shown`` is what the
    question calls the value (default ``name``), ``inside`` where the converted value lies
    (``"inside the box"``).
    """
    try:
        suffix = unit_of(name).suffix
    except ValidationError:
        return ""
    x = float(value)
    for unit, factor in COLUMN_SLIPS.get(suffix, ()):
        if low <= x * factor <= high:
            return (f"; is {shown or name} in {unit}? {x:g} {_UNIT_WORD.get(unit, unit)} is {x * factor:.4g} "
                    f"{suffix[1:]}, {inside}")
    if radians_asked and suffix == "_deg" and low <= x * math.pi / 180.0 <= high:
        typed = x * math.pi / 180.0
        rad_name = name[: -len(suffix)] + "_rad"
        return (f"; were degrees given for {rad_name}? {rad_name} = {typed:.4g} is {x:.4g} deg; {typed:.4g} deg is "
                f"{inside}")
    return ""


def warn_unit_slip(name: str, values: Any, low: float, high: float, source: str, range_text: str = "its range",
                   slip: tuple[str, float, float] | None = None) -> None:
    """Warn (:class:`~dmpmanifold.errors.UnitSlipWarning`) when column ``name`` of ``source`` is
    likely in another unit (:func:`unit_slip` against ``[low, high]``, or the ``slip`` it found).

    ``range_text`` says what the range is (``"the paper's region"``) when it is no declared bound.
    """
    found = slip if slip is not None else unit_slip(name, values, low, high)
    if found is None:
        return
    v = np.asarray(values, dtype=float)
    warnings.warn(f"{source}: column {name} spans only {np.min(v):.4g} .. {np.max(v):.4g} of {range_text} "
                  f"[{low:g}, {high:g}]; {unit_slip_text(name, *found)}. "
                  "If so, convert the column; if the values are right, ignore this",
                  UnitSlipWarning, stacklevel=3)


@dataclass(frozen=True)
class Parameter:
    """One named, bounded parameter; the unit is the suffix of its name.

    Parameters
    ----------
    name : str
        With its unit suffix, e.g. ``"phi_deg"`` (see :data:`UNITS`).
    low, high : float
        Finite bounds in the name's unit, ``low < high``.
    """

    name: str
    low: float
    high: float

    def __post_init__(self) -> None:
        unit_of(self.name)
        for attr in ("low", "high"):
            v = getattr(self, attr)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValidationError(f"parameter {self.name}: bound {attr} must be a number, got {v!r}")
            if not math.isfinite(float(v)):
                raise ValidationError(f"parameter {self.name}: bound {attr} must be finite, got {v!r}")
            object.__setattr__(self, attr, float(v))
        if not self.low < self.high:
            raise ValidationError(
                f"parameter {self.name}: bounds must be [low, high] with low < high, got [{self.low:g}, {self.high:g}]"
            )

    @property
    def unit(self) -> Unit:
        """The unit from the name's suffix."""
        return unit_of(self.name)

    @property
    def kind(self) -> str:
        """``"length"``, ``"time"``, ``"speed"``, ``"angle"`` or ``"unitless"``."""
        return self.unit.kind

    def to_si(self, value: Any) -> np.ndarray:
        """Values in the name's unit -> SI / radians (real numbers: a bool or a string is refused)."""
        return _reals(value, self.name) * self.unit.to_si_factor

    def from_si(self, value: Any) -> np.ndarray:
        """SI / radians -> values in the name's unit (real numbers, as :meth:`to_si`); a value
        inside the bounds in SI (``low`` and ``high`` times the SI factor) is inside them here,
        the bounds' own SI values giving the bounds exactly."""
        factor = self.unit.to_si_factor
        v = _reals(value, self.name)
        return v / factor if factor == 1.0 else _from_si(v, factor, self.low, self.high)

    def contains(self, value: Any) -> np.ndarray:
        """Whether each value (name's unit) lies in ``[low, high]`` (real numbers, as :meth:`to_si`)."""
        v = _reals(value, self.name)
        return (v >= self.low) & (v <= self.high)


def _from_si(arr: np.ndarray, factor: Any, low: Any, high: Any) -> np.ndarray:
    """``arr / factor`` with the SI box kept: a value lies in ``[low, high]`` exactly when it lies
    in ``[low * factor, high * factor]`` (what :meth:`ParameterSpace.to_si` makes of the
    bounds), and ``low * factor`` is ``low`` exactly (the same for ``high``).

    Dividing rounds: 29 deg came back from radians as 29.000000000000004, beyond a bound of 29,
    and -30 as -29.999999999999996, so a design's corner row run and written back in degrees
    was refused by the bounds check of its own space. A value moves by at most an ulp.
    """
    out = arr / factor
    lo_si, hi_si = low * factor, high * factor
    below, above = arr < lo_si, arr > hi_si
    out = np.where(~below & ((out < low) | (arr == lo_si)), low, out)
    out = np.where(~above & ((out > high) | (arr == hi_si)), high, out)
    out = np.where(below & (out >= low), np.nextafter(low, -np.inf), out)
    return np.where(above & (out <= high), np.nextafter(high, np.inf), out)


def _reals(values: Any, name: str) -> np.ndarray:
    """``values`` as a float64 array: as given when it is one (what the library builds, on a
    plan's path), else checked for real numbers (:func:`as_float_array`: a bool or a string is
    refused, not cast as ``np.asarray(values, float)`` did); NaN passes (an outcome may be missing)."""
    if type(values) is np.ndarray and values.dtype == np.float64:
        return values
    return as_float_array(values, name, allow_nonfinite=True)


class ParameterSpace:
    """An ordered set of :class:`Parameter` (a box); tables hold its values by name.

    Parameters
    ----------
    parameters : sequence of Parameter or mapping name -> (low, high)
    """

    def __init__(self, parameters: Sequence[Parameter] | Mapping[str, Sequence[float]]) -> None:
        if isinstance(parameters, Mapping):
            params = []
            for name, b in parameters.items():
                if isinstance(b, (str, bytes)) or not hasattr(b, "__len__") or len(b) != 2:
                    raise ValidationError(f"parameter {name}: bounds must be a pair [low, high], got {b!r}")
                params.append(Parameter(str(name), b[0], b[1]))
        else:
            params = list(parameters)
        if not params:
            raise ValidationError("a parameter space needs at least one parameter")
        for p in params:
            if not isinstance(p, Parameter):
                raise ValidationError(f"expected Parameter objects, got {type(p).__name__}")
        names = [p.name for p in params]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValidationError(f"parameter(s) {dup} appear more than once")
        self.parameters: tuple[Parameter, ...] = tuple(params)
        # derived once: a plan converts units several times, and each Parameter.unit parses
        # the name's suffix again (the space is not changed after construction)
        self._names = tuple(p.name for p in self.parameters)
        self._low = np.array([p.low for p in self.parameters])
        self._high = np.array([p.high for p in self.parameters])
        self._factors = np.array([p.unit.to_si_factor for p in self.parameters])
        self._scaled = bool(np.any(self._factors != 1.0))

    # ----------------------------------------------------------------- description
    @property
    def names(self) -> tuple[str, ...]:
        return self._names

    @property
    def si_names(self) -> tuple[str, ...]:
        """The names of the values in SI (what ``to_si`` returns): ``beta_deg`` is ``beta_rad``."""
        return tuple(p.unit.si_name(p.name) for p in self.parameters)

    @property
    def low(self) -> np.ndarray:
        """Lower bounds in the names' units, (d,)."""
        return self._low.copy()

    @property
    def high(self) -> np.ndarray:
        """Upper bounds in the names' units, (d,)."""
        return self._high.copy()

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(p.kind for p in self.parameters)

    @property
    def factors(self) -> np.ndarray:
        """Table unit -> SI factor per parameter, (d,)."""
        return self._factors.copy()

    def __len__(self) -> int:
        return len(self.parameters)

    def __iter__(self):
        return iter(self.parameters)

    def __getitem__(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise ValidationError(f"unknown parameter {name!r}; known: {', '.join(self.names)}")

    def __repr__(self) -> str:
        inner = ", ".join(f"{p.name}=[{p.low:g}, {p.high:g}]" for p in self.parameters)
        return f"ParameterSpace({inner})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ParameterSpace) and self.parameters == other.parameters

    # ----------------------------------------------------------------- values
    def rows(self, values: Any, name: str = "X") -> np.ndarray:
        """Rows of this space's parameters (table units) from a caller, checked -> (n, d) float64.

        Each value must be a real, finite number: booleans (which ``np.asarray(X, float)``
        makes 1.0), strings, complex numbers and other objects are refused, not cast. One
        row may be given as a (d,) vector; (0, d) and ``[]`` are no rows. A DataFrame is read by column
        name (:meth:`check`), not by position.

        Raises
        ------
        ValidationError
            A value that is not a real, finite number; more than two dimensions; not one
            column per parameter -- each naming ``name`` (and the parameters).
        """
        if isinstance(values, pd.DataFrame):  # by name, its columns checked
            return self.check(values, name)
        A = as_float_array(values, name, ndim=(1, 2))
        # [] is no rows, as (0, d) is (atleast_2d would make it one row of no columns)
        A = np.empty((0, len(self))) if A.size == 0 and A.ndim == 1 else np.atleast_2d(A)  # (n, d)
        return self._one_column_each(A, name)

    def _one_column_each(self, A: np.ndarray, name: str) -> np.ndarray:
        """``A`` if it is (n, d), one column per parameter; else a ValidationError naming ``name``."""
        if A.ndim != 2 or A.shape[1] != len(self):
            raise ValidationError(f"{name} must have {len(self)} columns ({', '.join(self.names)}), got shape {A.shape}")
        return A

    def _matrix(self, values: Any, what: str) -> np.ndarray:
        # lean for what the library builds itself (a float64 array: to_si and contains on a
        # plan's path); anything else -- a caller's list -- is checked for real numbers, as
        # np.asarray(values, float) made True 1.0 and "0.5" 0.5 (NaN passes, as it did: an
        # outcome may be missing). A caller's rows to plan go through rows()
        if isinstance(values, pd.DataFrame):
            return self.check(values, source=what)
        if isinstance(values, Mapping):
            return self.values_from_mapping(values, what)[None, :]
        arr = _reals(values, what)
        return self._one_column_each(arr[None, :] if arr.ndim == 1 else arr, what)

    def to_si(self, values: Any) -> np.ndarray:
        """Table-unit values (DataFrame by name, mapping, or array in :attr:`names` order) -> SI, (n, d)."""
        return self._matrix(values, "values") * self._factors

    def from_si(self, values_si: Any) -> np.ndarray:
        """SI array (n, d) or (d,) -> the names' units, same shape (real numbers, as :meth:`to_si`).

        A value inside the box in SI (the bounds times :attr:`factors`, as :meth:`to_si` maps
        them) is inside it in the names' units, a bound's SI value giving the bound exactly.
        """
        arr = _reals(values_si, "SI values")
        if arr.shape[-1:] != (len(self),):
            raise ValidationError(f"SI values must end in {len(self)} columns, got shape {arr.shape}")
        # a space all in SI units (most) divides by ones: nothing rounds, nothing to keep
        return _from_si(arr, self._factors, self._low, self._high) if self._scaled else arr / self._factors

    def contains(self, values: Any) -> np.ndarray:
        """(n,) bool: each row (table units) inside the box."""
        X = self._matrix(values, "values")
        return np.all((X >= self.low) & (X <= self.high), axis=1)

    def as_dict(self, row: Any) -> dict[str, float]:
        """One row (names' units, (d,)) as ``{name: value}``."""
        r = np.asarray(row, dtype=np.float64).reshape(-1)
        return {n: float(v) for n, v in zip(self._names, r)}

    def values_from_mapping(self, values: Mapping[str, Any], what: str = "target") -> np.ndarray:
        """``{name: value}`` holding every parameter exactly once -> (d,) in the names' units.

        Raises
        ------
        ValidationError
            An unknown name (listing the known ones), a missing one, or a value that is not a
            finite real number.
        """
        unknown = [k for k in values if k not in self.names]
        if unknown:
            raise ValidationError(f"{what}: unknown parameter(s) {unknown}; expected {', '.join(self.names)}")
        missing = [n for n in self.names if n not in values]
        if missing:
            raise ValidationError(f"{what}: missing parameter(s) {missing}; expected {', '.join(self.names)}")
        out = np.empty(len(self))
        for j, n in enumerate(self.names):
            v = values[n]
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValidationError(f"{what}: {n} must be a real number, got {v!r}")
            if not math.isfinite(float(v)):
                raise ValidationError(f"{what}: {n} must be finite, got {v!r}")
            out[j] = float(v)
        return out

    def check(self, table: pd.DataFrame, source: str = "table", *, bounds: bool = False) -> np.ndarray:
        """Validate ``table``'s columns of this space; returns them as (n, d) in table units.

        Parameters
        ----------
        table : DataFrame
        source : str
            Named in errors (a file name).
        bounds : bool
            Also refuse values outside ``[low, high]``.

        Raises
        ------
        ValidationError
            A missing column (named), no rows, booleans, non-numeric, NaN or infinite values,
            or (``bounds``) a value out of range -- naming the column and the first bad row.
        """
        if not isinstance(table, pd.DataFrame):
            raise ValidationError(f"{source}: expected a pandas DataFrame, got {type(table).__name__}")
        missing = [n for n in self.names if n not in table.columns]
        if missing:
            raise ValidationError(f"{source}: missing column(s) {missing}; found {[str(c) for c in table.columns]}")
        if len(table) == 0:
            raise ValidationError(f"{source}: has no rows")
        out = np.empty((len(table), len(self)))
        for j, p in enumerate(self.parameters):
            raw = table[p.name]
            if isinstance(raw, pd.DataFrame):
                raise ValidationError(f"{source}: column {p.name} appears more than once")
            # to_numeric turns True into 1: a boolean is never a measurement
            if pd.api.types.is_bool_dtype(raw) or (
                raw.dtype == object and raw.map(lambda v: isinstance(v, (bool, np.bool_))).any()
            ):
                raise ValidationError(f"{source}: column {p.name} holds booleans, not numbers")
            if pd.api.types.is_complex_dtype(raw):
                raise ValidationError(f"{source}: column {p.name} holds complex numbers")
            v = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
            if isinstance(raw.dtype, np.dtype) and raw.dtype.kind == "f" and raw.dtype.itemsize < 8:
                # a float32 (float16) column holds a bound as its rounding, 1.2 as 1.20000005:
                # that value is the bound, not a value beyond it (a factorial design's corner rows
                # of a table kept in float32 were refused as out of bounds)
                narrow, stored = raw.dtype.type, raw.to_numpy()
                v = np.where(stored == narrow(p.low), p.low, np.where(stored == narrow(p.high), p.high, v))
            bad = ~np.isfinite(v)
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                raise ValidationError(f"{source}: column {p.name} has a missing, non-numeric or infinite value at {data_row(row)}")
            if bounds:
                out_of = ~p.contains(v)
                slip = unit_slip(p.name, v, p.low, p.high)
                if out_of.any():
                    row = int(np.flatnonzero(out_of)[0])
                    shown, lo, hi = distinct_numbers(v[row], p.low, p.high)  # :g, or the digits that differ
                    hint = f"; {unit_slip_text(p.name, *slip)}, inside them" if slip else ""
                    raise ValidationError(f"{source}: column {p.name} = {shown} at {data_row(row)} is outside its bounds "
                                          f"[{lo}, {hi}]{hint}")
                # inside the bounds as written, so nothing refused it: radians in a _deg column
                # fitted a map whose every angle was 57 times too small
                warn_unit_slip(p.name, v, p.low, p.high, source, slip=slip)
            out[:, j] = v
        return out

    # ----------------------------------------------------------------- files
    def to_record(self) -> list[list[Any]]:
        """``[[name, low, high], ...]`` (JSON): a list, because model files sort object keys
        and the order of the parameters is the order of the map's columns."""
        return [[p.name, p.low, p.high] for p in self.parameters]

    @classmethod
    def from_record(cls, record: Sequence[Sequence[Any]]) -> "ParameterSpace":
        """Inverse of :meth:`to_record`."""
        if isinstance(record, Mapping) or isinstance(record, (str, bytes)):
            raise ValidationError("a parameter space record must be a list of [name, low, high]")
        params = []
        for item in record:
            if isinstance(item, (str, bytes)) or not hasattr(item, "__len__") or len(item) != 3:
                raise ValidationError(f"a parameter record must be [name, low, high], got {item!r}")
            params.append(Parameter(str(item[0]), item[1], item[2]))
        return cls(params)

    @classmethod
    def from_names(cls, names: Iterable[str], low: Sequence[float], high: Sequence[float]) -> "ParameterSpace":
        return cls([Parameter(n, lo, hi) for n, lo, hi in zip(names, low, high)])
