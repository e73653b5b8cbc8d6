"""Results cached by configuration, so an interrupted study resumes where it stopped.

Each unit of work (one model fitted and tested, one analysis) is stored as a JSON file named
by its step and the hash of the settings it depends on. ``fresh=True`` ignores what is there
(and overwrites it). Writes are atomic: a killed run leaves complete files or none.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..persistence import atomic_write_text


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

    def get(self, name: str, key: str) -> Any | None:
        """The cached result, or None (counted as a hit when found)."""
        p = self.path(name, key)
        if self.fresh or not p.is_file():
            return None
        try:
            value = json.loads(p.read_text())
        except json.JSONDecodeError:
            return None  # a foreign or damaged file: recompute it
        self.hits += 1
        return value

    def put(self, name: str, key: str, value: Any) -> None:
        """Store a freshly computed result (counted as a miss)."""
        atomic_write_text(self.path(name, key), json.dumps(value, allow_nan=False))
        self.misses += 1
