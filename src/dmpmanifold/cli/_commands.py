"""The commands' lines of ``dmpmanifold --help``: one source, for the top-level parser and for
each command's module, which registers its own line from here."""

from __future__ import annotations

__all__ = ["COMMAND_HELP"]

#: each command's line in ``dmpmanifold --help``, which its module registers from here: the
#: top-level help and a mistyped command are answered without importing any command's module,
#: whose imports (scikit-learn, pandas, SciPy, PyTorch for some) made `--help` take 2.3 s; a
#: command imports its own module only.
COMMAND_HELP: dict[str, str] = {
    "reproduce": "run the paper's study end to end and write a report",
    "simulate": "simulate one throw: endpoint (R, beta, h) -> landing (r, alpha)",
    "dataset": "simulate a task/meta data set: the throw's (factorial, uniform or robot design) or another task's (--task NAME)",
    "ranges": "print the landing ranges of the throw's library (or of the single throw per flight model) beside the paper's",
    "analyze": "PCA/LLE analysis of a task/meta data set (complexity, regression groups, figures)",
    "fit": "fit a task->meta map (kernel estimation, network, or a baseline)",
    "evaluate": "meta-parameter errors (MAE, MSAE) and re-thrown task errors of a map",
    "adapt": "plan a motion for a task target with a learned map (a throw's landing, or your task's --target)",
    "detect-landing": "find the red ball in an overhead image of the mat; with a calibration, its landing (r, alpha)",
    "app": "serve the interactive planner in the browser (needs the app extra)",
}
