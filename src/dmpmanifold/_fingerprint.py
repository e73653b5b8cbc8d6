"""What the package is, byte for byte: the fingerprint a Dask worker's package is compared by."""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["package_fingerprint"]


def package_fingerprint() -> str:
    """SHA-256 of this package's files (sources and data: each one's path in the package and its bytes).

    The version number says nothing of an editable install's local changes; two installs give
    the same numbers only if they hold the same files. Compiled caches (``__pycache__``) are left out.
    """
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()
