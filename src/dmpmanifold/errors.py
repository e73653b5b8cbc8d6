"""Exceptions raised by dmpmanifold.

Every error a user can cause derives from :class:`DmpManifoldError`; the ones caused by
bad input also derive from :class:`ValueError`, so ``except ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = [
    "CoarseStepWarning",
    "DmpManifoldError",
    "ModelFileError",
    "OutOfManifoldError",
    "OutOfRangeError",
    "TimePrecisionWarning",
    "UnitSlipWarning",
    "UnreachableError",
    "ValidationError",
]


class DmpManifoldError(Exception):
    """Base class of every error dmpmanifold raises on purpose."""


class ValidationError(DmpManifoldError, ValueError):
    """An argument, a table column or a file field is malformed (NaN, shape, unit, sign)."""


class TimePrecisionWarning(UserWarning):
    """Sample times are stored too coarsely for a fit that differentiates them.

    The result is computed, but carries the rounding of the times (see
    :func:`~dmpmanifold.dmp.dmp.demo_times_from_zero`); turn it into an error with
    ``warnings.simplefilter("error", TimePrecisionWarning)``.
    """


class CoarseStepWarning(UserWarning):
    """An online DMP's control period is too long for its integrator.

    Raised for a semi-implicit Euler step that amplifies the free motion
    (:func:`~dmpmanifold.dmp.online.online_step`): the step is computed, but the motion
    oscillates with a growing amplitude; the message gives the longest stable period. Turn
    it into an error with ``warnings.simplefilter("error", CoarseStepWarning)``.
    """


class UnitSlipWarning(UserWarning):
    """A data column's values look like another unit than its name says (radians in ``beta_deg``).

    A warning, not an error: the signal (every value within +-pi, filling the declared range
    only when converted to degrees) is strong, but a legitimate data set can in principle
    look like it (all angles within a fraction of a degree of a wide declared range). The
    message names the column, the likely unit and what the values are converted; turn it
    into an error with ``warnings.simplefilter("error", UnitSlipWarning)``.
    """


class OutOfRangeError(ValidationError):
    """A value lies outside the range the model, the arm or the data set supports.

    Attributes
    ----------
    name : str
        The parameter that is out of range, with its unit (``"R_m"``).
    allowed : tuple of float
        The closed interval that is supported, in the same unit.
    """

    def __init__(self, message: str, name: str = "", allowed: tuple[float, float] | None = None):
        super().__init__(message)
        self.name = name
        self.allowed = allowed


class ModelFileError(DmpManifoldError, ValueError):
    """A saved model/bundle is missing, truncated, edited, or of another format version."""


class RefusedTargetError(DmpManifoldError, ValueError):
    """The run-time adapter refuses a landing target.

    Attributes
    ----------
    target : dict
        The requested target (``r_m``, ``alpha_deg`` and ``h_m`` if given).
    nearest : dict
        The nearest target that is supported (from the training data), same keys.
    reason : str
        Why the target is refused.
    """

    def __init__(self, message: str, target: dict | None = None, nearest: dict | None = None, reason: str = ""):
        super().__init__(message)
        self.target = dict(target or {})
        self.nearest = dict(nearest or {})
        self.reason = reason


class OutOfManifoldError(RefusedTargetError):
    """The target lies outside what the map learned (range, hull) or where it is unsupported."""


class UnreachableError(RefusedTargetError):
    """The planned motion cannot be executed by the arm (reach, joint or speed limits)."""
