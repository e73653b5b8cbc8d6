"""Write an analysis to a folder: ``summary.json``, ``embedding.csv`` and the three figures."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import ValidationError
from ..persistence import (atomic_write_text, check_output_folder, make_parents, make_temp_folder, read_small_json,
                           remove_created)
from .manifold import SUMMARY_FORMAT, ManifoldAnalysis

__all__ = ["POINTS_CSV", "SUMMARY_JSON", "check_analysis_folder", "is_analysis_folder", "save_analysis"]

SUMMARY_JSON = "summary.json"
POINTS_CSV = "embedding.csv"


def is_analysis_folder(folder: str | os.PathLike) -> bool:
    """Whether ``folder`` holds the ``summary.json`` of an analysis (what marks one dmpmanifold wrote).

    :func:`save_analysis` moves ``summary.json`` in first (or the whole folder at once), so
    any folder it wrote into carries it.
    """
    record = read_small_json(Path(folder) / SUMMARY_JSON, limit=64 * 2**20)
    return isinstance(record, dict) and record.get("format") == SUMMARY_FORMAT


def check_analysis_folder(path: str | os.PathLike, what: str = "analysis folder") -> Path:
    """Refuse, before any work, a folder :func:`save_analysis` must not write into.

    Accepted: a new path, an empty folder, or an analysis folder written before
    (:func:`is_analysis_folder`; its files are replaced). Anything else -- a folder of the
    user's own files -- is refused, naming it and its files.
    """
    return check_output_folder(path, what, ours=is_analysis_folder,
                               kind=f"an analysis folder (one holds the {SUMMARY_JSON} analyze writes)")


def save_analysis(
    result: ManifoldAnalysis,
    out_dir: str | os.PathLike,
    label: str | None = None,
    *,
    color_by: str | None = None,
) -> dict[str, Path]:
    """Write ``summary.json``, ``embedding.csv`` (per-row coordinates) and the three figures.

    ``out_dir`` must be new, empty or an analysis folder (:func:`check_analysis_folder`).
    Nothing is created until every argument is checked, and the files are written into a
    temporary folder beside ``out_dir`` first: a new ``out_dir`` appears complete (one
    rename) or not at all; into an existing ``out_dir`` each file is moved complete, and a
    failure while writing (a full disk) leaves it untouched.

    Returns
    -------
    dict of str to Path
        ``"summary"``, ``"points"``, ``"explained_variance"``, ``"loadings"``, ``"embeddings"``.
    """
    # matplotlib loads here, only when figures are written: analyze() alone does not need it
    from .figures import save_figures

    if color_by is not None and color_by not in result.columns:
        raise ValidationError(f"color_by {color_by!r} is not one of the analysed columns {list(result.columns)}")
    out = check_analysis_folder(out_dir)
    made = make_parents(out.parent)
    tmp = None
    try:
        tmp = make_temp_folder(out)
        paths = {"summary": tmp / SUMMARY_JSON, "points": tmp / POINTS_CSV}
        paths.update(save_figures(result, tmp, label=label, color_by=color_by))
        record = result.to_dict()
        record["label"] = label
        record["files"] = {k: p.name for k, p in paths.items()}
        atomic_write_text(paths["points"], _points_frame(result).to_csv(index=False, float_format="%.10g"))
        atomic_write_text(paths["summary"], json.dumps(record, indent=2, allow_nan=False) + "\n")
        if out.is_dir():
            # summary.json first: it marks the folder as an analysis (is_analysis_folder), so one
            # interrupted between two moves is still recognised as ours
            for p in paths.values():
                os.replace(p, out / p.name)
            tmp.rmdir()
        else:
            os.rename(tmp, out)
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        remove_created(made)
        raise
    return {k: out / p.name for k, p in paths.items()}


def _points_frame(result: ManifoldAnalysis) -> pd.DataFrame:
    cols: dict[str, np.ndarray] = {name: result.values[:, j] for j, name in enumerate(result.columns)}
    cols.update({f"PC{k + 1}": result.pca_scores[:, k] for k in range(result.pca_scores.shape[1])})
    cols.update({f"LLE{k + 1}": result.lle_embedding[:, k] for k in range(result.lle_n_components)})
    if result.lle_plot_is_extra:
        cols.update({f"LLE_plot{k + 1}": result.lle_plot_embedding[:, k] for k in range(result.lle_plot_embedding.shape[1])})
    cols["local_dimension"] = result.local_dimensions
    return pd.DataFrame(cols)
