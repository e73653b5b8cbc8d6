"""Results cached by configuration, so an interrupted study resumes where it stopped.

Each unit of work (one model fitted and tested, one analysis) is stored as a JSON file named
by its step and the hash of the settings it depends on, holding a small envelope::

    {"cache_format": 1, "name": "sizes", "key": "<hash>-ballistic-kernel-5", "value": {...}}

Anything else at that path -- binary junk, ``{}``, a list, another envelope's key, a value
that is not a record, a file too large to be ours -- is a miss: the unit is recomputed and the
file overwritten, never trusted and never fatal. ``fresh=True`` ignores what is there (and
overwrites it). Writes are atomic: a killed run leaves complete files or none.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable

from ..persistence import atomic_write_text, read_small_json

CACHE_FORMAT = 1
MAX_CACHE_FILE_BYTES: int = 64 * 2**20
"""Largest cache file read (64 MiB; a unit's record is kilobytes)."""


def read_cache_record(path: str | os.PathLike) -> dict[str, Any] | None:
    """The envelope in ``path`` if it is a cache record :meth:`StepCache.put` wrote, else None."""
    record = read_small_json(path, limit=MAX_CACHE_FILE_BYTES)
    if (
        isinstance(record, dict)
        and record.get("cache_format") == CACHE_FORMAT
        and isinstance(record.get("name"), str)
        and isinstance(record.get("key"), str)
        and isinstance(record.get("value"), dict)
    ):
        return record
    return None


class StepCache:
    """A folder of cached step results.

    Parameters
    ----------
    folder : path
        Where the JSON files live (created).
    fresh : bool
        Recompute everything, ignoring cached files.
    """

    def __init__(self, folder: str | Path, fresh: bool = False):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.fresh = fresh
        self.hits = 0
        self.misses = 0

    def path(self, name: str, key: str) -> Path:
        return self.folder / f"{name}-{key}.json"

    def get(self, name: str, key: str, valid: Callable[[Any], bool] | None = None) -> Any | None:
        """The cached result, or None for a miss (counted as a hit when found).

        ``valid(value)``, when given, must hold for the result to be used: a result whose
        files beside it no longer match (another run redrew them) is a miss, not a hit.
        """
        p = self.path(name, key)
        if self.fresh:
            return None
        record = read_cache_record(p)  # None: a foreign or damaged file, recomputed
        if record is None or record["name"] != name or record["key"] != key:
            return None
        if valid is not None and not valid(record["value"]):
            return None
        self.hits += 1
        return record["value"]

    def put(self, name: str, key: str, value: Any) -> None:
        """Store a freshly computed result (counted as a miss)."""
        record = {"cache_format": CACHE_FORMAT, "name": name, "key": key, "value": value}
        atomic_write_text(self.path(name, key), json.dumps(record, allow_nan=False))
        self.misses += 1
