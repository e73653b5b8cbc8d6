"""Versioned, pickle-free model files: a folder holding ``model.json`` and ``arrays.npz``.

Why a folder of JSON + npz: both are readable without running code (``np.load`` is called
with ``allow_pickle=False``), the JSON can be read by a person, and a SHA-256 over both
parts detects a truncated or hand-edited file. A save writes to a temporary folder beside
the target and renames it into place, so a crash never leaves a half-written model.

Layout::

    model/
      model.json   {"format": "dmpmanifold", "kind": ..., "format_version": ...,
                    "package_version": ..., "meta": {...}, "sha256": ...}
      arrays.npz   every numeric array, by name
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .errors import ModelFileError

MODEL_JSON = "model.json"
ARRAYS_NPZ = "arrays.npz"


def _package_version() -> str:
    from . import __version__

    return __version__


def _digest(meta_text: str, npz_bytes: bytes) -> str:
    h = hashlib.sha256()
    h.update(meta_text.encode("utf-8"))
    h.update(b"\0")
    h.update(npz_bytes)
    return h.hexdigest()


def _canonical(meta: Mapping[str, Any]) -> str:
    return json.dumps(meta, sort_keys=True, separators=(",", ":"), allow_nan=False)


def save_bundle(
    path: str | os.PathLike,
    kind: str,
    format_version: int,
    meta: Mapping[str, Any],
    arrays: Mapping[str, np.ndarray],
    *,
    overwrite: bool = True,
) -> Path:
    """Write a model folder atomically.

    Parameters
    ----------
    path : path-like
        Target folder (created; replaced if ``overwrite``).
    kind : str
        What the file holds (``"DMP"``, ``"KernelEstimator"``, ...); checked on load.
    format_version : int
        The version of ``kind``'s layout; a loader refuses any other.
    meta : mapping
        JSON-serialisable configuration (hyper-parameters, names, units).
    arrays : mapping of str to ndarray
        Numeric arrays; object arrays are refused.
    """
    target = Path(path)
    if target.exists() and not overwrite:
        raise FileExistsError(f"{target} exists (pass overwrite=True to replace it)")
    for key, arr in arrays.items():
        if np.asarray(arr).dtype == object:
            raise TypeError(f"array {key!r} has dtype object, which cannot be saved without pickle")
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    npz_bytes = buf.getvalue()
    meta_text = _canonical(meta)
    record = {
        "format": "dmpmanifold",
        "kind": kind,
        "format_version": int(format_version),
        "package_version": _package_version(),
        "meta": json.loads(meta_text),
        "sha256": _digest(meta_text, npz_bytes),
    }
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        (tmp / ARRAYS_NPZ).write_bytes(npz_bytes)
        (tmp / MODEL_JSON).write_text(json.dumps(record, indent=2, allow_nan=False) + "\n")
        if target.exists():
            old = target.with_name(f".{target.name}.old")
            if old.exists():
                shutil.rmtree(old)
            target.rename(old)
            tmp.rename(target)
            shutil.rmtree(old)
        else:
            tmp.rename(target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


def load_bundle(
    path: str | os.PathLike, kind: str | tuple[str, ...], format_version: int
) -> tuple[dict[str, Any], dict[str, np.ndarray], str]:
    """Read a model folder written by :func:`save_bundle`, checking kind, version and checksum.

    Returns
    -------
    meta : dict
    arrays : dict of str to ndarray
    kind : str
        The kind found in the file (useful when several kinds are accepted).

    Raises
    ------
    ModelFileError
        Missing parts, malformed JSON, another kind or format version, or a checksum mismatch.
    """
    folder = Path(path)
    kinds = (kind,) if isinstance(kind, str) else tuple(kind)
    json_path = folder / MODEL_JSON
    npz_path = folder / ARRAYS_NPZ
    if not folder.is_dir():
        raise ModelFileError(f"{folder} is not a dmpmanifold model folder (expected a folder with {MODEL_JSON})")
    for p in (json_path, npz_path):
        if not p.is_file():
            raise ModelFileError(f"{folder} is incomplete: {p.name} is missing")
    try:
        record = json.loads(json_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{json_path} is not valid JSON ({exc}); the file is truncated or edited") from None
    if not isinstance(record, dict) or record.get("format") != "dmpmanifold":
        raise ModelFileError(f"{json_path} is not a dmpmanifold model file")
    found_kind = record.get("kind")
    if found_kind not in kinds:
        raise ModelFileError(f"{folder} holds a {found_kind!r}, expected {' or '.join(map(repr, kinds))}")
    found_version = record.get("format_version")
    if found_version != format_version:
        raise ModelFileError(
            f"{folder} has format_version {found_version!r}; this dmpmanifold "
            f"({_package_version()}) reads {found_kind} format_version {format_version} only"
        )
    meta = record.get("meta")
    if not isinstance(meta, dict):
        raise ModelFileError(f"{json_path} has no 'meta' record")
    npz_bytes = npz_path.read_bytes()
    if record.get("sha256") != _digest(_canonical(meta), npz_bytes):
        raise ModelFileError(f"{folder} failed its checksum: {MODEL_JSON} or {ARRAYS_NPZ} was edited or truncated")
    try:
        with np.load(io.BytesIO(npz_bytes), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (ValueError, OSError, zipfile.BadZipFile) as exc:
        raise ModelFileError(f"{npz_path} cannot be read without pickle: {exc}") from None
    return meta, arrays, found_kind


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file and a rename."""
    return atomic_write_bytes(path, text.encode("utf-8"))
