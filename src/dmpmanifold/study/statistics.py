"""ANOVA tables for the paper's statistical analysis (Section 4.6).

Two analyses are reported in the paper:

* simulation (Section 5.3): a mixed (split-plot) ANOVA of the estimation error of each test
  point, measured at every training-set size (within-subjects factor), with estimation
  method (kernel, DNN) and simulation model (ballistic, attenuated) as two between-subjects
  factors -- :func:`mixed_anova`;
* physical environment (Section 5.4, Table I): a repeated-measures ANOVA of the error of the
  12 physical test points with the training-data source (physical, ballistic, attenuated) as
  the within-subjects factor, followed by paired comparisons -- :func:`rm_anova` and
  :func:`pairwise`.

:func:`format_anova` writes a table in the paper's "F(1, 496) = 147.2, p < 0.0001" style and
:func:`anova_records` turns any of the tables into JSON-safe records.

``pingouin.mixed_anova`` accepts a single between-subjects factor only, so
:func:`mixed_anova` computes the classical balanced split-plot decomposition itself; the test
suite checks it against pingouin and statsmodels. The repeated-measures part is delegated to
pingouin.
"""

from __future__ import annotations

import itertools
import math
import warnings
from contextlib import contextmanager
from collections.abc import Hashable, Iterable, Sequence
from typing import Any

import numpy as np
import pandas as pd
import pingouin as pg
from scipy import stats

from dmpmanifold.errors import ValidationError

__all__ = [
    "ANOVA_COLUMNS",
    "anova_records",
    "format_anova",
    "format_p",
    "mixed_anova",
    "pairwise",
    "rm_anova",
]

#: Columns shared by the tables of :func:`mixed_anova` and :func:`rm_anova`, in order.
ANOVA_COLUMNS: tuple[str, ...] = (
    "Source",
    "Stratum",
    "SS",
    "DF",
    "DF_error",
    "MS",
    "MS_error",
    "F",
    "p-unc",
    "np2",
)

_PADJUST = ("none", "bonf", "sidak", "holm", "fdr_bh", "fdr_by")

# The label used in error messages and in the "Stratum"/error-term descriptions for the
# subjects-within-cells error; kept in one place so messages and docs agree.
_SUBJECTS_IN_CELLS = "subject(cells)"


# --------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------


def _as_factor_list(between: str | Sequence[str]) -> list[str]:
    if isinstance(between, str):
        return [between]
    try:
        names = list(between)
    except TypeError:
        raise ValidationError(
            f"between must be a column name or a sequence of column names, got {between!r}"
        ) from None
    if not names:
        raise ValidationError(
            "between must name at least one between-subjects factor; "
            "for a design without one use rm_anova"
        )
    for name in names:
        if not isinstance(name, str):
            raise ValidationError(f"between factor names must be strings, got {name!r}")
    return names


def _check_frame(df: Any, dv: str, factors: Sequence[str], subject: str) -> None:
    """Reject anything that would make the sums of squares meaningless.

    Raises :class:`ValidationError` naming the offending column.
    """
    if not isinstance(df, pd.DataFrame):
        raise ValidationError(f"df must be a pandas DataFrame, got {type(df).__name__}")
    roles = [dv, *factors, subject]
    for name in roles:
        if not isinstance(name, str):
            raise ValidationError(f"column names must be strings, got {name!r}")
    duplicated = sorted({name for name in roles if roles.count(name) > 1})
    if duplicated:
        raise ValidationError(
            f"column(s) {duplicated} are used in more than one role (dv, factors, subject)"
        )
    missing = [name for name in roles if name not in df.columns]
    if missing:
        raise ValidationError(
            f"column(s) {missing} not in the data frame (columns: {list(df.columns)})"
        )
    if df.columns.duplicated().any():
        dupes = sorted({str(c) for c in df.columns[df.columns.duplicated()]})
        raise ValidationError(f"data frame has duplicated column names {dupes}")
    if len(df) == 0:
        raise ValidationError("data frame is empty")

    for name in roles:
        isna = df[name].isna()
        if isna.any():
            first = df.index[isna.to_numpy()][0]
            raise ValidationError(
                f"column {name!r} has {int(isna.sum())} missing value(s) (first at index "
                f"{first!r}); the ANOVA needs a complete, balanced design -- drop or "
                "impute them first"
            )
    values = df[dv]
    # Booleans are numeric to pandas but an error is never a truth value: a bool column is
    # almost certainly the wrong column.
    if not pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values):
        raise ValidationError(f"dv column {dv!r} must be numeric, got dtype {values.dtype}")
    finite = np.isfinite(values.to_numpy(dtype=float))
    if not finite.all():
        first = df.index[~finite][0]
        raise ValidationError(
            f"dv column {dv!r} has {int((~finite).sum())} non-finite value(s) "
            f"(first at index {first!r})"
        )


def _levels(series: pd.Series) -> list[Hashable]:
    """Observed levels of a factor, in a stable order (sorted when sortable).

    The order only affects the order of cells in messages; every statistic is invariant
    to it.
    """
    if isinstance(series.dtype, pd.CategoricalDtype):
        observed = set(series.unique())
        return [c for c in series.cat.categories if c in observed]
    uniques = list(pd.unique(series))
    try:
        return sorted(uniques)
    except TypeError:
        return uniques


def _check_levels(df: pd.DataFrame, factor: str, role: str) -> list[Hashable]:
    levels = _levels(df[factor])
    if len(levels) < 2:
        raise ValidationError(
            f"{role} factor {factor!r} has {len(levels)} level(s) "
            f"({[_plain(v) for v in levels]!r}); "
            "at least 2 are needed"
        )
    return levels


def _plain(value: Any) -> Any:
    # numpy scalars would print as np.int64(5) in messages.
    return value.item() if isinstance(value, np.generic) else value


def _describe_cell(names: Sequence[str], levels: Sequence[Hashable]) -> str:
    return ", ".join(f"{n}={_plain(v)!r}" for n, v in zip(names, levels, strict=True))


def _check_complete_within(
    df: pd.DataFrame,
    keys: list[str],
    within: str,
    within_levels: list[Hashable],
    describe: str,
) -> None:
    """Each subject (identified by ``keys``) must have exactly one row per within level."""
    dup = df.duplicated(subset=[*keys, within], keep=False)
    if dup.any():
        row = df.loc[dup, [*keys, within]].iloc[0]
        raise ValidationError(
            f"{describe} {_describe_cell(keys, list(row[keys]))} has more than one "
            f"observation at {within}={_plain(row[within])!r}; aggregate repeated measurements "
            "(e.g. take their mean) before the ANOVA"
        )
    counts = df.groupby(keys, sort=True, observed=True)[within].nunique()
    short = counts[counts < len(within_levels)]
    if not short.empty:
        key = short.index[0]
        key_values = list(key) if isinstance(key, tuple) else [key]
        mask = np.logical_and.reduce(
            [df[k].to_numpy() == v for k, v in zip(keys, key_values, strict=True)]
        )
        have = set(df.loc[mask, within])
        lacking = [_plain(lv) for lv in within_levels if lv not in have]
        raise ValidationError(
            f"unbalanced design: {describe} {_describe_cell(keys, key_values)} has no "
            f"observation at {within}={lacking!r} ({len(short)} subject(s) incomplete); "
            "every subject needs one value at every level"
        )


# --------------------------------------------------------------------------------------
# mixed (split-plot) ANOVA
# --------------------------------------------------------------------------------------


def _dense_array(
    df: pd.DataFrame,
    dv: str,
    within: str,
    between: list[str],
    subject: str,
) -> tuple[np.ndarray, list[list[Hashable]], list[Hashable]]:
    """Validate the design and arrange ``dv`` as an array (*between levels, n, within levels).

    Returns the array, the levels of each between factor and the within levels.
    """
    within_levels = _check_levels(df, within, "within-subjects")
    between_levels = [_check_levels(df, b, "between-subjects") for b in between]

    # Subjects are nested in the cells: the same id in two cells is two subjects (the
    # caller typically reuses the test-point index in every method x model cell).
    cell_sizes = df.groupby(between, sort=False, observed=True)[subject].nunique()
    n_cells = math.prod(len(lv) for lv in between_levels)
    if len(cell_sizes) < n_cells:
        present = set(cell_sizes.index if len(between) > 1 else [(k,) for k in cell_sizes.index])
        for combo in itertools.product(*between_levels):
            if combo not in present:
                raise ValidationError(
                    f"unbalanced design: between cell {_describe_cell(between, combo)} has no "
                    f"subjects ({len(cell_sizes)} of {n_cells} cells observed); the "
                    "between factors must be fully crossed"
                )
    sizes = cell_sizes.to_numpy()
    if (sizes != sizes[0]).any():
        # Name the cell that departs from the most common size: with one odd cell this is
        # the cell the caller has to fix.
        values, counts = np.unique(sizes, return_counts=True)
        typical = values[np.argmax(counts)]
        odd = cell_sizes[cell_sizes != typical]
        key = odd.index[0]
        key = key if isinstance(key, tuple) else (key,)
        raise ValidationError(
            f"unbalanced design: between cell {_describe_cell(between, key)} has "
            f"{int(odd.iloc[0])} subject(s) but most cells have {int(typical)}; "
            "the split-plot ANOVA needs the same number of subjects in every cell"
        )
    n_per_cell = int(sizes[0])
    if n_per_cell < 2:
        raise ValidationError(
            f"every between cell has a single subject; at least 2 per cell are needed to "
            f"estimate the {_SUBJECTS_IN_CELLS} error"
        )
    _check_complete_within(df, [*between, subject], within, within_levels, "subject")

    # Integer coordinates of every row in the dense array.
    coords = [
        pd.Categorical(df[b], categories=lv).codes.astype(np.intp)
        for b, lv in zip(between, between_levels, strict=True)
    ]
    cell_index = np.ravel_multi_index(coords, [len(lv) for lv in between_levels])
    keyed = pd.DataFrame({"cell": cell_index, "subject": df[subject].to_numpy()})
    # Global subject numbers sorted by cell first, so a cell's subjects are contiguous and
    # subtracting the cell's first number gives the position inside the cell.
    global_subject = keyed.groupby(["cell", "subject"], sort=True).ngroup().to_numpy()
    first_in_cell = pd.Series(global_subject).groupby(cell_index).transform("min").to_numpy()
    subject_pos = global_subject - first_in_cell
    within_pos = pd.Categorical(df[within], categories=within_levels).codes.astype(np.intp)

    shape = (*[len(lv) for lv in between_levels], n_per_cell, len(within_levels))
    y = np.full(shape, np.nan)
    y[(*coords, subject_pos, within_pos)] = df[dv].to_numpy(dtype=float)
    # The checks above make this impossible; keep it as a guard against a bookkeeping bug.
    if np.isnan(y).any():  # pragma: no cover
        raise ValidationError("internal error: design is not balanced after validation")
    return y, between_levels, within_levels


def _nonempty_subsets(items: Sequence[int]) -> list[tuple[int, ...]]:
    """All non-empty subsets, main effects first, then 2-way, 3-way, ... interactions."""
    return [c for r in range(1, len(items) + 1) for c in itertools.combinations(items, r)]


class _Marginals:
    """Cached marginal means of a dense design array over every other axis."""

    def __init__(self, y: np.ndarray):
        self.y = y
        self._cache: dict[frozenset[int], np.ndarray] = {}

    def mean(self, keep: Iterable[int]) -> np.ndarray:
        key = frozenset(keep)
        if key not in self._cache:
            drop = tuple(a for a in range(self.y.ndim) if a not in key)
            self._cache[key] = self.y.mean(axis=drop, keepdims=True)
        return self._cache[key]

    def effect_ss(self, term: tuple[int, ...]) -> float:
        """Sum of squares of a factorial effect in a balanced design.

        The effect is the inclusion-exclusion of the marginal means of every sub-term
        (e.g. AB = m_AB - m_A - m_B + m); summed over all observations it is the
        classical SS of the term.
        """
        effect = np.zeros((1,) * self.y.ndim)
        for r in range(len(term) + 1):
            for sub in itertools.combinations(term, r):
                effect = effect + (-1) ** (len(term) - r) * self.mean(sub)
        replication = self.y.size / effect.size
        return float(np.sum(effect**2) * replication)


def _f_test(ss: float, df1: int, ss_err: float, df2: int) -> tuple[float, float, float, float]:
    """MS, MS_error, F and p; F is inf/NaN when the error variance is zero."""
    ms, ms_err = ss / df1, ss_err / df2
    with np.errstate(divide="ignore", invalid="ignore"):
        f_val = float(np.float64(ms) / np.float64(ms_err))
    p_val = float(stats.f.sf(f_val, df1, df2)) if not math.isnan(f_val) else math.nan
    return ms, ms_err, f_val, p_val


def _partial_eta2(ss: float, ss_err: float) -> float:
    total = ss + ss_err
    return ss / total if total > 0 else math.nan


def _orthonormal_contrasts(w: int) -> np.ndarray:
    """(w, w - 1) Helmert contrasts scaled to unit length: orthonormal, each summing to 0."""
    c = np.zeros((w, w - 1))
    for j in range(1, w):
        c[:j, j - 1] = 1.0
        c[j, j - 1] = -float(j)
        c[:, j - 1] /= math.sqrt(j * (j + 1))
    return c


def _pooled_mauchly(resid: np.ndarray, df_resid: int) -> tuple[float, float]:
    """Mauchly's W and its p from residuals (subjects x within levels) with ``df_resid`` df.

    With ``M`` the (d, d) covariance of the residuals' ``d = w - 1`` orthonormal contrasts,
    ``W = det(M) / (tr(M) / d)^d``; ``-df rho ln W``, ``rho = 1 - (2 d^2 + d + 2) / (6 d df)``,
    is chi-square with ``d (d + 1) / 2 - 1`` df, plus the second-order term ``w2`` (R uses
    the number of levels ``w``, not ``d``, in it). That approximation is R's
    ``mauchly.test`` (as in pingouin 0.7). Computed here rather than by
    ``pingouin.sphericity``: that takes a wide frame of subjects and counts ``n - 1``
    degrees of freedom, where the covariance pooled within the between cells has
    ``a (n - 1)``.
    """
    w = resid.shape[1]
    c = _orthonormal_contrasts(w)
    m = c.T @ (resid.T @ resid / df_resid) @ c
    d = w - 1
    trace = float(np.trace(m))
    if not trace > 0:  # no within variance at all: W is 0/0
        return math.nan, math.nan
    sign, logdet = np.linalg.slogdet(m)
    # a singular covariance (sign 0) has W = 0, and p = 0
    log_w = (logdet if sign > 0 else -math.inf) - d * math.log(trace / d)
    rho = 1 - (2 * d**2 + d + 2) / (6 * d * df_resid)
    w2 = ((d + 2) * (d - 1) * (d - 2) * (2 * d**3 + 6 * d**2 + 3 * w + 2)
          / (288 * (df_resid * d * rho) ** 2))
    chi_sq = -df_resid * rho * log_w
    f = d * (d + 1) / 2 - 1
    p1, p2 = stats.chi2.sf(chi_sq, f), stats.chi2.sf(chi_sq, f + 4)
    return float(math.exp(log_w)), float(p1 + w2 * (p2 - p1))


def mixed_anova(
    df: pd.DataFrame,
    dv: str,
    within: str,
    between: str | Sequence[str],
    subject: str,
    *,
    correction: bool = True,
) -> pd.DataFrame:
    """Split-plot (mixed) ANOVA with one within- and one or more between-subjects factors.

    This is the paper's simulation analysis (Section 4.6): the error of every test point
    (``subject``) is measured at every training-set size (``within``), and the test points
    are crossed with estimation method and simulation model (``between``). The design must
    be balanced. The between effects and their interactions are tested against the
    subjects-within-cells error; the within effect and all its interactions with the
    between factors are tested against the within x subjects-within-cells error.

    Parameters
    ----------
    df : pandas.DataFrame
        Long format, one row per subject and within level.
    dv : str
        Column with the dependent variable (e.g. the MSAE of ``r``). Must be numeric and
        finite.
    within : str
        Within-subjects factor (e.g. the data-set size). Its values are treated as
        categorical levels, not as a continuous covariate.
    between : str or sequence of str
        Between-subjects factor(s), e.g. ``["method", "model"]``. Their levels must be
        fully crossed.
    subject : str
        Subject identifier (the test-point index). Subjects are nested in the between
        cells: a subject is the pair (cell, id), so the same test index may be used in
        every cell and is then counted as a different subject in each.
    correction : bool, default True
        Add the Greenhouse-Geisser epsilon (``eps``) and the corrected p value
        (``p-GG-corr``) for the within-subjects rows. Epsilon is computed from the
        covariance of the within levels pooled within the between cells, so the
        differences between cells do not count as departures from sphericity (as in
        pingouin, SPSS and R's car/afex). The same epsilon applies to every within row.
        Mauchly's test is run on the same pooled covariance, with its ``a (n - 1)``
        degrees of freedom (R's ``mauchly.test`` approximation).

    Returns
    -------
    pandas.DataFrame
        One row per effect: the between main effects and their interactions, then the
        within effect and its interactions with the between factors. Interaction names
        join factor names with ``" * "`` (e.g. ``"size * method * model"``). Columns:

        ``Source``, ``Stratum`` (``"between"``/``"within"``), ``SS``, ``DF``, ``DF_error``,
        ``MS``, ``MS_error``, ``F``, ``p-unc``, ``np2`` (partial eta squared,
        SS / (SS + SS_error)) and, with ``correction``, ``eps`` and ``p-GG-corr``
        (NaN on between rows) and Mauchly's test of the within factor, ``sphericity``,
        ``W-spher``, ``p-spher`` (the same on every within row; None/NaN on between rows;
        with two within levels True and NaN, no test). Impossible results are dropped as
        in :func:`rm_anova`: a Mauchly W or p outside [0, 1] or non-finite gives
        ``sphericity`` None, NaN statistics and the reason in ``spher-note``; an eps
        outside [1/(w - 1), 1] or non-finite gives NaN ``eps`` and ``p-GG-corr`` and the
        reason in ``eps-note`` (these columns only when it happens).

    Raises
    ------
    ValidationError
        Missing columns, missing or non-finite values, a non-numeric ``dv``, a factor with
        fewer than 2 levels, an empty or unequally sized between cell, a subject without
        exactly one value at each within level, or a single subject per cell.

    Notes
    -----
    With ``a`` cells of ``n`` subjects and ``w`` within levels, the error degrees of freedom
    are ``a (n - 1)`` (between stratum) and ``(w - 1) a (n - 1)`` (within stratum). When an
    error sum of squares is zero, ``F`` is ``inf`` (``p = 0``) or NaN.

    Examples
    --------
    >>> table = mixed_anova(errors, dv="msae_r", within="size",
    ...                     between=["method", "model"], subject="test_point")
    ... # doctest: +SKIP
    >>> format_anova(table)  # doctest: +SKIP
    """
    factors = _as_factor_list(between)
    _check_frame(df, dv, [within, *factors], subject)
    y, _, _ = _dense_array(df, dv, within, factors, subject)

    k = len(factors)
    subject_axis, within_axis = k, k + 1
    between_axes = tuple(range(k))
    n_per_cell, w = y.shape[subject_axis], y.shape[within_axis]
    n_cells = math.prod(y.shape[:k])
    marg = _Marginals(y)

    # Error terms of the two strata.
    cell_means = marg.mean(between_axes)
    subject_means = marg.mean((*between_axes, subject_axis))
    cell_within_means = marg.mean((*between_axes, within_axis))
    ss_err_between = float(w * np.sum((subject_means - cell_means) ** 2))
    resid_within = y - subject_means - cell_within_means + cell_means
    ss_err_within = float(np.sum(resid_within**2))
    df_err_between = n_cells * (n_per_cell - 1)
    df_err_within = (w - 1) * df_err_between

    eps = math.nan
    # Mauchly's test of the within factor, the same on every within row (the interactions
    # are corrected with the within factor's eps); two levels are spherical: no test.
    sphericity: dict[str, Any] = {"sphericity": True, "W-spher": math.nan, "p-spher": math.nan}
    eps_note = None
    if correction:
        # Subject-by-level residuals from the cell x within means: their covariance is the
        # pooled within-cell covariance (GG epsilon and Mauchly's W do not depend on its
        # scaling; Mauchly's chi-square takes its a (n - 1) degrees of freedom).
        pooled = (y - cell_within_means).reshape(n_cells * n_per_cell, w)
        eps = 1.0 if w == 2 else float(pg.epsilon(pd.DataFrame(pooled), correction="gg"))
        if w > 2:
            source = "the pooled within-cell covariance gave"
            eps_note = _eps_problem(eps, 1.0 / (w - 1), source)
            if eps_note is not None:
                eps = math.nan
            w_spher, p_spher = _pooled_mauchly(pooled, df_err_between)
            spher_note = _mauchly_problem(w_spher, p_spher, source)
            sphericity = (
                {"sphericity": bool(p_spher > _ALPHA), "W-spher": w_spher, "p-spher": p_spher}
                if spher_note is None
                else {"sphericity": None, "W-spher": math.nan, "p-spher": math.nan,
                      "spher-note": spher_note}
            )

    rows: list[dict[str, Any]] = []
    between_terms = _nonempty_subsets(between_axes)
    terms = [
        *[("between", t) for t in between_terms],
        ("within", ()),
        *[("within", t) for t in between_terms],
    ]
    for stratum, term in terms:
        if stratum == "between":
            axes, names = term, [factors[a] for a in term]
            ss_err, df2 = ss_err_between, df_err_between
        else:
            axes, names = (within_axis, *term), [within, *[factors[a] for a in term]]
            ss_err, df2 = ss_err_within, df_err_within
        ss = marg.effect_ss(axes)
        df1 = math.prod(y.shape[a] - 1 for a in axes)
        ms, ms_err, f_val, p_val = _f_test(ss, df1, ss_err, df2)
        row: dict[str, Any] = {
            "Source": " * ".join(names),
            "Stratum": stratum,
            "SS": ss,
            "DF": df1,
            "DF_error": df2,
            "MS": ms,
            "MS_error": ms_err,
            "F": f_val,
            "p-unc": p_val,
            "np2": _partial_eta2(ss, ss_err),
        }
        if correction:
            if stratum == "within":
                row["eps"] = eps
                row["p-GG-corr"] = (
                    float(stats.f.sf(f_val, df1 * eps, df2 * eps))
                    if not math.isnan(f_val) and not math.isnan(eps)
                    else math.nan
                )
                row.update(sphericity)
                if eps_note is not None:
                    row["eps-note"] = eps_note
            else:
                row.update({"eps": math.nan, "p-GG-corr": math.nan, "sphericity": None,
                            "W-spher": math.nan, "p-spher": math.nan})
        rows.append(row)

    table = pd.DataFrame(rows)
    table["DF"] = table["DF"].astype(int)
    table["DF_error"] = table["DF_error"].astype(int)
    return table


# --------------------------------------------------------------------------------------
# repeated-measures ANOVA and paired comparisons (pingouin)
# --------------------------------------------------------------------------------------


def _pick(frame: pd.DataFrame | pd.Series, *names: str, default: Any = math.nan) -> Any:
    """First of several spellings of a pingouin column (they changed between releases)."""
    keys = frame.index if isinstance(frame, pd.Series) else frame.columns
    for name in names:
        if name in keys:
            return frame[name]
    return default


@contextmanager
def _quiet_pingouin():
    """Hide pingouin's own pandas deprecation warnings; they are not the caller's to fix."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module="pingouin")
        warnings.filterwarnings("ignore", category=FutureWarning, module="pingouin")
        yield


def _check_rm(df: pd.DataFrame, dv: str, within: str, subject: str) -> list[Hashable]:
    if not isinstance(within, str):
        raise ValidationError(f"within must be a single column name, got {within!r}")
    _check_frame(df, dv, [within], subject)
    levels = _check_levels(df, within, "within-subjects")
    if df[subject].nunique() < 2:
        raise ValidationError(f"subject column {subject!r} has fewer than 2 subjects")
    # pingouin silently drops incomplete subjects (listwise deletion); the paper's test set
    # is complete, so an incomplete subject is a data error we report instead.
    _check_complete_within(df, [subject], within, levels, "subject")
    return levels


def rm_anova(
    df: pd.DataFrame,
    dv: str,
    within: str,
    subject: str,
) -> pd.DataFrame:
    """One-way repeated-measures ANOVA (the paper's Table I analysis), via pingouin.

    Parameters
    ----------
    df : pandas.DataFrame
        Long format, one row per subject (test point) and within level.
    dv : str
        Numeric dependent variable (e.g. the scaled radial error).
    within : str
        Within-subjects factor, e.g. the training-data source
        (``physical``, ``ballistic``, ``attenuated``).
    subject : str
        Subject identifier (the physical test point).

    Returns
    -------
    pandas.DataFrame
        One row with the columns of :data:`ANOVA_COLUMNS` plus ``eps`` and ``p-GG-corr``
        (Greenhouse-Geisser), and ``sphericity``, ``W-spher``, ``p-spher`` (Mauchly's
        test). With two within levels sphericity holds trivially: ``eps`` is 1,
        ``sphericity`` True and the Mauchly statistics NaN. A Mauchly's test that cannot
        be right (W or p outside [0, 1] or non-finite) is dropped: ``sphericity`` None,
        ``W-spher`` and ``p-spher`` NaN (null in :func:`anova_records`) and an extra
        column ``spher-note`` gives the reason. Likewise an impossible Greenhouse-Geisser
        eps (outside [1/(k - 1), 1] for k levels, or non-finite): ``eps`` and ``p-GG-corr``
        NaN and the reason in ``eps-note``.

    Raises
    ------
    ValidationError
        As :func:`mixed_anova`; in particular a subject lacking a level is an error rather
        than being dropped.
    """
    levels = _check_rm(df, dv, within, subject)
    data = df[[subject, within, dv]].copy()
    data[dv] = data[dv].astype(float)
    with _quiet_pingouin():
        aov = pg.rm_anova(
            data=data,
            dv=dv,
            within=within,
            subject=subject,
            correction=True,
            detailed=True,
            effsize="np2",
        )
    effect = aov.iloc[0]
    error = aov.iloc[1]
    ss, df1 = float(effect["SS"]), int(effect["DF"])
    ss_err, df2 = float(error["SS"]), int(error["DF"])
    two_levels = len(levels) == 2
    p_unc = float(_pick(effect, "p-unc", "p_unc"))
    row: dict[str, Any] = {
        "Source": within,
        "Stratum": "within",
        "SS": ss,
        "DF": df1,
        "DF_error": df2,
        "MS": float(effect["MS"]),
        "MS_error": float(error["MS"]),
        "F": float(effect["F"]),
        "p-unc": p_unc,
        "np2": float(_pick(effect, "np2", default=_partial_eta2(ss, ss_err))),
        "eps": float(_pick(effect, "eps", default=1.0)),
        # pingouin omits the corrected p when it equals the uncorrected one (2 levels).
        "p-GG-corr": float(_pick(effect, "p-GG-corr", "p_GG_corr", default=p_unc)),
        "sphericity": bool(_pick(effect, "sphericity", default=True)) if not two_levels else True,
        "W-spher": float(_pick(effect, "W-spher", "W_spher")) if not two_levels else math.nan,
        "p-spher": float(_pick(effect, "p-spher", "p_spher")) if not two_levels else math.nan,
    }
    problem = None if two_levels else _mauchly_problem(row["W-spher"], row["p-spher"])
    if problem is not None:
        row.update({"sphericity": None, "W-spher": math.nan, "p-spher": math.nan,
                    "spher-note": problem})
    eps_problem = None if two_levels else _eps_problem(row["eps"], 1.0 / (len(levels) - 1))
    if eps_problem is not None:
        row.update({"eps": math.nan, "p-GG-corr": math.nan, "eps-note": eps_problem})
    table = pd.DataFrame([row])
    table["DF"] = table["DF"].astype(int)
    table["DF_error"] = table["DF_error"].astype(int)
    return table


def pairwise(
    df: pd.DataFrame,
    dv: str,
    within: str,
    subject: str,
    padjust: str = "bonf",
    *,
    effsize: str = "hedges",
) -> pd.DataFrame:
    """Paired t-tests between every pair of within levels (e.g. Physical-Ballistic).

    A thin wrapper around ``pingouin.pairwise_tests`` with a validated, balanced design.

    Parameters
    ----------
    df, dv, within, subject
        As in :func:`rm_anova`.
    padjust : {"bonf", "none", "sidak", "holm", "fdr_bh", "fdr_by"}, default "bonf"
        Multiple-comparison correction of the p values.
    effsize : str, default "hedges"
        Effect size passed to pingouin (``"none"``, ``"cohen"``, ``"hedges"``, ...).

    Returns
    -------
    pandas.DataFrame
        One row per pair: ``Contrast`` (``"A-B"``), ``A``, ``B``, ``mean(A)``, ``mean(B)``,
        ``T``, ``dof``, ``alternative``, ``p-unc``, ``p-corr``, ``p-adjust``, ``BF10`` and
        the effect size column named after ``effsize``. ``T`` is positive when ``A`` has the
        larger mean. With a single pair ``p-corr`` equals ``p-unc``.
    """
    if padjust not in _PADJUST:
        raise ValidationError(f"padjust must be one of {_PADJUST}, got {padjust!r}")
    _check_rm(df, dv, within, subject)
    data = df[[subject, within, dv]].copy()
    data[dv] = data[dv].astype(float)
    with _quiet_pingouin():
        res = pg.pairwise_tests(
            data=data,
            dv=dv,
            within=within,
            subject=subject,
            parametric=True,
            padjust=padjust,
            effsize=effsize,
            return_desc=True,
        ).reset_index(drop=True)
    p_unc = _pick(res, "p-unc", "p_unc").astype(float)
    out = pd.DataFrame(
        {
            "Contrast": [f"{a}-{b}" for a, b in zip(res["A"], res["B"], strict=True)],
            "A": res["A"],
            "B": res["B"],
            "mean(A)": _pick(res, "mean(A)", "mean_A").astype(float),
            "mean(B)": _pick(res, "mean(B)", "mean_B").astype(float),
            "T": res["T"].astype(float),
            "dof": res["dof"].astype(float),
            "alternative": res["alternative"],
            "p-unc": p_unc,
            "p-corr": _pick(res, "p-corr", "p_corr", default=p_unc).astype(float),
            "p-adjust": padjust,
            "BF10": _pick(res, "BF10"),
        }
    )
    if effsize != "none" and effsize in res.columns:
        out[effsize] = res[effsize].astype(float)
    return out


# --------------------------------------------------------------------------------------
# reporting
# --------------------------------------------------------------------------------------


#: The significance level a reader compares a printed p with: :func:`format_p` never rounds
#: a p across it.
_ALPHA = 0.05


def format_p(p: float) -> str:
    """``p < 0.0001`` (the paper's finest), else p to 3 significant digits (more if 3 would
    round it across 0.05).

    Two decimals printed p = 0.0547 as "p = 0.05" and a threshold ladder hid how close to
    0.05 a p was; 3 digits alone would still print 0.049996 as "0.0500".
    """
    if math.isnan(p):
        return "p = n/a"
    if p < 0.0001:
        return "p < 0.0001"
    for digits in range(3, 18):
        # "#" keeps trailing zeros, so 0.0500 shows the digits it was rounded to
        text = f"{p:#.{digits}g}"
        if (float(text) < _ALPHA) == (p < _ALPHA):
            return f"p = {text}"
    return f"p = {p!r}"  # pragma: no cover - 17 digits round-trip every float


def _format_f(f_val: float) -> str:
    if math.isnan(f_val):
        return "n/a"
    if math.isinf(f_val):
        return "inf"
    return f"{f_val:.1f}" if abs(f_val) >= 10 else f"{f_val:.2f}"


def _format_df(value: float) -> str:
    # GG-corrected degrees of freedom are fractional; plain ones are integers.
    return str(int(round(value))) if float(value).is_integer() else f"{value:.2f}"


#: How far outside [0, 1] a Mauchly W or p may lie and still be rounding: pingouin 0.7 gives
#: W = 1 + 3.6e-15 for spherical data.
_MAUCHLY_ROUNDING = 1e-9


def _mauchly_problem(w: float, p: float, source: str = "pingouin gave") -> str | None:
    """Why a Mauchly's test result is impossible (W and its p lie in [0, 1]), or None.

    pingouin before 0.7 could return W far above 1 (3795.5 in one study's results.json); a
    verdict from such a test would be noise printed as a finding. ``source`` starts the
    reason (who gave the numbers).
    """
    for name, value in (("W", w), ("p", p)):
        if not math.isfinite(value):
            return f"{source} a non-finite Mauchly {name} ({value!r})"
        if not -_MAUCHLY_ROUNDING <= value <= 1.0 + _MAUCHLY_ROUNDING:
            return f"{source} Mauchly {name} = {value:g}, outside [0, 1]"
    return None


def _eps_problem(eps: float, lowest: float, source: str = "pingouin gave") -> str | None:
    """Why a Greenhouse-Geisser epsilon is impossible, or None.

    Any covariance of ``k`` within levels has eps in [1/(k - 1), 1] (``lowest`` is 1/(k - 1),
    or 1/DF of the row where k is not known: DF >= k - 1 on every within row). An eps
    outside is a broken computation, so it is refused, as an impossible Mauchly W is, rather
    than clipped: clipping 1.3 to 1 would print "spherical" and 0.2 to 1/(k - 1) the
    lower-bound correction, neither of which the data said. Rounding (the tolerance of W)
    is kept as it is.
    """
    if not math.isfinite(eps):
        return f"{source} a non-finite Greenhouse–Geisser eps ({eps!r})"
    if not lowest - _MAUCHLY_ROUNDING <= eps <= 1.0 + _MAUCHLY_ROUNDING:
        return f"{source} Greenhouse–Geisser eps = {eps:g}, outside [{lowest:.3g}, 1]"
    return None


def _cell(table: pd.DataFrame, i: int, *names: str) -> float:
    # a table rebuilt from anova_records (results.json) holds None where the number was NaN
    column = _pick(table, *names, default=None)
    value = None if column is None else column.iloc[i]
    return math.nan if value is None or pd.isna(value) else float(value)


def _sphericity_verdict(value: Any) -> bool | None:
    # None (or NaN in a float column) is "no verdict", not "sphericity holds"
    return bool(value) if isinstance(value, (bool, np.bool_)) else None


def _note(table: pd.DataFrame, i: int, name: str) -> str | None:
    column = _pick(table, name, default=None)
    return column.iloc[i] if column is not None and isinstance(column.iloc[i], str) else None


def _eps_refused(table: pd.DataFrame, i: int, eps: float, df1: float) -> str | None:
    """Why row ``i``'s eps gives no correction: the table's ``eps-note``, or for a table
    straight from pingouin (or an older results.json) an eps outside [1/DF, 1]."""
    note = _note(table, i, "eps-note")
    if note is None and not math.isnan(eps) and df1 > 0:
        note = _eps_problem(eps, 1.0 / df1)
    return note


def _sphericity_text(
    table: pd.DataFrame, i: int, value: Any, eps: float, p_corr: float, has_gg: bool,
    eps_note: str | None = None,
) -> str:
    """What an uncorrected line adds about sphericity: nothing while it holds, else the
    Greenhouse-Geisser p (rejected) or why the test gave no verdict; ``eps_note`` is why
    there is no Greenhouse-Geisser p, if there is a reason."""
    verdict = _sphericity_verdict(value)
    problem = _note(table, i, "spher-note")
    w, p_s = _cell(table, i, "W-spher", "W_spher"), _cell(table, i, "p-spher", "p_spher")
    if verdict is not None and problem is None and not (verdict and math.isnan(w)):
        # a table straight from pingouin carries its verdict beside an impossible W
        problem = _mauchly_problem(w, p_s)
    gg = f"Greenhouse–Geisser eps = {eps:.2f}, {format_p(p_corr)}" if has_gg else ""
    if eps_note is not None:
        gg = f"no Greenhouse–Geisser correction ({eps_note})"
    if problem is not None:
        return f" (no sphericity verdict: {problem}" + (f"; {gg})" if gg else ")")
    if verdict is False:
        return (f"; Mauchly's test rejects sphericity (W = {w:.3g}, {format_p(p_s)}): "
                + (gg or "no Greenhouse–Geisser correction in the table"))
    return ""


def format_anova(
    table: pd.DataFrame,
    *,
    corrected: bool = False,
    label: bool = False,
) -> list[str]:
    """One line per row in the paper's style, e.g. ``"F(1, 496) = 147.2, p < 0.0001"``.

    Parameters
    ----------
    table : pandas.DataFrame
        A table from :func:`mixed_anova` or :func:`rm_anova` (pingouin's own column names
        ``DF1``/``DF2``/``ddof1``/``ddof2``/``p_unc`` are accepted too).
    corrected : bool, default False
        Use the Greenhouse-Geisser corrected p value and degrees of freedom
        (``DF * eps``) on rows that have them; other rows stay uncorrected. Without it, a
        row whose Mauchly's test (``sphericity``, ``W-spher``, ``p-spher``) rejects
        sphericity gets the Greenhouse-Geisser eps and p after the uncorrected test, and a
        row whose test is impossible (W or p outside [0, 1] or non-finite, in the table or
        in the ``spher-note`` of :func:`rm_anova` and :func:`mixed_anova`) gets no verdict
        but the reason. An impossible eps (``eps-note``, or outside [1/DF, 1] in a table
        without one) gives no correction: a corrected line stays uncorrected and says why,
        an uncorrected one names the reason where it would give the corrected p.
    label : bool, default False
        Prefix each line with the row's ``Source`` (``"size: F(8, 3968) = ..."``).

    Returns
    -------
    list of str
        In row order. F has one decimal from 10 up and two below; p is written as
        ``p < 0.0001`` or else to 3 significant digits (``p = 0.0547``, ``p = 0.230``), with
        more digits where 3 would round it across 0.05 (``p = 0.049996``).
    """
    if not isinstance(table, pd.DataFrame):
        raise ValidationError(f"table must be a pandas DataFrame, got {type(table).__name__}")
    df1 = _pick(table, "DF", "DF1", "ddof1", default=None)
    df2 = _pick(table, "DF_error", "DF2", "ddof2", default=None)
    p_col = _pick(table, "p-unc", "p_unc", default=None)
    if df1 is None or df2 is None or p_col is None or "F" not in table.columns:
        raise ValidationError(
            "table needs columns DF, DF_error, F and p-unc (as returned by mixed_anova "
            f"or rm_anova); got {list(table.columns)}"
        )
    sources = _pick(table, "Source", default=None)
    spher = _pick(table, "sphericity", default=None)
    lines: list[str] = []
    for i in range(len(table)):
        d1, d2 = float(df1.iloc[i]), float(df2.iloc[i])
        p = float(p_col.iloc[i])
        eps, p_corr = _cell(table, i, "eps"), _cell(table, i, "p-GG-corr", "p_GG_corr")
        eps_note = _eps_refused(table, i, eps, d1)
        has_gg = not math.isnan(eps) and not math.isnan(p_corr) and eps_note is None
        if corrected and has_gg:
            d1, d2, p = d1 * eps, d2 * eps, p_corr
        text = (
            f"F({_format_df(d1)}, {_format_df(d2)}) = {_format_f(float(table['F'].iloc[i]))}, "
            f"{format_p(p)}"
        )
        if corrected and eps_note is not None:
            text += f" (not corrected: {eps_note})"
        if spher is not None and not corrected:
            text += _sphericity_text(table, i, spher.iloc[i], eps, p_corr, has_gg, eps_note)
        if label and sources is not None:
            text = f"{sources.iloc[i]}: {text}"
        lines.append(text)
    return lines


def _json_value(value: Any) -> Any:
    if value is None or value is pd.NA or value is pd.NaT:
        return None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        # JSON has no NaN/Infinity; both mean "not available" for these statistics.
        return float(value) if math.isfinite(value) else None
    if isinstance(value, str):
        return value
    return str(value)


def anova_records(table: pd.DataFrame) -> list[dict[str, Any]]:
    """The rows of a table as JSON-safe dicts.

    Numbers become Python ``int``/``float``, booleans ``bool``, NaN and infinities
    ``None``, and anything else its ``str``; column names are kept as strings.

    Parameters
    ----------
    table : pandas.DataFrame
        Output of :func:`mixed_anova`, :func:`rm_anova` or :func:`pairwise`.

    Returns
    -------
    list of dict
        One dict per row, safe for ``json.dumps(..., allow_nan=False)``.
    """
    if not isinstance(table, pd.DataFrame):
        raise ValidationError(f"table must be a pandas DataFrame, got {type(table).__name__}")
    columns = [str(c) for c in table.columns]
    return [
        {col: _json_value(val) for col, val in zip(columns, row, strict=True)}
        for row in table.itertuples(index=False, name=None)
    ]
