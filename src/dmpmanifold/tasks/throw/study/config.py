"""Configuration of the study: a TOML file (``default.toml`` ships with the package).

Every step's cache key is a hash of the settings it depends on plus the package version,
so changing one setting re-runs only what it affects.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ..designs import MAX_DESIGN_TUPLES
from ....errors import ValidationError
from ....estimators.methods import METHODS
from ..flight import FLIGHT_MODELS, THROW_MODELS
from ....study.settings import (TomlSettings, boolean, int_in, ints_in, name_from, names_from, optional_path,
                       positive_floats, table)


@dataclass(frozen=True)
class StudyConfig(TomlSettings):
    """All settings of ``dmpmanifold reproduce`` (see ``default.toml`` for their meaning)."""

    seed: int = 0
    flights: tuple[str, ...] = ("ballistic", "attenuated")
    test_n: int = 125
    complexity_n: int = 1000
    lle_neighbors: int = 12
    kernels_k: tuple[int, ...] = (2, 3, 4, 5, 6, 7)
    kernels_train_q: int = 5
    sizes_q: tuple[int, ...] = (2, 3, 4, 5, 6, 7, 8, 9, 10)
    sizes_n_kernels: dict[str, int] = field(default_factory=lambda: {"ballistic": 3, "attenuated": 4})
    baselines: tuple[str, ...] = ("gp", "kernel_ridge", "knn", "linear")
    dnn_hidden_layers: tuple[int, ...] = (3, 5, 7, 8)
    dnn_neurons: tuple[int, ...] = (10, 20, 32, 64)
    dnn_learning_rates: tuple[float, ...] = (0.01, 0.001, 0.0005)
    dnn_max_epochs: int = 1000
    dnn_patience: int = 10
    table1_robot_flight: str = "mujoco"
    table1_n_kernels: int = 3
    table1_sim_q: int = 5
    table1_robot_test_seed: int = 12
    table1_robot_train_csv: str | None = None
    table1_robot_test_csv: str | None = None
    quick: bool = False
    quick_overrides: dict[str, Any] = field(default_factory=dict)

    _SECTIONS = ("complexity", "kernels", "sizes", "dnn", "table1")
    _ALIASES = {"lle_neighbors": "complexity.lle_neighbors", "baselines": "sizes.baselines"}
    _LIST_FIELDS = ("flights", "kernels_k", "sizes_q", "baselines", "dnn_hidden_layers", "dnn_neurons",
                    "dnn_learning_rates")

    def __post_init__(self) -> None:
        self.check_fields()
        if self.complexity_n <= self.lle_neighbors:
            raise ValidationError(
                f"complexity.n ({self.complexity_n}) must exceed complexity.lle_neighbors ({self.lle_neighbors})"
            )
        self.check_quick()

    @classmethod
    def from_toml(cls, path: str | Path | None = None) -> "StudyConfig":
        """Read a study file; ``None`` reads the shipped ``default.toml``."""
        if path is None:
            return cls.from_toml_text(resources.files(__package__).joinpath("default.toml").read_text(),
                                      "default.toml")
        return cls.read_toml(path)

    def worker_dict(self) -> dict[str, Any]:
        """The settings as plain values for ``StudyConfig(**d)`` in a worker process."""
        return dict(self.to_dict(), quick_overrides={})

    def fingerprint(self, *keys: str) -> str:
        """Hash of the named settings (all if none), the package version and the throw design.

        The typical throw (the default :class:`~dmpmanifold.tasks.throw.throw.ThrowConfig`) shapes
        every simulated number, so a changed design must not reuse cached results.
        """
        from .... import __version__
        from ..throw import ThrowConfig

        d = self.to_dict()
        chosen = {k: d[k] for k in keys} if keys else d
        chosen["__version__"] = __version__
        chosen["__task__"] = ThrowConfig().to_dict()
        return hashlib.sha256(json.dumps(chosen, sort_keys=True).encode()).hexdigest()[:16]


# --------------------------------------------------------------------------------------------
# the checks of every setting
# --------------------------------------------------------------------------------------------
MAX_TEST_N: int = MAX_DESIGN_TUPLES
"""Largest test / complexity set (throws)."""
MAX_COMPLEXITY_N: int = 100_000
"""Largest uniform set of the manifold analysis (LLE is quadratic in memory beyond that)."""
MAX_KERNELS_K: int = 20
"""Most kernels per axis (20^3 = 8000 kernels)."""
MAX_DNN_LAYERS: int = 100
MAX_DNN_NEURONS: int = 10_000
MAX_DNN_EPOCHS: int = 1_000_000
_MAX_Q = round(MAX_DESIGN_TUPLES ** (1 / 3))


def _kernels_per_flight(v: Any) -> str:
    if not isinstance(v, dict) or not v:
        return "must be a table of flight model = kernels per axis"
    for k, n in v.items():
        if k not in THROW_MODELS:
            return f"names an unknown flight model {k!r}"
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_KERNELS_K:
            return f"must map each flight to an integer in 1 .. {MAX_KERNELS_K}"
    return ""


_BASELINE_NAMES = tuple(m for m in METHODS if m not in ("kernel", "dnn"))

_CHECKS: dict[str, Any] = {
    "seed": int_in(0, 2**32 - 1),
    "flights": names_from(FLIGHT_MODELS),
    "test_n": int_in(2, MAX_TEST_N),
    "complexity_n": int_in(2, MAX_COMPLEXITY_N),
    "lle_neighbors": int_in(2, 1000),
    "kernels_k": ints_in(1, MAX_KERNELS_K, unique=True),
    "kernels_train_q": int_in(2, _MAX_Q),
    "sizes_q": ints_in(2, _MAX_Q, unique=True),
    "sizes_n_kernels": _kernels_per_flight,
    "baselines": names_from(_BASELINE_NAMES, empty_ok=True),
    "dnn_hidden_layers": ints_in(1, MAX_DNN_LAYERS, unique=True),
    "dnn_neurons": ints_in(1, MAX_DNN_NEURONS, unique=True),
    "dnn_learning_rates": positive_floats,
    "dnn_max_epochs": int_in(1, MAX_DNN_EPOCHS),
    "dnn_patience": int_in(1, MAX_DNN_EPOCHS),
    "table1_robot_flight": name_from(THROW_MODELS),
    "table1_n_kernels": int_in(1, MAX_KERNELS_K),
    "table1_sim_q": int_in(2, _MAX_Q),
    "table1_robot_test_seed": int_in(0, 2**32 - 1),
    "table1_robot_train_csv": optional_path,
    "table1_robot_test_csv": optional_path,
    "quick": boolean,
    "quick_overrides": table,
}

StudyConfig._CHECKS = _CHECKS
