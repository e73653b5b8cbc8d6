"""What marks a study's report folder: ``reproduce`` resumes in its own folder and writes into no other.

A study writes its report, figures, ``data/``, ``complexity/`` and ``cache/`` into the folder
it is given, beside whatever is there. So an existing folder is written into only if it is
empty or a report folder written before (:func:`is_report_folder`): one holding the
:data:`REPORT_MARK` file a study writes before anything else (an interrupted run's folder
has it too, so the run resumes from its cache), or -- a report from before the mark -- a
``cache/`` holding the study's cache records.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Iterable

from ..data.tables import CSV_MAGIC
from ..persistence import atomic_write_text, check_output_folder, read_small_json
from .cache import read_cache_record

__all__ = ["REPORT_MARK", "STUDY_FIGURES", "check_report_folder", "is_report_folder", "mark_report_folder",
           "remove_stale_data_sets", "remove_stale_outputs"]

REPORT_MARK = ".dmpmanifold-report"
"""Name of the mark file in a report folder (JSON: ``{"format": "dmpmanifold-report", ...}``)."""

STUDY_FIGURES: tuple[str, ...] = ("typical_throw.png", "fig7_kernels.png", "fig8_sizes.png", "table1.png")
"""The figures a study (the throw's or a task's) draws at the top of its report folder."""

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_MARK_FORMAT = "dmpmanifold-report"
_MARK_VERSION = 1
# a report from before the mark is recognised by its cache: one good record among the first
# files is enough (a few may be damaged, which the study recomputes), and reading is bounded
_LEGACY_CACHE_PROBES = 32


def is_report_folder(folder: str | os.PathLike) -> bool:
    """Whether ``folder`` is a study's report folder (its mark, or a cache of study records)."""
    folder = Path(folder)
    record = read_small_json(folder / REPORT_MARK, limit=2**16)
    if isinstance(record, dict) and record.get("format") == _MARK_FORMAT:
        return True
    cache = folder / "cache"
    try:
        entries = sorted(cache.iterdir()) if cache.is_dir() else []
    except OSError:
        return False
    probes = [p for p in entries if p.suffix == ".json"][:_LEGACY_CACHE_PROBES]
    return any(read_cache_record(p) is not None for p in probes)


def check_report_folder(path: str | os.PathLike, what: str = "report folder") -> Path:
    """Refuse, before any work, a folder a study must not write its report into.

    Accepted: a new path, an empty folder, or a report folder written before
    (:func:`is_report_folder`; the run resumes from its cache). A folder of the user's own
    files is refused, naming it and its files.
    """
    return check_output_folder(path, what, ours=is_report_folder,
                               kind=f"a report folder (one holds the {REPORT_MARK} mark reproduce writes first)")


def mark_report_folder(folder: str | os.PathLike) -> Path:
    """Create ``folder`` if needed and write its mark; call before the study writes anything else."""
    text = json.dumps({"format": _MARK_FORMAT, "format_version": _MARK_VERSION,
                       "written_by": "dmpmanifold reproduce"}) + "\n"
    return atomic_write_text(Path(folder) / REPORT_MARK, text)


def remove_stale_data_sets(folder: str | os.PathLike, written: Iterable[str]) -> list[str]:
    """Delete the data sets in ``folder`` (a report's ``data/``) that this run did not write.

    A report folder is reused by the next run (it resumes from its cache), and that run may use
    other data sets (another ``--sizes``, ``--quick`` after a full run): the earlier run's
    files stayed beside the report that says "data/ holds the N data sets this run used".
    Only the study's own CSV files (they start with the data-set header) are deleted; returns
    their names.
    """
    folder, keep = Path(folder), set(written)
    removed = []
    for path in sorted(folder.glob("*.csv")):
        if path.name in keep or not path.is_file():
            continue
        with open(path, "rb") as fh:
            if not fh.read(len(CSV_MAGIC)).startswith(CSV_MAGIC.encode()):
                continue
        path.unlink()
        removed.append(path.name)
    return removed


def remove_stale_outputs(folder: str | os.PathLike, figures: Iterable[str], analyses: Iterable[str]) -> list[str]:
    """Delete the figures and complexity analyses in report ``folder`` that this run did not write.

    As :func:`remove_stale_data_sets` for ``data/``: a report folder reused by a run of other
    flights or of another task kept the earlier run's ``complexity/<name>/`` analyses and its
    figures (``table1.png`` of a throw study beside a task study's report). Only the study's
    own outputs are deleted: the :data:`STUDY_FIGURES` that are PNG files, and the folders in
    ``complexity/`` that hold an analysis's ``summary.json``. Returns their paths relative to
    ``folder``.
    """
    from ..analysis.output import is_analysis_folder  # loads the analysis: only when a report is written

    folder = Path(folder)
    keep_figures, keep_analyses = set(figures), set(analyses)
    removed = []
    for name in STUDY_FIGURES:
        path = folder / name
        if name in keep_figures or not path.is_file():
            continue
        with open(path, "rb") as fh:
            if fh.read(len(_PNG_MAGIC)) != _PNG_MAGIC:
                continue
        path.unlink()
        removed.append(name)
    complexity = folder / "complexity"
    for path in sorted(complexity.iterdir()) if complexity.is_dir() else []:
        if path.name in keep_analyses or not path.is_dir() or path.is_symlink() or not is_analysis_folder(path):
            continue
        shutil.rmtree(path)
        removed.append(f"complexity/{path.name}")
    return removed
