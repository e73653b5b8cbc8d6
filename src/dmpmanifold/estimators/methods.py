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
