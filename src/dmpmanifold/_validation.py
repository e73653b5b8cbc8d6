"""Input checks shared by every public function: one place, one wording of the errors.

Three families:

* argument checks (:func:`as_float_array`, :func:`positive_float`, :func:`positive_int`, ...)
  raise :class:`~dmpmanifold.errors.ValidationError` naming the argument. They refuse what
  ``float()`` or ``np.asarray(x, float)`` would silently cast: strings (``"1.0"``), complex
  numbers, booleans (also one among numbers, ``[True, 0.5]``, which NumPy makes
  ``[1.0, 0.5]``) and objects that are not real numbers;
* plausible ranges (:class:`PlausibleRange`, :func:`plausible_float`): a physical value
  outside the range it can have, with the one wording of a unit slip (ms typed for s, mm for
  m, degrees for rad, percent for a fraction: what the value is in the right unit);
* model-file checks (:class:`ModelFields`, :func:`model_array`) raise
  :class:`~dmpmanifold.errors.ModelFileError` naming the field of ``model.json`` or the array
  of ``arrays.npz``: the checksum of a model folder guards against damage, not intent, so a
  loader checks every field against what ``fit``/``save`` could have written.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from itertools import chain
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .errors import ModelFileError, ValidationError

#: dtype kinds accepted as real numbers: signed/unsigned integers and floats (not bool,
#: complex, strings, bytes, objects, datetimes).
_REAL_KINDS = "iuf"
_LIST_TYPES = frozenset((list, tuple))
# the usual items of a list of numbers: a set test, where issubclass(k, numbers.Number) goes
# through the ABC machinery
_PLAIN_NUMBERS = frozenset((float, int, np.float64, np.float32, np.int64, np.int32))


def _describe(value: Any, limit: int = 60) -> str:
    try:
        text = repr(value)
    except ValueError:  # an int of more than sys.get_int_max_str_digits() digits has no repr
        return f"an {type(value).__name__} of {value.bit_length():,} bits" if isinstance(value, int) else type(value).__name__
    if isinstance(value, np.ndarray):  # a 2-D array's repr has a line per row: errors are one line
        text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _too_large(name: str, value: Any, *, array: bool = False) -> ValidationError:
    """The error for a real number beyond float64 (a Python int such as ``10**400``)."""
    what = f"{name} holds {_describe(value)}" if array else f"{name} must be a finite number, got {_describe(value)}"
    return ValidationError(f"{what} (too large for a float, |value| > {np.finfo(np.float64).max:.3g})")


def _fits_float(value: Any) -> bool:
    try:
        float(value)
    except OverflowError:
        return False
    return True


def _is_real_scalar(value: Any) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, numbers.Real):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in _REAL_KINDS


def _first_bool(value: Any, where: tuple[int, ...] = ()) -> tuple[tuple[int, ...], Any] | None:
    """Index and value of the first bool in a nested list/tuple (the error path: plain Python)."""
    if isinstance(value, (bool, np.bool_)):
        return where, value
    if isinstance(value, np.ndarray) and value.dtype.kind in "bO":
        for idx, v in np.ndenumerate(value):
            if isinstance(v, (bool, np.bool_)):
                return where + tuple(int(i) for i in idx), v
        return None
    if isinstance(value, (list, tuple)) or (hasattr(value, "dtype") and hasattr(value, "__len__")):
        for i, item in enumerate(value):
            found = _first_bool(item, where + (i,))
            if found is not None:
                return found
    return None


def _level(value: list | tuple, depth: int) -> Iterable[Any]:
    """The items ``depth`` levels down a nested list, as an iterator (nothing is copied)."""
    items: Iterable[Any] = value
    for _ in range(depth):
        items = chain.from_iterable(items)
    return items


def _holds_bool(value: list | tuple) -> bool:
    """Whether a (nested) list or tuple holds a bool or a boolean array.

    ``np.asarray([True, 0.5])`` is ``[1.0, 0.5]``: NumPy promotes a bool among numbers, so
    the dtype of the result cannot tell (an all-bool list does give a bool array). Called
    after that conversion succeeded, so every level holds rows only or numbers (and arrays)
    only. The usual case, lists of rows of numbers, is walked one level at a time in C
    (``set(map(type, ...))`` over ``chain``), at about half the cost of the conversion.
    """
    depth = 0
    while True:
        kinds = set(map(type, _level(value, depth)))
        if bool in kinds or np.bool_ in kinds:
            return True
        if kinds and kinds <= _LIST_TYPES:  # rows: look at their items next
            depth += 1
            continue
        if kinds <= _PLAIN_NUMBERS or all(issubclass(k, numbers.Number) for k in kinds):  # numbers only
            return False
        break
    # arrays (or list subclasses) among the items: ask each its dtype
    for item in _level(value, depth):
        if isinstance(item, (list, tuple)):
            if _holds_bool(item):
                return True
        elif isinstance(getattr(item, "dtype", None), np.dtype) and not isinstance(item, np.generic):
            kind = item.dtype.kind  # an array or a pandas Series inside the list
            if kind == "b" or (kind == "O" and any(isinstance(v, (bool, np.bool_)) for v in np.asarray(item).flat)):
                return True
    return False


def refuse_bools(value: Any, name: str) -> None:
    """Refuse a list or tuple that holds a bool among numbers, naming ``name``.

    A bool where a number belongs (a position, goal, time or target) is almost surely a
    mistake, and ``np.asarray`` would silently make it 1.0 or 0.0, as ``float(True)`` does
    for a scalar (which :func:`real_float` refuses). Arrays need no walk: a bool array has
    dtype bool (refused by the dtype checks), and a float array cannot hold one.

    Raises
    ------
    ValidationError
        Saying where the first bool is, e.g. ``"positions must be real numbers, got a bool
        (True) at [0, 1]"``.
    """
    if isinstance(value, (list, tuple)) and _holds_bool(value):
        found = _first_bool(value)
        where, v = found if found is not None else ((), True)
        at = f" at [{', '.join(map(str, where))}]" if where else ""
        raise ValidationError(f"{name} must be real numbers, got a bool ({v!r}){at}: {_describe(value)}")


def check_real_dtype(arr: np.ndarray, name: str) -> None:
    """Refuse an array that holds anything but real numbers (strings, booleans, complex...)."""
    kind = arr.dtype.kind
    if kind in _REAL_KINDS or (kind == "O" and arr.size and all(_is_real_scalar(v) for v in arr.flat)):
        return
    what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes"}.get(kind, f"dtype {arr.dtype}")
    raise ValidationError(f"{name} must be real numbers, got {what}")


_TEXT_TYPES = (str, bytes)


def _cast_description(arr: np.ndarray) -> str | None:
    """What ``arr`` holds that a float conversion would cast rather than refuse (booleans,
    strings, bytes), or None. An object array is looked into: it may mix them with numbers."""
    kind = arr.dtype.kind
    if kind in "bUS":
        return {"b": "booleans", "U": "strings", "S": "bytes"}[kind]
    if kind == "O":
        for v in arr.flat:
            if isinstance(v, (bool, np.bool_)):
                return f"a bool ({v!r})"
            if isinstance(v, _TEXT_TYPES):
                return f"a string ({v!r})"
    return None


def refuse_casts(value: Any, name: str) -> None:
    """Refuse booleans and strings in ``value`` before scikit-learn's input validation.

    ``check_array(X, dtype=np.float64)`` casts what this library refuses everywhere else:
    ``True`` becomes 1.0 (a bool array, a DataFrame's bool column, a bool in a list) and
    ``"0.5"`` becomes 0.5 (a string array, or strings in an object array). Everything else
    is left to scikit-learn, whose own errors and dtype handling its estimator checks
    expect: an object array of numbers is numbers (``check_dtype_object``; one holding a
    dict must still raise its TypeError), complex data its "Complex data not supported",
    sparse matrices its refusal.

    Parameters
    ----------
    value : array_like or DataFrame or Series
        A fit or predict argument as the user gave it.
    name : str
        The argument's name (``"X"``, ``"y"``), shown in the error.

    Raises
    ------
    ValidationError
        E.g. ``"X must be real numbers, got booleans"``, ``"X: column 'h' holds booleans,
        not numbers"`` or ``"y must be real numbers, got a string ('1.0')"``.
    """
    columns = getattr(value, "columns", None)
    dtypes = getattr(value, "dtypes", None)
    if columns is not None and dtypes is not None:  # a DataFrame: each column has its dtype
        for column, dtype in zip(columns, dtypes):
            kind = getattr(dtype, "kind", None)  # also pandas' nullable "boolean" ("b"), "string" ("O")
            what = "booleans" if kind == "b" else None
            if what is None and kind in ("O", "U", "S"):  # object / string columns: look at the values
                what = _cast_description(np.asarray(value[column]))
            if what is not None:
                raise ValidationError(f"{name}: column {column!r} holds {what}, not numbers")
        return
    if isinstance(value, np.ndarray):
        raw = value
    elif hasattr(value, "tocsr"):  # a sparse matrix: scikit-learn refuses or handles it
        return
    elif isinstance(value, (list, tuple)) or hasattr(value, "__array__"):  # lists, a Series, array-likes
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError):  # ragged nesting and the like: scikit-learn says so
            return
    else:
        return
    what = _cast_description(raw)
    if what is not None:
        # a list as given; anything else (a Series prints a line per row) as its array
        shown = value if isinstance(value, (list, tuple)) else raw
        raise ValidationError(f"{name} must be real numbers, got {what}: {_describe(shown)}")
    if isinstance(value, (list, tuple)):
        refuse_bools(value, name)  # [True, 0.5] converts to [1.0, 0.5]: only the list shows it


def as_float_array(
    value: Any,
    name: str,
    *,
    ndim: int | tuple[int, ...] | None = None,
    last_dim: int | None = None,
    min_len: int | None = None,
    allow_nonfinite: bool = False,
    max_abs: float | None = None,
) -> np.ndarray:
    """Convert ``value`` to a float64 array and check it, naming ``name`` in any error.

    Parameters
    ----------
    value : array_like
        The user's input: real numbers (ints or floats); strings, complex numbers, booleans
        (a bool array, or a bool anywhere in a list or tuple: :func:`refuse_bools`) and other
        objects are refused rather than cast.
    name : str
        The argument's name as the user wrote it (shown in the error).
    ndim : int or tuple of int, optional
        Allowed numbers of dimensions.
    last_dim : int, optional
        Required size of the last axis.
    min_len : int, optional
        Minimum size of the first axis.
    allow_nonfinite : bool
        Accept NaN/inf (default: refuse them).
    max_abs : float, optional
        Refuse values of larger magnitude (a bound under which the caller's arithmetic
        cannot overflow).
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting and the like
        raise ValidationError(f"{name} must be an array of real numbers: {exc}") from None
    kind = raw.dtype.kind
    if kind not in _REAL_KINDS:
        if kind == "O" and raw.size and all(_is_real_scalar(v) for v in raw.flat):
            pass  # e.g. a list mixing Python ints and numpy floats
        else:
            what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes"}.get(kind, f"dtype {raw.dtype}")
            raise ValidationError(f"{name} must be real numbers, got {what}: {_describe(value)}")
    elif type(value) is not np.ndarray:
        # [True, 0.5] converts to [1.0, 0.5]: only the list itself shows the bool
        refuse_bools(value, name)
    try:
        arr = raw.astype(np.float64, copy=False)
    except OverflowError:  # an object array holding a Python int beyond float64 (10**400)
        raise _too_large(name, next((v for v in raw.flat if not _fits_float(v)), "a number"), array=True) from None
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            want = " or ".join(str(a) for a in allowed)
            raise ValidationError(f"{name} must have {want} dimension(s), got shape {arr.shape}")
    if last_dim is not None and (arr.ndim == 0 or arr.shape[-1] != last_dim):
        raise ValidationError(f"{name} must have last dimension {last_dim}, got shape {arr.shape}")
    if min_len is not None and (arr.ndim == 0 or arr.shape[0] < min_len):
        raise ValidationError(f"{name} needs at least {min_len} entries along axis 0, got shape {arr.shape}")
    if not allow_nonfinite and not np.all(np.isfinite(arr)):
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise ValidationError(f"{name} contains {bad} NaN or infinite value(s)")
    if max_abs is not None and arr.size and not np.all(np.abs(arr) <= max_abs):
        big = float(np.nanmax(np.abs(arr)))
        raise ValidationError(f"{name} has |value| up to {big:.3g}, above the supported {max_abs:.0e}")
    return arr


def real_float(value: Any, name: str, *, minimum: float | None = None, maximum: float | None = None,
               exclusive_minimum: bool = False) -> float:
    """Return ``value`` as a finite float in the given range, or raise naming ``name``.

    Strings, booleans and complex numbers are refused (``float("1.0")`` would accept one).
    """
    lo = "" if minimum is None else (f"> {minimum:g}" if exclusive_minimum else f">= {minimum:g}")
    hi = "" if maximum is None else f"<= {maximum:g}"
    want = " and ".join(w for w in (lo, hi) if w) or "finite"
    if not _is_real_scalar(value):
        raise ValidationError(f"{name} must be a real number ({want}), got {_describe(value)}")
    try:
        x = float(value)
    except OverflowError:  # a Python int beyond float64: float() raises instead of giving inf
        raise _too_large(name, value) from None
    if not math.isfinite(x):
        raise ValidationError(f"{name} must be a finite number, got {value!r}")
    if minimum is not None and (x < minimum or (exclusive_minimum and x == minimum)):
        raise ValidationError(f"{name} must be {want}, got {value!r}")
    if maximum is not None and x > maximum:
        raise ValidationError(f"{name} must be {want}, got {value!r}")
    return x


def positive_float(value: Any, name: str, maximum: float | None = None) -> float:
    """Return ``value`` as a finite float > 0 (and <= ``maximum``) or raise naming ``name``."""
    return real_float(value, name, minimum=0.0, exclusive_minimum=True, maximum=maximum)


def nonnegative_float(value: Any, name: str, maximum: float | None = None) -> float:
    """Return ``value`` as a finite float >= 0 (and <= ``maximum``) or raise naming ``name``."""
    return real_float(value, name, minimum=0.0, maximum=maximum)


def positive_int(value: Any, name: str, minimum: int = 1, maximum: int | None = None) -> int:
    """Return ``value`` as an int in ``[minimum, maximum]`` or raise naming ``name``."""
    span = f">= {minimum}" if maximum is None else f"in {minimum}..{maximum}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValidationError(f"{name} must be an integer {span}, got {_describe(value)}")
    if int(value) < minimum or (maximum is not None and int(value) > maximum):
        raise ValidationError(f"{name} must be an integer {span}, got {value!r}")
    return int(value)


def check_bool(value: Any, name: str, *, allow_none: bool = False) -> bool | None:
    """Return ``value`` as a bool (or None, with ``allow_none``), or raise naming ``name``.

    A flag read from a file or an environment variable arrives as a string, and ``"no"`` is
    truthy: an option that waives a safety check must not be switched on by one.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if allow_none and value is None:
        return None
    raise ValidationError(f"{name} must be True{', False or None' if allow_none else ' or False'}, "
                          f"got {_describe(value)}")


#: The units a value may have been typed in by mistake, by the ``hint`` name
#: :class:`PlausibleRange` takes: (the question, that unit, its value in the range's unit).
UNIT_SLIPS: dict[str, tuple[str, str, float]] = {
    "ms": ("is it in ms?", "ms", 1e-3),
    "mm": ("is it in mm?", "mm", 1e-3),
    "g": ("is it in g?", "g", 1e-3),
    "deg": ("is it in degrees?", "deg", math.pi / 180.0),
    "rad": ("is it in radians?", "rad", 180.0 / math.pi),
    "%": ("is it a percentage?", "%", 1e-2),
    "N mm": ("is it in N mm?", "N mm", 1e-3),
    "N mm s/rad": ("is it in N mm s/rad?", "N mm s/rad", 1e-3),
}


@dataclass(frozen=True)
class PlausibleRange:
    """The range a physical value plausibly lies in, its unit and the unit it may be typed in by mistake.

    Attributes
    ----------
    low, high : float
        The bounds, in ``unit``.
    unit : str
        The value's unit ("" for a dimensionless value).
    low_open, high_open : bool
        The bound itself is outside the range.
    hint : str or None
        A key of :data:`UNIT_SLIPS`: the unit a value outside the range may be in (ms for s, ...).
    """

    low: float
    high: float
    unit: str = ""
    low_open: bool = False
    high_open: bool = False
    hint: str | None = None

    def __post_init__(self) -> None:
        if self.hint is not None and self.hint not in UNIT_SLIPS:  # a coding error
            raise ValueError(f"unknown unit hint {self.hint!r}; known: {', '.join(UNIT_SLIPS)}")

    def contains(self, x: float) -> bool:
        """Whether ``x`` lies in the range."""
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below

    def text(self) -> str:
        """The range as written in messages and docs: ``[0.001, 0.5] s``, ``(0, 60] s``, ``[0, 1)``."""
        unit = f" {self.unit}" if self.unit else ""
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}{unit}"


def plausible_float(value: Any, name: str, plausible: PlausibleRange) -> float:
    """``value`` as a float if it lies in its plausible range, or a ValidationError saying what it may be.

    The one wording of a unit slip (mm typed for m, ms for s, degrees for rad, percent for a
    fraction): the parameter, the value and its unit, the range and, when the value read in
    the hint's unit lies in the range, what it is in the right unit, e.g. ``link_period_s =
    25 s is outside its plausible range [0.001, 0.5] s; is it in ms? 25 ms is 0.025 s``.

    Parameters
    ----------
    value : float
        A finite real number (checked here again: a string or bool is refused, named).
    name : str
        What the message calls the value.
    plausible : PlausibleRange

    Returns
    -------
    float
    """
    x = real_float(value, name)
    if plausible.contains(x):
        return x
    unit = f" {plausible.unit}" if plausible.unit else ""
    message = f"{name} = {x:g}{unit} is outside its plausible range {plausible.text()}"
    if plausible.hint is not None:
        question, slip_unit, factor = UNIT_SLIPS[plausible.hint]
        if plausible.contains(x * factor):
            message += f"; {question} {x:g} {slip_unit} is {x * factor:.4g}{unit}"
    raise ValidationError(message)


def check_size(n: int, limit: int, what: str, hint: str = "") -> None:
    """Refuse up front a computation of ``n`` items above ``limit`` (memory or time)."""
    if n > limit:
        raise ValidationError(f"{what}: {n:,} asked, the limit is {limit:,}" + (f" ({hint})" if hint else ""))


def check_columns_vary(X: np.ndarray, names: Sequence[str], source: str, why: str) -> tuple[np.ndarray, np.ndarray]:
    """Refuse training inputs with a column that has the same value in every row.

    Such a column has no spread: a map can learn nothing along it, and a scale taken from
    its range is zero. Shared by the maps (:func:`~dmpmanifold.core.support.check_spans_region`)
    and the estimators, which sit below them (imports only go down); each says in ``why``
    what the column breaks for it.

    Parameters
    ----------
    X : ndarray, shape (n, d)
        Finite training inputs.
    names : sequence of str, length d
        The columns' names, for the message.
    source : str
        What holds ``X`` (a table, a file, ``"X"``), the message's first word.
    why : str
        The consequence, for the message.

    Returns
    -------
    lo, hi : ndarray, shape (d,)
        The columns' minima and maxima (the check computes them anyway).

    Raises
    ------
    ValidationError
        ``"{source}: input column {name} has the same value {value:g} in every row: {why};
        use training data that vary {name}"``, for the first such column.
    """
    lo, hi = X.min(axis=0), X.max(axis=0)
    same = np.flatnonzero(hi == lo)
    if same.size:
        c = int(same[0])
        raise ValidationError(f"{source}: input column {names[c]} has the same value {lo[c]:g} in every row: "
                              f"{why}; use training data that vary {names[c]}")
    return lo, hi


def distinct_numbers(*values: float, digits: int = 6) -> tuple[str, ...]:
    """``values`` as ``%g`` text with one number of significant digits, the fewest from ``digits``
    up to 17 at which every two values that differ read differently.

    For a message that sets a value beside the bounds it broke: with a fixed precision a value
    just outside reads like the bound (``r_m 0.7036 outside [0.7036, 0.7036]``); here it gets
    the digits that show the difference (``r_m 0.70360001 outside [0.7036, 0.7036001]``), and
    values far apart keep the short form (``digits``: 6 is ``:g``). 17 digits tell any two
    doubles apart.

    Examples
    --------
    >>> distinct_numbers(0.70360001, 0.7036, 0.7036001, digits=4)
    ('0.70360001', '0.7036', '0.7036001')
    >>> distinct_numbers(1.5, 0.0, 1.0)
    ('1.5', '0', '1')
    """
    xs = [float(v) for v in values]

    def same(a: float, b: float) -> bool:
        return a == b or (math.isnan(a) and math.isnan(b))

    pairs = [(i, j) for i in range(len(xs)) for j in range(i + 1, len(xs)) if not same(xs[i], xs[j])]
    for d in range(max(1, int(digits)), 17):
        texts = [f"{x:.{d}g}" for x in xs]
        if all(texts[i] != texts[j] for i, j in pairs):
            return tuple(texts)
    return tuple(f"{x:.17g}" for x in xs)


# --------------------------------------------------------------------------------------------
# fast paths of the checks above (same errors: any doubt falls back to the full check)
# --------------------------------------------------------------------------------------------
# OpenBLAS runs a dot product on several threads above 10,000 values; on a loaded machine such
# a call can wait a whole time slice for its second thread, so the sums go in smaller chunks.
_DOT_CHUNK = 8192


def finite_within(arr: np.ndarray, max_abs: float = math.inf) -> bool:
    """Whether a float64 array is proven finite with every ``|value| <= max_abs``, in one pass.

    The sum of squares (BLAS dot products, memory speed) is finite and at most
    ``max_abs**2 / 2`` only if every value is finite (NaN and inf propagate) and no
    ``|value|`` exceeds ``max_abs``; the factor 1/2 absorbs the sum's round-off.

    Returns
    -------
    bool
        True proves both properties. False proves nothing (a large but valid array, another
        dtype or layout): the caller then runs the full checks, which word the error.
    """
    if arr.dtype != np.float64 or not arr.flags.c_contiguous:
        return False
    flat = arr.reshape(-1)  # a view: the array is C-contiguous
    total = 0.0
    with np.errstate(over="ignore"):  # an overflow only means "no proof": the full checks follow
        for i in range(0, flat.shape[0], _DOT_CHUNK):
            part = flat[i : i + _DOT_CHUNK]
            total += float(np.dot(part, part))
    return math.isfinite(total) and total <= 0.5 * max_abs * max_abs


def as_float_array_fast(
    value: Any,
    name: str,
    *,
    ndim: int | tuple[int, ...] | None = None,
    last_dim: int | None = None,
    min_len: int | None = None,
    max_abs: float | None = None,
) -> np.ndarray:
    """:func:`as_float_array` of finite values, with one pass over them instead of two.

    A C-contiguous float64 ``numpy.ndarray`` of an allowed shape that :func:`finite_within`
    proves finite and bounded is returned as it is (as :func:`as_float_array` would return
    it); any other input, or any doubt, goes through :func:`as_float_array` itself, so the
    result and the errors are exactly its own.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:
        allowed = None if ndim is None else ((ndim,) if isinstance(ndim, int) else tuple(ndim))
        shape = value.shape
        if ((allowed is None or value.ndim in allowed)
                and (last_dim is None or (value.ndim > 0 and shape[-1] == last_dim))
                and (min_len is None or (value.ndim > 0 and shape[0] >= min_len))
                and finite_within(value, math.inf if max_abs is None else max_abs)):
            return value
    return as_float_array(value, name, ndim=ndim, last_dim=last_dim, min_len=min_len, max_abs=max_abs)


def real_float_fast(value: Any, name: str) -> float:
    """:func:`real_float` (finite, no range) without its checks' overhead for a plain finite float."""
    if type(value) is float and -math.inf < value < math.inf:
        return value
    return real_float(value, name)


def positive_float_fast(value: Any, name: str) -> float:
    """:func:`positive_float` without its checks' overhead for a plain finite positive float."""
    if type(value) is float and 0.0 < value < math.inf:
        return value
    return positive_float(value, name)


# --------------------------------------------------------------------------------------------
# model files
# --------------------------------------------------------------------------------------------
_MISSING = object()


class ModelFields:
    """Typed reads of one record of a loaded ``model.json``, naming the field in every error.

    Parameters
    ----------
    record : mapping
        The (sub-)record, e.g. the bundle's ``meta``.
    where : str
        The model folder (shown first in every message).
    prefix : str
        Dotted path of ``record`` inside ``meta`` (``"task."``), prepended to field names.

    Every getter raises :class:`~dmpmanifold.errors.ModelFileError` saying which field is
    missing or malformed and what a saved model holds there.
    """

    def __init__(self, record: Any, where: Any, prefix: str = ""):
        if not isinstance(record, Mapping):
            name = prefix.rstrip(".") or "meta"
            raise ModelFileError(f"{where}: field {name!r} must be a record (JSON object), got {_describe(record)}")
        self.record = record
        self.where = where
        self.prefix = prefix

    def name(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def fail(self, key: str, message: str) -> ModelFileError:
        return ModelFileError(f"{self.where}: field {self.name(key)!r} {message}")

    def get(self, key: str, default: Any = _MISSING) -> Any:
        if key not in self.record:
            if default is _MISSING:
                raise self.fail(key, "is missing")
            return default
        return self.record[key]

    def has(self, key: str) -> bool:
        return key in self.record

    def sub(self, key: str, *, optional: bool = False) -> "ModelFields | None":
        value = self.get(key, None if optional else _MISSING)
        if value is None and optional:
            return None
        return ModelFields(value, self.where, f"{self.name(key)}.")

    def check(self, key: str, fn: Any, value: Any = _MISSING) -> Any:
        """``fn(value, name)`` (an argument check) with its ValidationError as a field error."""
        v = self.get(key) if value is _MISSING else value
        try:
            return fn(v, self.name(key))
        except ValidationError as exc:
            raise ModelFileError(f"{self.where}: field {exc}") from None

    def int(self, key: str, minimum: int, maximum: int) -> int:
        return self.check(key, lambda v, n: positive_int(v, n, minimum, maximum))

    def real(self, key: str, minimum: float | None = None, maximum: float | None = None, *,
             exclusive_minimum: bool = False, optional: bool = False) -> float | None:
        v = self.get(key, None if optional else _MISSING)
        if v is None and optional:
            return None
        return self.check(key, lambda x, n: real_float(x, n, minimum=minimum, maximum=maximum,
                                                       exclusive_minimum=exclusive_minimum), v)

    def bool(self, key: str) -> bool:
        v = self.get(key)
        if not isinstance(v, bool):
            raise self.fail(key, f"must be true or false, got {_describe(v)}")
        return v

    def choice(self, key: str, choices: Iterable[Any]) -> Any:
        v = self.get(key)
        allowed = tuple(choices)
        if not isinstance(v, (str, int)) or isinstance(v, bool) or v not in allowed:
            raise self.fail(key, f"must be one of {list(allowed)}, got {_describe(v)}")
        return v

    def equals(self, key: str, expected: Any) -> Any:
        v = self.get(key)
        if v != expected or type(v) is not type(expected):
            raise self.fail(key, f"must be {_describe(expected)}, got {_describe(v)}")
        return v

    def names(self, key: str, *, min_len: int = 1, max_len: int = 64) -> tuple[str, ...]:
        """A list of distinct non-empty strings (column names)."""
        v = self.get(key)
        if not isinstance(v, list) or not all(isinstance(s, str) and s for s in v):
            raise self.fail(key, f"must be a list of non-empty strings, got {_describe(v)}")
        if not min_len <= len(v) <= max_len:
            raise self.fail(key, f"must hold {min_len}..{max_len} names, got {len(v)}")
        if len(set(v)) != len(v):
            raise self.fail(key, f"repeats a name: {v}")
        return tuple(v)

    def vector(self, key: str, length: int, *, max_abs: float = 1e6) -> tuple[float, ...]:
        """A list of ``length`` finite real numbers of magnitude <= ``max_abs``."""
        v = self.get(key)
        if not isinstance(v, (list, tuple)) or len(v) != length:
            raise self.fail(key, f"must be a list of {length} numbers, got {_describe(v)}")
        return tuple(self.check(key, lambda x, n: real_float(x, n, minimum=-max_abs, maximum=max_abs), x) for x in v)


def model_array(
    arrays: Mapping[str, np.ndarray],
    key: str,
    where: Any,
    shape: Sequence[int | None] | None = None,
    *,
    finite: bool = True,
    allow_nan: bool = False,
    minimum: float | None = None,
    maximum: float | None = None,
    exclusive_minimum: bool = False,
    optional: bool = False,
) -> np.ndarray | None:
    """An array of ``arrays.npz`` as float64, checked: present, real, shape, finite, range.

    ``shape`` entries of None accept any size along that axis. Raises ModelFileError naming
    the array.
    """
    if key not in arrays:
        if optional:
            return None
        raise ModelFileError(f"{where}: array {key!r} is missing from arrays.npz")
    raw = np.asarray(arrays[key])
    if raw.dtype.kind not in _REAL_KINDS:
        raise ModelFileError(f"{where}: array {key!r} has dtype {raw.dtype}, expected real numbers")
    a = raw.astype(np.float64)
    if shape is not None:
        want = tuple(shape)
        if a.ndim != len(want) or any(w is not None and s != w for s, w in zip(a.shape, want)):
            shown = tuple("any" if w is None else w for w in want)
            raise ModelFileError(f"{where}: array {key!r} has shape {a.shape}, expected {shown}")
    vals = a[~np.isnan(a)] if allow_nan else a
    if finite and not np.all(np.isfinite(vals)):
        raise ModelFileError(f"{where}: array {key!r} holds NaN or infinite values")
    if minimum is not None and vals.size and not (np.all(vals > minimum) if exclusive_minimum else np.all(vals >= minimum)):
        raise ModelFileError(f"{where}: array {key!r} must be {'>' if exclusive_minimum else '>='} {minimum:g}")
    if maximum is not None and vals.size and not np.all(vals <= maximum):
        raise ModelFileError(f"{where}: array {key!r} must be <= {maximum:g}")
    return a
