"""Helpers shared by sub-commands: JSON output, flight-model choices."""

from __future__ import annotations

import json
from typing import Any

from .._json import to_jsonable


def print_json(obj: Any) -> None:
    print(json.dumps(to_jsonable(obj), indent=2, allow_nan=False))
