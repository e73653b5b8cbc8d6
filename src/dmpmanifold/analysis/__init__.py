"""analysis stage of dmpmanifold: the paper's pre-learning look at the parameter manifold.

:func:`analyze` runs PCA, LLE, a local intrinsic-dimension estimate, a dispersion read-out and
the regression-grouping suggestion on a task/meta table; :func:`save_analysis` writes the
summary and the figures (Figs. 4-6 of the paper). The figure functions live in
:mod:`dmpmanifold.analysis.figures` and are imported lazily, so that ``analyze`` does not load
matplotlib.
"""

from __future__ import annotations

import importlib
from typing import Any

from .manifold import (
    DEFAULT_COUPLING_THRESHOLD,
    DEFAULT_LLE_NEIGHBORS,
    DEFAULT_N_BINS,
    Dispersion,
    ManifoldAnalysis,
    analyze,
    minimum_rows,
    read_data,
)
from .output import save_analysis

_FIGURES = ("plot_explained_variance", "plot_loadings", "plot_embeddings", "save_figures", "display_name")


def __getattr__(name: str) -> Any:
    if name in _FIGURES:
        return getattr(importlib.import_module(f"{__name__}.figures"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DEFAULT_COUPLING_THRESHOLD",
    "DEFAULT_LLE_NEIGHBORS",
    "DEFAULT_N_BINS",
    "Dispersion",
    "ManifoldAnalysis",
    "analyze",
    "minimum_rows",
    "read_data",
    "save_analysis",
    *_FIGURES,
]
