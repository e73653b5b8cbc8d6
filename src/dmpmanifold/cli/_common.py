"""Helpers shared by sub-commands: JSON output, argument types with limits."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Mapping

from .._interrupt import WRITTEN, deferred as deferred_signals
from .._json import to_jsonable
from ..errors import ValidationError
from ..data.designs import check_seed
from ..data.tables import CSV_MAGIC
from ..persistence import check_output_file, make_parents, remove_created

MAX_JOBS: int = 4 * (os.cpu_count() or 1)
"""Most parallel workers a command accepts (four per core; -1 means one per core)."""


def print_json(obj: Any) -> None:
    """``obj`` as JSON on stdout, NaN and infinity as ``null`` (JSON has neither).

    A throw without an outcome (the robot cell's ball that never lands, at h 0.4 m) is NaN;
    written strictly it stopped ``simulate --json`` with "Out of range float values are not
    JSON compliant: nan" and printed nothing.
    """
    print(json.dumps(to_jsonable(obj, nonfinite_to_none=True), indent=2, allow_nan=False))


def check_jobs(n: int, flag: str = "--jobs") -> int:
    """``--jobs``: -1 (every core) or 1 .. :data:`MAX_JOBS`; a ValidationError otherwise."""
    if n == -1 or 1 <= n <= MAX_JOBS:
        return n
    raise ValidationError(f"{flag} must be -1 (every core) or 1 .. {MAX_JOBS} (4 per core here), got {n}")


MAX_ESTIMATOR_SEED = 2**32 - 1
"""The largest seed scikit-learn's estimators and NumPy's legacy ``RandomState`` take."""


def check_estimator_seed(seed: int, flag: str = "--seed") -> int:
    """A command's seed for scikit-learn (a map's fit, LLE): 0 .. 2**32 - 1, named as typed.

    Checked before any work: scikit-learn's own error ("The 'random_state' parameter of
    LocallyLinearEmbedding must be an int in the range [0, 4294967295] ...") came after the
    data were read and names its parameter, not the flag.
    """
    if check_seed(seed, flag) > MAX_ESTIMATOR_SEED:
        raise ValidationError(f"{flag} must be at most 2**32 - 1 = {MAX_ESTIMATOR_SEED}, got {seed}")
    return int(seed)


def check_finite_flags(**flags: float | None) -> None:
    """Refuse a NaN or infinite number option by its flag (``--alpha-deg inf``), before any conversion.

    Keyword names are the flags with ``_`` for ``-`` (``alpha_deg`` is ``--alpha-deg``); None
    (not given) passes. The library checks its own arguments too, but it sees them after the
    command converted them (degrees to radians) and would name its own argument (``alpha_rad``),
    not what the user typed.
    """
    for name, value in flags.items():
        if value is not None and not math.isfinite(value):
            flag = "--" + name.replace("_", "-")
            raise ValidationError(f"{flag} must be a finite number, got {value}")


def check_int_range(n: int | None, flag: str, lo: int, hi: int, why: str = "") -> int | None:
    """An integer option in ``[lo, hi]`` (None passes), naming the limit and why when refused."""
    if n is None or lo <= n <= hi:
        return n
    raise ValidationError(f"{flag} must be in {lo} .. {hi}{f' ({why})' if why else ''}, got {n}")


class StagedOutputs:
    """Write several output files all-or-nothing: each to a hidden temporary beside it, then
    every one renamed into place once all are written (a failure removes the temporaries).

    Use as a context manager; :meth:`stage` gives the temporary path to write (same folder,
    same extension, so format-by-extension writers work), and leaving the block without an
    error moves every staged file to its target.

    A Ctrl-C or SIGTERM while the files are moved is held until all of them are in place
    (:func:`dmpmanifold._interrupt.deferred`), then handled: with the command line's handlers
    its interrupt is raised from the ``with`` statement carrying the paths written (attribute
    :data:`dmpmanifold._interrupt.WRITTEN`), and the command ends there, 130 / 143, its line
    saying the outputs were written. Whole files, and either all of them or none.
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []
        self._made: list[Path] = []  # folders created for the outputs, removed again on failure

    def stage(self, target: str | os.PathLike) -> Path:
        t = Path(target)
        self._made += make_parents(t.parent)
        tmp = t.with_name(f".{t.stem}.{os.getpid()}.{len(self._staged)}.tmp{t.suffix}")
        self._staged.append((tmp, t))
        return tmp

    def __enter__(self) -> "StagedOutputs":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            renamed = 0
            try:
                # a signal between two renames left the first outputs in place and the others
                # not (an incomplete set, the command "interrupted"): held until all are moved
                with deferred_signals():
                    for tmp, target in self._staged:
                        os.replace(tmp, target)
                        renamed += 1
            except KeyboardInterrupt as interrupt:  # Terminated too
                if renamed == len(self._staged):  # the held signal: the set is complete
                    setattr(interrupt, WRITTEN, tuple(str(target) for _, target in self._staged))
                raise
            finally:
                self._cleanup()
        else:
            self._cleanup()
            remove_created(self._made)

    def _cleanup(self) -> None:
        for tmp, _ in self._staged:
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass


def check_distinct_outputs(**flags: str | None) -> None:
    """Refuse two output flags naming the same file (the second would overwrite the first)."""
    seen: dict[Path, str] = {}
    for flag, value in flags.items():
        if value is None:
            continue
        p = Path(value).absolute()
        if p in seen:
            raise ValidationError(f"--{seen[p]} and --{flag} name the same file {value}")
        seen[p] = flag.replace("_", "-")


# what marks a file as one dmpmanifold wrote, by kind of output (read from its first and last
# 4 KB): only such a file, or an empty one, is replaced (README: "your own files ... are refused")
def _ours_table(head: bytes, tail: bytes, path: Path) -> bool:
    if path.suffix.lower() == ".csv":
        return head.startswith(CSV_MAGIC.encode())
    try:  # Parquet: the metadata record sits in the schema
        import pyarrow.parquet as pq

        return b"dmpmanifold" in (pq.read_schema(path).metadata or {})
    except Exception:  # not a Parquet file at all
        return False


_OURS = {
    "data table": _ours_table,
    "motion CSV": lambda head, tail, path: head.startswith(b"t_s,"),
    "joint trajectory": lambda head, tail, path: b"joint_names" in head,
    "figure": lambda head, tail, path: b"matplotlib" in (head + tail).lower(),  # PDFs name it at the end
}


def check_file_output(path: str | os.PathLike, flag: str, kind: str, *, suffixes: tuple[str, ...],
                      inputs: Mapping[str, str | os.PathLike] | None = None) -> Path:
    """Refuse, before any work, an output file the command must not write.

    On top of :func:`~dmpmanifold.persistence.check_output_file` (extension, a folder, an
    unwritable parent): the path must not be one of the command's ``inputs`` or lie inside an
    input folder (``adapt --trajectory MODEL/model.json`` would destroy the model it reads),
    and an existing non-empty file is replaced only if it is a ``kind`` dmpmanifold wrote.

    Parameters
    ----------
    kind : {"data table", "motion CSV", "joint trajectory", "figure"}
    inputs : mapping of flag to path, optional
        Files and folders the command reads, by the flag that names them.
    """
    target = check_output_file(path, flag, suffixes=suffixes)
    where = target.resolve()
    for src_flag, src in (inputs or {}).items():
        s = Path(src).resolve()
        if where == s or s in where.parents:
            raise ValidationError(f"{flag} {path} is {'inside ' if where != s else ''}{src_flag} {src}, which this "
                                  "command reads; write it elsewhere")
    size = target.stat().st_size if target.is_file() else 0
    if size > 0:
        with open(target, "rb") as f:
            head = f.read(4096)
            f.seek(max(0, size - 4096))
            tail = f.read()
        if not _OURS[kind](head, tail, target):
            raise ValidationError(f"{flag} {path} exists and is not a {kind} dmpmanifold wrote; it is not replaced "
                                  "(remove it or choose another name)")
    return target
