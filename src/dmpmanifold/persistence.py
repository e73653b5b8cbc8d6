"""Versioned, pickle-free model files: a folder holding ``model.json`` and ``arrays.npz``.

Why a folder of JSON + npz: both are readable without running code (``np.load`` is called
with ``allow_pickle=False``), the JSON can be read by a person, and a SHA-256 over both
parts detects a truncated or hand-edited file.

Layout::

    model/
      model.json   {"format": "dmpmanifold", "kind": ..., "format_version": ...,
                    "package_version": ..., "meta": {...}, "sha256": ...}
      arrays.npz   every numeric array, by name

Writing never destroys a user's files and never leaves half a model:

- :func:`save_bundle` replaces only what is recognisably ours (:func:`is_model_folder`:
  a real folder holding ``model.json`` -- a dmpmanifold model record -- and at most
  ``arrays.npz`` beside it), or an empty folder; anything else is refused unless
  ``force=True``. The new model is written to a temporary folder beside the target and
  swapped in with ``renameat2(RENAME_EXCHANGE)`` (Linux), so the path holds the old or the
  new model at every moment; where that call is unavailable it falls back to renaming the
  old model aside, then the new one in (a crash between the two renames leaves the old
  model at the hidden aside name).
- :func:`atomic_write_bytes` writes a temporary file and renames it over the target.
- The new files are flushed to disk (``fsync``) before the rename, and the folder holding
  the new name after it, so that after a power loss the name holds the old or the whole new
  content, never an empty file.
- :func:`check_output_folder` with ``ours`` lets a command write its files into an existing
  folder only if it is empty or carries the mark of its kind (an analysis's ``summary.json``,
  a study report's mark), never into a folder of the user's own files.
- Everything written honours the process umask (``mkstemp``/``mkdtemp`` would give
  0600/0700, unreadable to a robot controller or web server running as another user).

Reading uses bounded memory: the two files are capped at :data:`MAX_MODEL_JSON_BYTES` and
:data:`MAX_ARRAYS_NPZ_BYTES`, must be regular files inside the folder (a symbolic link out
of it is refused), every npz member's declared shape and dtype are checked against the
caps before it is read, and only stored or deflated members are accepted.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import hashlib
import io
import json
import math
import os
import shutil
import stat
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from .errors import ModelFileError, ValidationError

MODEL_JSON = "model.json"
ARRAYS_NPZ = "arrays.npz"

MAX_MODEL_JSON_BYTES: int = 64 * 2**20
"""Largest ``model.json`` read (64 MiB; a fitted map's is a few kB)."""

MAX_ARRAYS_NPZ_BYTES: int = 256 * 2**20
"""Largest ``arrays.npz`` read, and the cap on the arrays' total declared size (256 MiB)."""

_ZIP_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflated"}

# Linux renameat2(2) flags/constants (<linux/fs.h>, <fcntl.h>)
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _package_version() -> str:
    from . import __version__

    return __version__


def _digest(meta_text: str, npz_bytes: bytes) -> str:
    h = hashlib.sha256()
    h.update(meta_text.encode("utf-8"))
    h.update(b"\0")
    h.update(npz_bytes)
    return h.hexdigest()


#: deepest nesting of a user's record (``info``) accepted for a model file: JSON decoders
#: recurse per level, so a deeper record could be written but not read back.
MAX_RECORD_DEPTH: int = 64


def json_record(value: Any, name: str, *, max_depth: int = MAX_RECORD_DEPTH) -> Any:
    """``value`` as plain JSON values that :func:`save_bundle` can write, or raise naming the path.

    A user's record (a map's ``info``) is checked when it is handed over rather than when the
    model is saved, so that ``fit`` refuses what ``save`` could not write, and the refusal
    names the offending entry instead of surfacing as a ``json`` error at save time.

    Parameters
    ----------
    value : Any
        The record: dicts with string keys, lists or tuples (written as lists), strings,
        booleans, None and finite real numbers (NumPy scalars are converted to Python ones).
    name : str
        The argument's name (``"info"``), the root of the key paths in the messages.
    max_depth : int
        Deepest nesting accepted (:data:`MAX_RECORD_DEPTH`).

    Returns
    -------
    Any
        A copy of ``value`` made of ``dict``, ``list``, ``str``, ``bool``, ``int``, ``float``
        and ``None`` only, equal in value.

    Raises
    ------
    ValidationError
        A non-string key, NaN or infinity, an array or another object, or nesting deeper
        than ``max_depth``; the message names the entry (``info['data_metadata']['q']``).
    """

    def conv(v: Any, where: str, depth: int) -> Any:
        if v is None or isinstance(v, (str, bool)):
            return v
        if isinstance(v, np.bool_):
            return bool(v)
        if isinstance(v, (int, np.integer)):
            return int(v)
        if isinstance(v, (float, np.floating)):
            x = float(v)
            if not math.isfinite(x):  # JSON has no NaN/inf: save_bundle writes allow_nan=False
                raise ValidationError(f"{where} must be a finite number (JSON has no NaN or infinity), got {v!r}")
            return x
        if depth >= max_depth:
            raise ValidationError(f"{where} is nested more than {max_depth} levels deep")
        if isinstance(v, Mapping):
            out = {}
            for k, x in v.items():
                # JSON keys are strings: json would turn 1 into "1" (read back as another key)
                # and cannot sort keys of mixed types at all
                if not isinstance(k, str):
                    raise ValidationError(f"{where} has key {k!r} of type {type(k).__name__}; keys must be strings")
                out[k] = conv(x, f"{where}[{k!r}]", depth + 1)
            return out
        if isinstance(v, (list, tuple)):
            return [conv(x, f"{where}[{i}]", depth + 1) for i, x in enumerate(v)]
        hint = " (convert it with .tolist())" if isinstance(v, np.ndarray) else ""
        raise ValidationError(
            f"{where} holds a value of type {type(v).__name__}, which a model file cannot hold{hint}; use dicts with "
            "string keys, lists, strings, booleans, None and finite numbers"
        )

    return conv(value, name, 0)


def _nonfinite_entry(value: Any, where: str, _open: frozenset[int] = frozenset()) -> tuple[str, float] | None:
    """The first NaN or infinity in a record as ``(path, value)``, the path as
    :func:`json_record` names it (``meta['task']['box'][1]``); None if there is none.
    A container inside itself (which json refuses as circular) is not entered again."""
    if isinstance(value, (float, np.floating)):
        return None if math.isfinite(float(value)) else (where, float(value))
    if isinstance(value, Mapping):
        items: Iterable[tuple[Any, Any]] = value.items()
    elif isinstance(value, (list, tuple)):
        items = enumerate(value)
    else:
        return None
    if id(value) in _open:
        return None
    inside = _open | {id(value)}
    for key, item in items:
        found = _nonfinite_entry(item, f"{where}[{key!r}]", inside)
        if found is not None:
            return found
    return None


def _canonical(meta: Mapping[str, Any]) -> str:
    return json.dumps(meta, sort_keys=True, separators=(",", ":"), allow_nan=False)


# --------------------------------------------------------------------------------------------
# permissions
# --------------------------------------------------------------------------------------------
def current_umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux ``/proc``)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    # elsewhere the only way to read it is to set it (racy across threads, but brief)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Mode of a new file under the umask (0644 with umask 022)."""
    return 0o666 & ~current_umask()


def folder_mode() -> int:
    """Mode of a new folder under the umask (0755 with umask 022)."""
    return 0o777 & ~current_umask()


def make_temp_folder(target: Path) -> Path:
    """A hidden temporary folder beside ``target``, with the umask's folder mode."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    os.chmod(tmp, folder_mode())
    return tmp


# --------------------------------------------------------------------------------------------
# output paths
# --------------------------------------------------------------------------------------------
def check_output_file(path: str | os.PathLike, what: str = "output", suffixes: Iterable[str] | None = None) -> Path:
    """Refuse an output-file path that cannot be written, before any work is done.

    Checks the extension (if ``suffixes`` is given), that the path is not a folder, and
    that its parent exists or can be created (no part of it is a file) and is writable.

    Raises
    ------
    ValidationError
        Naming the path and why it cannot be written.
    """
    _refuse_empty(path, what, "file")
    target = Path(path)
    if suffixes is not None:
        allowed = tuple(s.lower() for s in suffixes)
        if target.suffix.lower() not in allowed:
            raise ValidationError(
                f"{what} {target}: must end in {' or '.join(allowed)}, got {target.suffix or 'no extension'!r}"
            )
    if str(path) in (".", "..") or target.is_dir():
        raise ValidationError(f"{what} {target} is a folder; give a file name")
    _check_parent(target, what, path)
    if target.exists() and not target.is_file():
        raise ValidationError(f"{what} {target} exists and is not a regular file")
    return target


def check_output_folder(
    path: str | os.PathLike,
    what: str = "output folder",
    *,
    ours: Callable[[Path], bool] | None = None,
    kind: str = "",
) -> Path:
    """Refuse an output-folder path that is a file or whose parent cannot hold a folder.

    With ``ours``, an existing folder is also refused unless it is empty or ``ours(folder)``
    says dmpmanifold wrote it (the mark a kind of output folder carries). A command writes
    its own files into such a folder beside whatever is there, so without this a user's
    folder (``--out ~``, or a ``report`` folder of their own notes) would be mixed with
    outputs and its same-named files (``report.md``, ``summary.json``) replaced.

    Parameters
    ----------
    ours : callable, optional
        ``ours(folder) -> bool``: whether the existing, non-empty ``folder`` is one
        dmpmanifold wrote.
    kind : str
        What such a folder is and what marks it, for the message, e.g. ``"an analysis folder
        (one holds the summary.json analyze writes)"``.

    Raises
    ------
    ValidationError
        Naming the folder, what it is not, its first entries (the files in the way) and
        what to do.
    """
    _refuse_empty(path, what, "folder")
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise ValidationError(f"{what} {target} exists and is not a folder")
    _check_parent(target, what, path)
    if target.is_dir() and not os.access(target, os.W_OK):
        raise ValidationError(f"{what} {target} is not writable")
    if ours is not None and target.is_dir():
        try:
            names = sorted(os.listdir(target))
        except OSError as exc:
            raise ValidationError(f"{what} {target} cannot be listed ({exc.strerror})") from None
        if names and not ours(target):
            shown = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
            raise ValidationError(
                f"{what} {target} is not {kind} and holds other files ({shown}), so nothing is written into it: "
                "give a new or empty folder, or move those files out"
            )
    return target


def read_small_json(path: str | os.PathLike, limit: int = 2**20) -> Any:
    """The JSON value in the regular file ``path`` of at most ``limit`` bytes, else None.

    For recognising a record dmpmanifold wrote (a folder's mark, a cache entry): a missing,
    oversized, undecodable or malformed file is simply not one, never an error.
    """
    p = Path(path)
    try:
        if not p.is_file() or p.stat().st_size > limit:
            return None
        return json.loads(p.read_bytes().decode("utf-8"))
    except (ValueError, UnicodeDecodeError, RecursionError, OSError):
        return None


def _refuse_empty(path: str | os.PathLike, what: str, kind: str) -> None:
    # Path("") is "." (the working folder): an empty value (--out "", an unset variable) was
    # taken for it and named "--out ." in the message
    if isinstance(path, str) and path == "":
        raise ValidationError(f"{what} is empty; give a {kind} path")


def _check_parent(target: Path, what: str, given: str | os.PathLike | None = None) -> None:
    parent = target.absolute().parent
    probe = parent
    # the first existing ancestor must be a writable folder, everything below it is created
    while not probe.exists():
        if probe.is_symlink():
            raise ValidationError(f"{what} {target}: {probe} is a broken symbolic link")
        probe = probe.parent
    if not probe.is_dir():
        raise ValidationError(f"{what} {target}: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ValidationError(f"{what} {target}: folder {probe} is not writable")
    # os.access answers by the permission bits, which a pseudo file system (/proc, /sys) or a
    # read-only mount does not honour: the write failed after the work as a bare OSError
    # ("/proc/x: No such file or directory") naming neither the flag nor the value
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".dmpmanifold-probe-", dir=probe))
    except OSError as exc:
        shown = os.fspath(given) if given is not None else str(target)
        raise ValidationError(f"{what} {shown}: nothing can be created in folder {probe} "
                              f"({exc.strerror or exc})") from None


# --------------------------------------------------------------------------------------------
# saving a model folder
# --------------------------------------------------------------------------------------------
def is_model_folder(path: str | os.PathLike) -> tuple[bool, str]:
    """Whether ``path`` is a model folder :func:`save_bundle` may replace, and why not.

    A model folder is a real folder (not a symbolic link) whose entries are ``model.json``
    and at most ``arrays.npz``, where ``model.json`` is a regular file of at most
    :data:`MAX_MODEL_JSON_BYTES` holding a JSON object with ``"format": "dmpmanifold"``.
    Its content need not load (a damaged model may be replaced by a good one).
    """
    p = Path(path)
    if p.is_symlink():
        return False, "it is a symbolic link"
    if not p.is_dir():
        return False, "it is a file, not a model folder"
    try:
        names = set(os.listdir(p))
    except OSError as exc:
        return False, f"it cannot be listed ({exc.strerror})"
    extra = sorted(names - {MODEL_JSON, ARRAYS_NPZ})
    if extra:
        return False, f"it holds files that are not part of a model: {extra[:5]}"
    j = p / MODEL_JSON
    if MODEL_JSON not in names or j.is_symlink() or not j.is_file():
        return False, f"it has no {MODEL_JSON}"
    if j.stat().st_size > MAX_MODEL_JSON_BYTES:
        return False, f"its {MODEL_JSON} is larger than a model's"
    try:
        record = json.loads(j.read_bytes())
    except (ValueError, RecursionError, OSError):
        return False, f"its {MODEL_JSON} is not a dmpmanifold model record"
    if not isinstance(record, dict) or record.get("format") != "dmpmanifold":
        return False, f"its {MODEL_JSON} is not a dmpmanifold model record"
    return True, ""


def check_bundle_target(path: str | os.PathLike, *, force: bool = False, what: str = "model folder") -> Path:
    """Refuse a model path that :func:`save_bundle` would refuse, before any work is done.

    Returns the path if it does not exist, is an empty folder, or is a model folder (or
    anything, with ``force``); raises :class:`ValidationError` naming it and why otherwise.
    ``what`` names the path in a message about its folder (a command's flag, ``--out``).
    """
    target = Path(path)
    if str(path) in ("", ".", ".."):
        raise ValidationError(f"model path {str(path)!r} is the working folder; give a new folder name")
    _check_parent(target, what, path)
    if target.exists() or target.is_symlink():
        if force:
            return target
        if target.is_dir() and not target.is_symlink():
            try:
                if not os.listdir(target):
                    return target
            except OSError:
                pass
        ok, why = is_model_folder(target)
        if not ok:
            raise ValidationError(
                f"{target} exists and is not a dmpmanifold model folder ({why}); "
                "refusing to replace it: choose another path or remove it yourself"
            )
    return target


def _renameat2_exchange() -> Any:
    if not hasattr(os, "uname") or os.uname().sysname != "Linux":
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
    fn.restype = ctypes.c_int
    return fn


_RENAMEAT2 = _renameat2_exchange()


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` atomically; False where the OS or file system cannot."""
    if _RENAMEAT2 is None:
        return False
    rc = _RENAMEAT2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


# what a file system that cannot flush a folder answers to fsync on one (e.g. some network
# and FUSE file systems): nothing to flush there, so not a failure of the write
_FSYNC_UNSUPPORTED = frozenset({errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP})


def _fsync_path(path: Path, directory: bool = False) -> None:
    # flush a folder's entries (the names of a rename) to disk; best effort: not every OS
    # opens folders, nor can every file system flush one. Any other failure (EIO) is raised:
    # the write may not survive a power loss, and the caller should hear of it
    try:
        fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in _FSYNC_UNSUPPORTED:
            raise
    finally:
        os.close(fd)


def _replace(tmp: Path, target: Path) -> None:
    """Put the finished folder ``tmp`` at ``target``; ``target`` holds old or new throughout.

    The parent folder is flushed afterwards, so that the new name survives a power loss.
    """
    _swap(tmp, target)
    _fsync_path(target.parent, directory=True)


def _swap(tmp: Path, target: Path) -> None:
    if not (target.exists() or target.is_symlink()):
        os.rename(tmp, target)
        return
    if _exchange(tmp, target):
        _remove(tmp)  # now the old model; a crash here leaves only a hidden leftover
        return
    # no atomic exchange here: old aside, new in, old removed (a crash between the two
    # renames leaves the old model at the aside name, and the error handler puts it back)
    aside = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
    aside.rmdir()
    os.rename(target, aside)
    try:
        os.rename(tmp, target)
    except BaseException:
        os.rename(aside, target)
        raise
    _remove(aside)


def save_bundle(
    path: str | os.PathLike,
    kind: str,
    format_version: int,
    meta: Mapping[str, Any],
    arrays: Mapping[str, np.ndarray],
    *,
    overwrite: bool = True,
    force: bool = False,
) -> Path:
    """Write a model folder atomically, replacing only a previous model.

    Parameters
    ----------
    path : path-like
        Target folder (created). An existing model folder (:func:`is_model_folder`) or empty
        folder is replaced atomically if ``overwrite``; anything else is refused.
    kind : str
        What the file holds (``"DMP"``, ``"KernelEstimator"``, ...); checked on load.
    format_version : int
        The version of ``kind``'s layout; a loader refuses any other.
    meta : mapping
        JSON-serialisable configuration (hyper-parameters, names, units).
    arrays : mapping of str to ndarray
        Numeric arrays; object arrays are refused.
    overwrite : bool
        Replace an existing model folder (default True).
    force : bool
        Replace whatever is at ``path`` (a file, a foreign folder). Off by default: a
        user's own files are never replaced by accident.

    Raises
    ------
    ValidationError
        ``path`` exists and is not replaceable, or an array cannot be saved without pickle.
    OSError
        The file system refused (full, read-only, permissions); nothing is left behind.
    """
    target = Path(path)
    if (target.exists() or target.is_symlink()) and not overwrite:
        raise ValidationError(f"{target} exists (pass overwrite=True to replace it)")
    check_bundle_target(target, force=force)
    for key, arr in arrays.items():
        if np.asarray(arr).dtype.hasobject:
            raise ValidationError(f"array {key!r} has dtype object, which cannot be saved without pickle")
    npz_bytes = _npz_bytes(arrays)
    try:
        meta_text = _canonical(meta)
    except ValueError:
        # json's "Out of range float values are not JSON compliant: nan" named neither the
        # entry nor the model; refused here, before the folder is touched
        where = _nonfinite_entry(meta, "meta")
        if where is None:
            raise  # a circular reference: json's own message says so
        path_text, value = where
        raise ValidationError(f"{path_text} must be a finite number (JSON has no NaN or infinity), got {value!r}; "
                              "the model was not saved") from None
    record = {
        "format": "dmpmanifold",
        "kind": kind,
        "format_version": int(format_version),
        "package_version": _package_version(),
        "meta": json.loads(meta_text),
        "sha256": _digest(meta_text, npz_bytes),
    }
    made = make_parents(target.parent)
    tmp = None
    try:
        tmp = make_temp_folder(target)
        _write_file(tmp / ARRAYS_NPZ, npz_bytes)
        _write_file(tmp / MODEL_JSON, (json.dumps(record, indent=2, allow_nan=False) + "\n").encode("utf-8"))
        _fsync_path(tmp, directory=True)
        _replace(tmp, target)
    except BaseException as exc:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        remove_created(made)
        if isinstance(exc, OSError) and exc.errno is not None:
            raise _named(exc, target) from None
        raise
    return target


def _npz_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """The arrays as an uncompressed .npz, written as :func:`numpy.savez` writes one.

    Not through ``np.savez(buf, **arrays)``: it takes the names as keywords, so an array named
    ``file`` or ``allow_pickle`` collided with its own arguments (a TypeError at save).
    """
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for key, arr in arrays.items():
            with zf.open(f"{key}.npy", "w", force_zip64=True) as fh:  # force_zip64: numpy's gh-10776
                np.lib.format.write_array(fh, np.asarray(arr), allow_pickle=False)
    return buf.getvalue()


def _named(exc: OSError, target: Path) -> OSError:
    """``exc`` naming the user's path, not the hidden temporary the OS refused."""
    return OSError(exc.errno, exc.strerror or str(exc), str(target))


def make_parents(folder: str | os.PathLike) -> list[Path]:
    """Create ``folder`` and its missing parents; returns those created, deepest first.

    A writer that fails afterwards passes the list to :func:`remove_created` so that a
    refused write leaves no empty folders behind either.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValidationError(f"{folder} is a file, not a folder")
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    # mkdir honours the umask by itself (0777 & ~umask)
    folder.mkdir(parents=True, exist_ok=True)
    return missing


def remove_created(folders: Iterable[Path]) -> None:
    """Remove the (empty) folders :func:`make_parents` created, deepest first."""
    for f in folders:
        try:
            f.rmdir()
        except OSError:  # not empty (something else landed there) or already gone
            pass


def _write_file(path: Path, data: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, file_mode())
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


# --------------------------------------------------------------------------------------------
# loading a model folder
# --------------------------------------------------------------------------------------------
def read_model_file(folder: Path, name: str, limit: int) -> bytes:
    """The bytes of ``folder / name``, a model folder's file: a regular file of at most ``limit``
    bytes, not a link out of the folder (a FIFO would block, a link to /dev/zero fill memory).

    Raises
    ------
    ModelFileError
        Naming the file and what is wrong with it.
    """
    p = folder / name
    if not (p.exists() or p.is_symlink()):
        raise ModelFileError(f"{folder} is incomplete: {name} is missing")
    if p.is_symlink():
        real, inside = os.path.realpath(p), os.path.realpath(folder)
        if os.path.commonpath([real, inside]) != inside:
            raise ModelFileError(f"{p} is a symbolic link out of the model folder (to {real}); refusing to read it")
    try:
        st = p.stat()
    except OSError as exc:
        raise ModelFileError(f"{p} cannot be read: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ModelFileError(f"{p} is not a regular file")
    if st.st_size > limit:
        raise ModelFileError(f"{p} is {st.st_size} bytes, above the {limit // 2**20} MiB a model file may have")
    with open(p, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ModelFileError(f"{p} is larger than the {limit // 2**20} MiB a model file may have")
    return data


def _read_npz(npz_bytes: bytes, where: Path) -> dict[str, np.ndarray]:
    """The arrays of an npz, each member's header checked before its data are read."""
    arrays: dict[str, np.ndarray] = {}
    total = 0
    try:
        with zipfile.ZipFile(io.BytesIO(npz_bytes)) as zf:
            for info in zf.infolist():
                if info.compress_type not in _ZIP_METHODS:
                    raise ModelFileError(
                        f"{where}: member {info.filename!r} uses zip compression method {info.compress_type}, "
                        f"not one numpy writes ({', '.join(_ZIP_METHODS.values())})"
                    )
                if not info.filename.endswith(".npy"):
                    raise ModelFileError(f"{where}: member {info.filename!r} is not an array (.npy)")
                if info.file_size > MAX_ARRAYS_NPZ_BYTES:
                    raise ModelFileError(f"{where}: member {info.filename!r} declares {info.file_size} bytes, above the cap")
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
                    elif version in ((2, 0), (3, 0)):
                        shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
                    else:
                        raise ModelFileError(f"{where}: member {info.filename!r} has .npy version {version}")
                    if dtype.hasobject:
                        raise ModelFileError(f"{where}: array {info.filename!r} holds Python objects (pickle); refused")
                    nbytes = math.prod(int(s) for s in shape) * dtype.itemsize
                    total += nbytes
                    if nbytes > info.file_size or total > MAX_ARRAYS_NPZ_BYTES:
                        raise ModelFileError(
                            f"{where}: array {info.filename!r} declares shape {tuple(shape)} of {dtype} "
                            f"({nbytes} bytes), more than its member holds ({info.file_size} bytes) "
                            f"or the {MAX_ARRAYS_NPZ_BYTES // 2**20} MiB cap"
                        )
                with zf.open(info) as fh:
                    arrays[info.filename[: -len(".npy")]] = np.lib.format.read_array(fh, allow_pickle=False)
    except ModelFileError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError) as exc:
        raise ModelFileError(f"{where} cannot be read as numpy arrays without pickle: {exc}") from None
    return arrays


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
        Missing parts, files above the size caps or linked out of the folder, malformed
        JSON, another kind or format version, a checksum mismatch, or arrays that are not
        plain numpy arrays of a plausible size.
    """
    folder = Path(path)
    kinds = (kind,) if isinstance(kind, str) else tuple(kind)
    json_path = folder / MODEL_JSON
    npz_path = folder / ARRAYS_NPZ
    if not folder.exists():
        raise ModelFileError(f"model folder {folder} does not exist")
    if not folder.is_dir():
        raise ModelFileError(f"{folder} is not a dmpmanifold model folder (expected a folder with {MODEL_JSON})")
    json_bytes = read_model_file(folder, MODEL_JSON, MAX_MODEL_JSON_BYTES)
    npz_bytes = read_model_file(folder, ARRAYS_NPZ, MAX_ARRAYS_NPZ_BYTES)
    try:
        record = json.loads(json_bytes.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{json_path} is not valid JSON ({exc}); the file is truncated or edited") from None
    except RecursionError:
        raise ModelFileError(f"{json_path} is nested too deeply to be a model record") from None
    if not isinstance(record, dict) or record.get("format") != "dmpmanifold":
        raise ModelFileError(f"{json_path} is not a dmpmanifold model file")
    found_kind = record.get("kind")
    if not isinstance(found_kind, str) or found_kind not in kinds:
        raise ModelFileError(f"{folder} holds a {found_kind!r}, expected {' or '.join(map(repr, kinds))}")
    found_version = record.get("format_version")
    if found_version != format_version or isinstance(found_version, bool):
        raise ModelFileError(
            f"{folder} has format_version {found_version!r}; this dmpmanifold "
            f"({_package_version()}) reads {found_kind} format_version {format_version} only"
        )
    meta = record.get("meta")
    if not isinstance(meta, dict):
        raise ModelFileError(f"{json_path} has no 'meta' record")
    try:
        canonical = _canonical(meta)
    except (ValueError, RecursionError) as exc:
        raise ModelFileError(f"{json_path}: 'meta' cannot be a model record ({exc})") from None
    if record.get("sha256") != _digest(canonical, npz_bytes):
        raise ModelFileError(f"{folder} failed its checksum: {MODEL_JSON} or {ARRAYS_NPZ} was edited or truncated")
    arrays = _read_npz(npz_bytes, npz_path)
    return meta, arrays, found_kind


# --------------------------------------------------------------------------------------------
# single files
# --------------------------------------------------------------------------------------------
def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and a rename.

    The file gets the umask's mode (0644 with umask 022), or keeps the permission bits of
    the file it replaces. A failure (full disk, read-only file system) removes the
    temporary file and leaves any previous file untouched.

    Raises
    ------
    ValidationError
        ``path`` is a folder or its parent is a file.
    OSError
        The file system refused the write, or could not flush the folder after the rename
        (an I/O error: the new file is then in place but may not survive a power loss).
    """
    target = Path(path)
    if target.is_dir():
        raise ValidationError(f"{target} is a folder; give a file name")
    made = make_parents(target.parent)
    mode = file_mode()
    if target.is_file():
        mode = stat.S_IMODE(target.stat().st_mode)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        remove_created(made)
        raise _named(exc, target) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), mode)
            fh.write(data)
            fh.flush()
            # the data on disk before the name points at it: a rename alone may reach the
            # disk first, and a power loss then leaves an empty file under the user's name
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        _fsync_path(target.parent, directory=True)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        remove_created(made)
        if isinstance(exc, OSError) and exc.errno is not None:
            raise _named(exc, target) from None
        raise
    return target


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file and a rename."""
    return atomic_write_bytes(path, text.encode("utf-8"))
