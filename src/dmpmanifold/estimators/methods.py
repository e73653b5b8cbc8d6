"""The map estimators by method name: ``kernel``, ``dnn`` and the baselines.

Modules are named rather than imported so that choosing ``kernel`` never loads PyTorch.
"""

from __future__ import annotations

import importlib
from typing import Any

from ..errors import ValidationError

# method name -> (module, class)
METHODS: dict[str, tuple[str, str]] = {
    "kernel": ("dmpmanifold.estimators.kernel", "KernelEstimator"),
    "dnn": ("dmpmanifold.estimators.dnn", "DNNEstimator"),
    "gp": ("dmpmanifold.estimators.baselines", "GaussianProcessBaseline"),
    "kernel_ridge": ("dmpmanifold.estimators.baselines", "KernelRidgeBaseline"),
    "knn": ("dmpmanifold.estimators.baselines", "KNNBaseline"),
    "linear": ("dmpmanifold.estimators.baselines", "LinearExtrapolationBaseline"),
    "gmr": ("dmpmanifold.estimators.baselines", "GMRBaseline"),
}

#: what each method is, for the command line's help
METHOD_SUMMARIES: dict[str, str] = {
    "kernel": "the paper's Gaussian kernel estimation (Eqs. 3-4)",
    "dnn": "the paper's network",
    "gp": "Gaussian-process regression",
    "kernel_ridge": "kernel ridge regression",
    "knn": "k nearest neighbours",
    "linear": "linear extrapolation: a first-order Taylor expansion at one nominal training row (the "
              "baseline the paper's introduction argues holds only near it), not a least-squares plane",
    "gmr": "Gaussian mixture regression",
}


def estimator_for(method: str, **params: Any):
    """A fresh estimator for ``method`` (``kernel``, ``dnn``, ``gp``, ``kernel_ridge``, ``knn``, ``linear``, ``gmr``)."""
    if method not in METHODS:
        raise ValidationError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    module, name = METHODS[method]
    return getattr(importlib.import_module(module), name)(**params)


def method_of(estimator: Any) -> str:
    for method, (_, name) in METHODS.items():
        if type(estimator).__name__ == name:
            return method
    return type(estimator).__name__
