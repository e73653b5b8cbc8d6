"""What the package is, byte for byte: the fingerprint a Dask worker's package is compared by."""

from __future__ import annotations

import hashlib
from importlib import metadata
from pathlib import Path

__all__ = ["package_fingerprint", "library_versions", "library_versions_text", "NUMERIC_LIBRARIES"]

NUMERIC_LIBRARIES: tuple[str, ...] = ("numpy", "scipy", "mujoco", "torch", "scikit-learn", "pandas")
"""The distributions whose versions decide the numbers a run gives (linear algebra, the
simulator, the networks, the regressors, the CSV parser): a worker with another version of one
of them may give other bytes from the same package files."""

ABSENT = "absent"
"""The version :func:`library_versions` gives a distribution that is not installed."""


def library_versions() -> dict[str, str]:
    """The installed version of each of :data:`NUMERIC_LIBRARIES`, :data:`ABSENT` for a missing one.

    Read from the installed distributions' metadata, without importing them (``torch`` alone
    takes seconds to import).
    """
    versions = {}
    for name in NUMERIC_LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = ABSENT
    return versions


def library_versions_text() -> str:
    """:func:`library_versions` as the refusals name them: ``numpy 2.4.6, scipy 1.17.0, ...``."""
    return ", ".join(f"{name} {version}" for name, version in library_versions().items())


def package_fingerprint() -> str:
    """SHA-256 of this package's files and of the versions of the libraries that decide its numbers.

    The files: each one's path in the package and its bytes (sources and data). The version
    number says nothing of an editable install's local changes; two installs give the same
    numbers only if they hold the same files. Compiled caches (``__pycache__``) are left out.
    The libraries: :func:`library_versions` (``numpy==<its version>``, ..., ``torch==absent``
    where none is installed), since the same files on another NumPy or MuJoCo need not give
    the same bytes.
    """
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(b"\0libraries\0")
    for name, version in library_versions().items():
        digest.update(f"{name}=={version}".encode() + b"\0")
    return digest.hexdigest()
