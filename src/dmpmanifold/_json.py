"""One conversion of numpy-laden records to plain JSON values, used by every writer."""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Mapping

import numpy as np

from .errors import ValidationError


def to_jsonable(obj: Any, *, nonfinite_to_none: bool = False, strict: bool = False) -> Any:
    """``obj`` with numpy scalars/arrays, tuples and mappings turned into JSON types.

    Parameters
    ----------
    nonfinite_to_none : bool
        Write NaN/inf as ``null`` (JSON has no NaN); otherwise they stay floats.
    strict : bool
        Refuse any other object (e.g. a ``RandomState`` hyper-parameter) with a
        :class:`ValidationError` instead of passing it through: for records that must be
        readable back without pickle.
    """

    def conv(v: Any) -> Any:
        if v is None or isinstance(v, (str, bool, np.bool_)):
            return bool(v) if isinstance(v, np.bool_) else v
        if isinstance(v, Integral):
            return int(v)
        if isinstance(v, Real):
            x = float(v)
            return None if nonfinite_to_none and not math.isfinite(x) else x
        if isinstance(v, np.ndarray):
            return conv(v.tolist())
        if isinstance(v, Mapping):
            return {str(k): conv(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [conv(x) for x in v]
        if strict:
            raise ValidationError(
                f"cannot save a value of type {type(v).__name__} ({v!r}) without pickle; "
                "use plain numbers, strings and lists (e.g. an int random_state)"
            )
        return v

    return conv(obj)
