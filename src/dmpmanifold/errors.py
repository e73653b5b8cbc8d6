"""Exceptions raised by dmpmanifold.

Every error a user can cause derives from :class:`DmpManifoldError`; the ones caused by
bad input also derive from :class:`ValueError`, so ``except ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = [
    "DmpManifoldError",
    "ModelFileError",
    "OutOfRangeError",
    "ValidationError",
]


class DmpManifoldError(Exception):
    """Base class of every error dmpmanifold raises on purpose."""


class ValidationError(DmpManifoldError, ValueError):
    """An argument, a table column or a file field is malformed (NaN, shape, unit, sign)."""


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
