"""Configuration of the study: a TOML file (``default.toml`` ships with the package).

Every step's cache key is a hash of the settings it depends on plus the package version,
so changing one setting re-runs only what it affects.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import ValidationError
from ..task.flight import FLIGHT_MODELS, THROW_MODELS


@dataclass(frozen=True)
class StudyConfig:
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

    def __post_init__(self) -> None:
        for f in self.flights:
            if f not in FLIGHT_MODELS:
                raise ValidationError(f"flights: {f!r} is not a flight model ({', '.join(FLIGHT_MODELS)})")
        if self.table1_robot_flight not in THROW_MODELS:
            raise ValidationError(f"table1.robot_flight: unknown flight model {self.table1_robot_flight!r}")
        if any(q < 2 for q in self.sizes_q) or self.kernels_train_q < 2:
            raise ValidationError("sizes.q and kernels.train_q need at least 2 values per axis")
        if any(k < 1 for k in self.kernels_k):
            raise ValidationError("kernels.k must be >= 1")

    @classmethod
    def from_toml(cls, path: str | Path | None = None) -> "StudyConfig":
        """Read a study file; ``None`` reads the shipped ``default.toml``."""
        if path is None:
            text = resources.files("dmpmanifold.study").joinpath("default.toml").read_text()
            source = "default.toml"
        else:
            p = Path(path)
            if not p.is_file():
                raise FileNotFoundError(f"study config {p} does not exist")
            text, source = p.read_text(), str(p)
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ValidationError(f"{source}: not valid TOML: {exc}") from None
        return cls.from_dict(raw, source)

    @classmethod
    def from_dict(cls, raw: dict[str, Any], source: str = "config") -> "StudyConfig":
        flat: dict[str, Any] = {}
        known_sections = {"complexity", "kernels", "sizes", "dnn", "table1", "quick"}
        for key, value in raw.items():
            if isinstance(value, dict) and key in known_sections:
                if key == "quick":
                    flat["quick_overrides"] = dict(value)
                    continue
                for sub, v in value.items():
                    flat[f"{key}_{sub}"] = v
            else:
                flat[key] = value
        # settings whose section prefix is not part of the field name
        for alias, name in (("complexity_lle_neighbors", "lle_neighbors"), ("sizes_baselines", "baselines")):
            if alias in flat:
                flat[name] = flat.pop(alias)
        names = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(flat) - names)
        if unknown:
            raise ValidationError(f"{source}: unknown setting(s) {unknown}")
        for k, v in list(flat.items()):
            if isinstance(v, list):
                flat[k] = tuple(v)
        return cls(**flat)

    def with_quick(self) -> "StudyConfig":
        """The reduced study of ``--quick``: the ``[quick]`` settings replace the full ones."""
        over = {k: tuple(v) if isinstance(v, list) else v for k, v in self.quick_overrides.items()}
        unknown = sorted(set(over) - set(self.__dataclass_fields__))
        if unknown:
            raise ValidationError(f"[quick]: unknown setting(s) {unknown}")
        return replace(self, quick=True, **over)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("quick_overrides")
        return json.loads(json.dumps(d))

    def worker_dict(self) -> dict[str, Any]:
        """The settings as plain values for ``StudyConfig(**d)`` in a worker process."""
        return dict(self.to_dict(), quick_overrides={})

    def fingerprint(self, *keys: str) -> str:
        """Hash of the named settings (all if none), the package version and the throw design.

        The typical throw (the default :class:`~dmpmanifold.task.throw.ThrowConfig`) shapes
        every simulated number, so a changed design must not reuse cached results.
        """
        from .. import __version__
        from ..task.throw import ThrowConfig

        d = self.to_dict()
        chosen = {k: d[k] for k in keys} if keys else d
        chosen["__version__"] = __version__
        chosen["__task__"] = ThrowConfig().to_dict()
        return hashlib.sha256(json.dumps(chosen, sort_keys=True).encode()).hexdigest()[:16]
