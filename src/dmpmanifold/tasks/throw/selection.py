"""Choose a task->meta map by its cross-validated *task* error: the re-thrown landing.

A map's own validation score measures the meta parameters (R, beta), but what matters is
where the ball lands. The two differ most where the throw is steep in a meta parameter:
Eq. 6 multiplies the release speed by ``1 + exp(-(R_max - R)/c_w)`` (c_w = 20 mm), so near
R_max a millimetre of R moves the landing by centimetres, and an R error that is small on
average can still throw far off there. :func:`select_map` therefore scores each candidate
map by k-fold cross-validation *on the training throws* in task space, as the paper
evaluates maps (Sec. 4.5): every fold fits the candidate on the other folds, plans the held-out
throws' targets (``TaskMetaMap.predict_meta``), re-throws the plans with the training data's
flight model (clipped to the meta box, as :func:`~dmpmanifold.tasks.throw.evaluation.pointwise_errors`
does) and compares the landings with the targets: r by MSAE (Eq. 8), alpha by MAE (Eq. 7).
The score of a candidate is ``r_msae / r_msae_0 + alpha_mae / alpha_mae_0`` (the first
candidate's errors as the units, so both task errors count alike). The least score wins
(the first candidate on a tie) and is refitted on every row. No test data is involved.

The folds (``cv="auto"``): when every output column sits on a few repeated levels (a
full-factorial design of the meta parameters, as the paper's kernel data sets are), random
folds hold out throws whose endpoint levels the other folds still cover, so they cannot see
the error *between* the levels, where most targets lie. Then each fold holds out one interior
level of one output (every interior level of every output in turn): the candidate must
interpolate across the gap, which is the error that matters (at twice the design's spacing,
so pessimistic; on the sets below it ranked the candidates as the test set did). Measured on the 125 factorial attenuated throws:
random 5-fold scores put the unwarped and the warped (rate 1) radius within 0.2 % of each other
(2.0 vs 1.997); the level folds separate them by 23 % (2.0 vs 1.55), in the order of the test set's
re-thrown errors. Otherwise (``"kfold"``, or data not on levels) seeded ``KFold``.

:func:`default_candidates` is the default map's candidate list: the kernel map with the
validated groups, sigmas and input warps (:data:`~dmpmanifold.estimators.kernel.DEFAULT_MAP_PARAMS`),
with the radius outputs unwarped first (that estimator as is), then exponentially warped
(``exp(rate (R - R_min) / span)``, rates 1, 2, 3: kernels fitted where R saturates as the
landing radius grows).
"""

from __future__ import annotations

import warnings
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd
from sklearn.model_selection import KFold
from sklearn.utils import check_random_state

from ...analysis import analyze
from ...errors import UnitSlipWarning, ValidationError
from .flight import FLIGHT_MODELS, check_flight
from .simulate import simulate_throws
from .throw import check_task
from ...estimators.kernel import DEFAULT_MAP_PARAMS, KernelEstimator
from .map import ENDPOINT_COLUMNS, TaskMetaMap

__all__ = ["analysis_groups", "default_candidates", "fit_default_map", "level_folds", "select_map", "task_cv_errors"]

#: Exponential warp rates of the radius outputs tried by the default map (0 = none).
RADIUS_WARP_RATES: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0)


def default_candidates(outputs: Sequence[str] = ("R_m", "beta_deg"), group_candidates: Any = None,
                       random_state: int = 0) -> list[tuple[str, Callable[[], Any]]]:
    """The default map's candidates: ``(label, factory)`` pairs, Eq. 9's kernel map first."""

    radius = np.array([o.endswith("_m") for o in outputs], dtype=float)
    out = []
    for rate in RADIUS_WARP_RATES:
        params = dict(DEFAULT_MAP_PARAMS, output_warp=list(rate * radius), group_candidates=group_candidates,
                      random_state=random_state)
        out.append((f"kernel, radius warp {rate:g}", lambda p=params: KernelEstimator(**p)))
    return out


def level_folds(table: pd.DataFrame, outputs: Sequence[str]) -> list[tuple[np.ndarray, np.ndarray]]:
    """One (train, held-out) split per interior level of each output; [] unless every output
    takes at most half as many distinct values as rows and at least 3 (a factorial design)."""
    n = len(table)
    folds = []
    for col in outputs:
        v = table[col].to_numpy(float)
        levels = np.unique(v)
        if not 3 <= len(levels) <= n // 2:
            return []
        for lv in levels[1:-1]:
            at = v == lv
            folds.append((np.flatnonzero(~at), np.flatnonzero(at)))
    return folds


def task_cv_errors(make: Callable[[], Any], table: pd.DataFrame, flight: str, inputs: Sequence[str],
                   outputs: Sequence[str], folds: Sequence[tuple[np.ndarray, np.ndarray]], task: Any = None) -> tuple[float, float]:
    """Out-of-fold re-thrown errors of one candidate: (r MSAE, alpha MAE in degrees), pooled
    over every held-out row of every fold (a row may be held out by several folds, or none)."""
    task = check_task(task)
    box = task.config.box
    r_se, a_ae = [], []
    r_all = table["r_m"].to_numpy(float)
    a_all = np.deg2rad(table["alpha_deg"].to_numpy(float))
    h_all = table["h_m"].to_numpy(float) if "h_m" in table else None
    for tr, va in folds:
        model = TaskMetaMap(make(), inputs, outputs).fit(table.iloc[tr])
        h_in = h_all[va] if "h_m" in model.inputs else None
        R, beta, h, _ = model.predict_meta(r_all[va], a_all[va], h_in)
        R = np.clip(np.nan_to_num(R, nan=box["R_m"][0]), *box["R_m"])
        beta = np.clip(np.nan_to_num(beta), *np.deg2rad(box["beta_deg"]))
        h = np.clip(np.nan_to_num(h, nan=box["h_m"][0]), *box["h_m"])
        res = simulate_throws(R, beta, h, flight=flight, task=task)
        r_se.append(np.abs(res.r - r_all[va]) / r_all[va])
        a_ae.append(np.abs(np.rad2deg(res.alpha - a_all[va])))
    return float(np.concatenate(r_se).mean()), float(np.concatenate(a_ae).mean())


def select_map(table: pd.DataFrame, flight: str, candidates: Sequence[tuple[str, Callable[[], Any]]] | None = None,
               inputs: Sequence[str] = ("r_m", "alpha_deg", "h_m"), outputs: Sequence[str] = ("R_m", "beta_deg"),
               n_folds: int = 5, random_state: int = 0, task: Any = None, cv: str = "auto",
               info: dict[str, Any] | None = None, source: str = "table") -> tuple[TaskMetaMap, dict[str, Any]]:
    """Fit the candidate with the least cross-validated task error on all rows of ``table``.

    Parameters
    ----------
    table : DataFrame
        Training throws: the ``inputs`` and ``outputs`` columns, and ``r_m``, ``alpha_deg``
        (the landing targets to re-throw).
    flight : str
        The flight model the throws were simulated (or measured) with; re-throws use it.
    candidates : sequence of (label, factory), optional
        Default :func:`default_candidates`. Each factory returns a fresh estimator.
    n_folds : int, default=5
        Folds of ``KFold``.
    random_state : int, default=0
        Seeds the folds (scikit-learn ``KFold(shuffle=True)``).
    cv : {"auto", "kfold", "levels"}, default="auto"
        The folds (module docstring): held-out output levels when the outputs sit on levels
        (``"auto"``), or always ``KFold`` / always levels.
    source : str, default="table"
        What the table is (the data file), leading its errors and warnings.

    Returns
    -------
    model : TaskMetaMap
        The winner, fitted on every row; ``model.training_info["selection"]`` holds the report.
    report : dict
        ``chosen`` label and, per candidate, its out-of-fold ``r_msae``, ``alpha_mae_deg`` and
        ``score``.
    """
    check_flight(flight)
    if isinstance(n_folds, bool) or not isinstance(n_folds, (int, np.integer)) or n_folds < 2:
        raise ValidationError(f"n_folds must be an integer >= 2, got {n_folds!r}")
    for col in ("r_m", "alpha_deg"):
        if col not in table:
            raise ValidationError(f"the training table needs column {col!r} (the landing targets) to re-throw")
    if len(table) < 2 * n_folds:
        raise ValidationError(f"{len(table)} rows are too few for {n_folds}-fold task validation (need {2 * n_folds})")
    # whole, before any fold is fitted: a fold's error named "table" and a row of the fold.
    # Its unit-slip warnings are the final fit's (below), which checks the same table again
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnitSlipWarning)
        TaskMetaMap("linear", inputs, outputs).check_training_table(table, source)
    candidates = list(candidates) if candidates is not None else default_candidates(outputs, random_state=random_state)
    if not candidates:
        raise ValidationError("select_map needs at least one candidate")
    if cv not in ("auto", "kfold", "levels"):
        raise ValidationError(f"cv must be 'auto', 'kfold' or 'levels', got {cv!r}")
    folds = level_folds(table, outputs) if cv != "kfold" else []
    if cv == "levels" and not folds:
        raise ValidationError("cv='levels' needs outputs on repeated levels (a factorial design)")
    if not folds:
        seed = check_random_state(random_state).randint(2**31 - 1)
        folds = list(KFold(n_folds, shuffle=True, random_state=seed).split(np.zeros((len(table), 1))))
    rows = []
    with warnings.catch_warnings():
        # the final fit below warns naming the file; each fold's fit warned again as
        # "table", with the span of the fold
        warnings.simplefilter("ignore", UnitSlipWarning)
        for label, make in candidates:
            r, a = task_cv_errors(make, table, flight, inputs, outputs, folds, task)
            rows.append({"label": label, "r_msae": r, "alpha_mae_deg": a})
    r0 = max(rows[0]["r_msae"], 1e-300)
    a0 = max(rows[0]["alpha_mae_deg"], 1e-300)
    for row in rows:
        row["score"] = row["r_msae"] / r0 + row["alpha_mae_deg"] / a0
    best = 0
    for i, row in enumerate(rows):
        if row["score"] < rows[best]["score"] * (1 - 1e-9):
            best = i
    report = {"chosen": rows[best]["label"], "folds": len(folds), "fold_kind": "levels" if cv != "kfold" and level_folds(table, outputs) else "kfold",
              "flight": flight, "candidates": rows}
    model = TaskMetaMap(candidates[best][1](), inputs, outputs)
    model.fit(table, info=dict(info or {}, selection=report), source=source)
    return model, report


def analysis_groups(table: pd.DataFrame, inputs: Sequence[str] = ("r_m", "alpha_deg", "h_m"),
                    outputs: Sequence[str] = ("R_m", "beta_deg")) -> list[list[int]]:
    """The kernel map's input groups from the PCA grouping of the training table (paper 3.3).

    Raises
    ------
    ValidationError
        The analysis cannot run on the table (too few rows, a constant column).
    """
    result = analyze(table, columns=list(dict.fromkeys(list(outputs) + list(inputs))),
                     inputs=list(inputs), outputs=list(outputs))
    return result.input_groups(inputs, outputs)


def fit_default_map(table: pd.DataFrame, inputs: Sequence[str] = ("r_m", "alpha_deg", "h_m"),
                    outputs: Sequence[str] = ("R_m", "beta_deg"), flight: str | None = None,
                    groups: Sequence[Sequence[int]] | None = None, random_state: int = 0,
                    info: dict[str, Any] | None = None, source: str = "table") -> tuple[TaskMetaMap, dict[str, Any] | None]:
    """The default map of ``dmpmanifold fit --method kernel``, chosen on the training data only.

    The kernel map with ``DEFAULT_MAP_PARAMS`` (its input groups among Eq. 9 and ``groups``,
    e.g. :func:`analysis_groups`; sigmas and warps by k-fold validation). With a simulator for
    the data's ``flight`` model, :func:`select_map` then picks its radius warp by the
    re-thrown landing error of held-out throws; measured data (no ``flight``, nothing to
    re-throw with), and a map that does not give the whole endpoint (``outputs=("R_m",)``:
    nothing to re-throw either), keep the kernel map's own validation.

    ``source`` (the data file, or ``"table"``) leads the table's errors and warnings.

    Returns
    -------
    model : TaskMetaMap
        Fitted on every row.
    report : dict or None
        :func:`select_map`'s report, None when there was no simulator to select with.
    """
    candidates = [groups] if groups is not None else None
    whole_endpoint = set(ENDPOINT_COLUMNS) <= set(inputs) | set(outputs)
    if flight in FLIGHT_MODELS and {"r_m", "alpha_deg"} <= set(table.columns) and len(table) >= 10 and whole_endpoint:
        return select_map(table, flight, default_candidates(outputs, candidates, random_state=random_state),
                          inputs=inputs, outputs=outputs, random_state=random_state, info=info, source=source)
    model = TaskMetaMap(KernelEstimator(**DEFAULT_MAP_PARAMS, group_candidates=candidates, random_state=random_state),
                        inputs, outputs)
    return model.fit(table, info=info, source=source), None
