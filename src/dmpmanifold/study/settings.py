"""Study settings from TOML: one mechanism for every study (the throw's, any task's).

A study's settings are a frozen dataclass whose fields are the TOML keys with their section
prefixed (``[sizes] q`` is the field ``sizes_q``). :class:`TomlSettings` reads the file,
flattens the sections, refuses unknown keys, checks every field with the class's ``_CHECKS``
before any work starts (a wrong type found after minutes of fitting is what this prevents),
and applies the ``[quick]`` table of ``--quick``. The check builders below return ``""`` for
a good value and otherwise what is wrong, so that the message can name the setting as it is
written in the file.
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any, Callable, ClassVar

from ..errors import ValidationError

Check = Callable[[Any], str]


# --------------------------------------------------------------------------------------------
# check builders
# --------------------------------------------------------------------------------------------
def int_in(lo: int, hi: int | None = None) -> Check:
    """An integer in ``lo .. hi`` (no upper bound if ``hi`` is None); booleans are refused."""

    def check(v: Any) -> str:
        if isinstance(v, bool) or not isinstance(v, int):
            return "must be an integer"
        if v < lo or (hi is not None and v > hi):
            return f"must be an integer in {lo} .. {hi}" if hi is not None else f"must be an integer >= {lo}"
        return ""

    return check


def ints_in(lo: int, hi: int, unique: bool = False) -> Check:
    """A non-empty list of integers in ``lo .. hi`` (each at most once if ``unique``)."""

    def check(v: Any) -> str:
        if not isinstance(v, tuple) or not v or any(isinstance(x, bool) or not isinstance(x, int) for x in v):
            return f"must be a non-empty list of integers in {lo} .. {hi}"
        if any(not lo <= x <= hi for x in v):
            return f"must hold integers in {lo} .. {hi}"
        if unique and len(set(v)) != len(v):
            return "names a value twice"
        return ""

    return check


def positive_floats(v: Any) -> str:
    """A non-empty list of finite numbers in (0, 10] (learning rates)."""
    if not isinstance(v, tuple) or not v or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
        return "must be a non-empty list of numbers"
    if any(not (math.isfinite(x) and 0 < x <= 10) for x in v):
        return "must hold finite numbers in (0, 10]"
    return ""


def names_from(allowed: tuple[str, ...], empty_ok: bool = False) -> Check:
    """A list of distinct names from ``allowed`` (non-empty unless ``empty_ok``)."""

    def check(v: Any) -> str:
        if not isinstance(v, tuple) or (not v and not empty_ok) or any(not isinstance(x, str) for x in v):
            return f"must be a {'' if empty_ok else 'non-empty '}list of names from {', '.join(allowed)}"
        bad = [x for x in v if x not in allowed]
        if bad:
            return f"has unknown name(s) {bad} (choose from {', '.join(allowed)})"
        if len(set(v)) != len(v):
            return "names an entry twice"
        return ""

    return check


def name_from(allowed: tuple[str, ...]) -> Check:
    """One name from ``allowed``."""

    def check(v: Any) -> str:
        return "" if isinstance(v, str) and v in allowed else f"must be one of {', '.join(allowed)}"

    return check


def optional_path(v: Any) -> str:
    """None or a non-empty string."""
    return "" if v is None or (isinstance(v, str) and v) else "must be a file path (a string)"


def boolean(v: Any) -> str:
    return "" if isinstance(v, bool) else "must be true or false"


def table(v: Any) -> str:
    return "" if isinstance(v, dict) else "must be a table"


# --------------------------------------------------------------------------------------------
# the mechanism
# --------------------------------------------------------------------------------------------
class TomlSettings:
    """Reading, checking and ``--quick`` for a frozen dataclass of study settings.

    A subclass (a ``@dataclass(frozen=True)``) has the fields ``quick: bool`` and
    ``quick_overrides: dict`` and sets, as plain class attributes:

    ``_SECTIONS``
        TOML sections whose keys become ``<section>_<key>`` fields.
    ``_ALIASES``
        field -> its TOML name where that is not ``<section>.<key>`` of the field name
        (``"lle_neighbors": "complexity.lle_neighbors"``).
    ``_CHECKS``
        field -> check (a :data:`Check`), for every field.
    ``_LIST_FIELDS``
        fields given as TOML lists (stored as tuples, so the settings hash and compare).
    """

    _SECTIONS: ClassVar[tuple[str, ...]] = ()
    _ALIASES: ClassVar[dict[str, str]] = {}
    _CHECKS: ClassVar[dict[str, Check]] = {}
    _LIST_FIELDS: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def toml_name(cls, field_name: str) -> str:
        """The setting as written in the TOML file (``sizes.q`` for the field ``sizes_q``)."""
        if field_name == "quick_overrides":
            return "[quick]"
        if field_name in cls._ALIASES:
            return cls._ALIASES[field_name]
        for sec in cls._SECTIONS:
            if field_name.startswith(sec + "_"):
                return f"{sec}.{field_name[len(sec) + 1:]}"
        return field_name

    def check_fields(self) -> None:
        """Lists to tuples, then every field's check; call from ``__post_init__``.

        Raises
        ------
        ValidationError
            Naming the first bad setting as written in the file, and its value.
        """
        for name in self._LIST_FIELDS:
            value = getattr(self, name)
            if isinstance(value, list):  # from JSON (worker processes) or a caller: same meaning
                object.__setattr__(self, name, tuple(value))
        for name, check in self._CHECKS.items():
            value = getattr(self, name)
            problem = check(value)
            if problem:
                raise ValidationError(f"{self.toml_name(name)} {problem}, got {value!r}")

    def check_quick(self) -> None:
        """The ``[quick]`` table must name known settings and give a valid reduced study."""
        if not self.quick_overrides:
            return
        unknown = sorted(set(self.quick_overrides) - set(self.__dataclass_fields__) - {"quick", "quick_overrides"})
        if unknown:
            raise ValidationError(f"[quick]: unknown setting(s) {unknown}")
        try:
            self.with_quick()
        except ValidationError as exc:
            raise ValidationError(f"[quick]: {exc}") from None

    @classmethod
    def from_toml_text(cls, text: str, source: str = "study config"):
        """Parse a study file's text; ``source`` names it in error messages."""
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ValidationError(f"{source}: not valid TOML: {exc}") from None
        except RecursionError:  # arrays nested past the parser's recursion limit: a traceback
            raise ValidationError(f"{source}: nested too deeply to be a study config") from None
        return cls.from_dict(raw, source)

    @classmethod
    def read_toml(cls, path: str | os.PathLike):
        """Read a study file from disk."""
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"study config {p} does not exist")
        try:
            # utf-8-sig: Notepad saves UTF-8 with a byte-order mark, which tomllib refused as an
            # "Invalid statement (at line 1, column 1)" (the task file reader strips it too)
            text = p.read_text(encoding="utf-8-sig")
        except UnicodeDecodeError:
            raise ValidationError(f"{p}: not a text (TOML) file") from None
        return cls.from_toml_text(text, str(p))

    @classmethod
    def written_fields(cls, path: str | os.PathLike) -> set[str]:
        """The fields a study file sets itself (``[quick]`` not counted); read it with :meth:`read_toml` first."""
        raw = tomllib.loads(Path(path).read_text(encoding="utf-8-sig"))
        return set(cls._flatten(raw)[0]) - {"quick_overrides"}

    @classmethod
    def _flatten(cls, raw: dict[str, Any]) -> tuple[dict[str, Any], dict[str, str]]:
        """A parsed TOML document's settings by field name (sections and aliases resolved), and
        each one's name as written in the file (``sizes.baselines``, ``[table1]``)."""
        flat: dict[str, Any] = {}
        written_as: dict[str, str] = {}
        for key, value in raw.items():
            if key == "quick" and isinstance(value, dict):
                flat["quick_overrides"] = dict(value)
            elif key in cls._SECTIONS and isinstance(value, dict):
                for sub, v in value.items():
                    flat[f"{key}_{sub}"] = v
                    written_as[f"{key}_{sub}"] = f"{key}.{sub}"
            else:
                flat[key] = value
                written_as[key] = f"[{key}]" if isinstance(value, dict) else key
        for name, toml in cls._ALIASES.items():
            written = toml.replace(".", "_")
            if written in flat:
                flat[name] = flat.pop(written)
                written_as[name] = written_as.pop(written, toml)
        return flat, written_as

    @classmethod
    def from_dict(cls, raw: dict[str, Any], source: str = "config"):
        """Settings from a parsed TOML document (sections flattened into field names)."""
        flat, written_as = cls._flatten(raw)
        # named as written in the file: a flattened field name (sizes_baselines) is no key of it
        unknown = sorted(written_as.get(k, k) for k in set(flat) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValidationError(f"{source}: unknown setting(s) {unknown}")
        flat = {k: tuple(v) if isinstance(v, list) else v for k, v in flat.items()}
        try:
            return cls(**flat)
        except ValidationError as exc:
            raise ValidationError(f"{source}: {exc}") from None

    def with_quick(self):
        """The reduced study of ``--quick``: the ``[quick]`` settings (field names) replace the full ones."""
        over = {k: tuple(v) if isinstance(v, list) else v for k, v in self.quick_overrides.items()}
        unknown = sorted(set(over) - set(self.__dataclass_fields__) - {"quick", "quick_overrides"})
        if unknown:
            raise ValidationError(f"[quick]: unknown setting(s) {unknown}")
        return replace(self, quick=True, quick_overrides={}, **over)

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain JSON values, without the ``[quick]`` table."""
        d = asdict(self)
        d.pop("quick_overrides")
        return json.loads(json.dumps(d))
