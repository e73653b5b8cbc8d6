"""Pre-learning analysis of a task/meta parameter table: PCA, LLE, complexity, regression groups.

This is the paper's a priori stage (Sections 3.3, 4.4.1, 5.1) made generic: any table of
numeric parameters (by default the five throwing parameters) is standardised, then

1. **PCA** gives the explained variance per component, the number of components needed
   for 95 % and 99 % of the variance, and the loadings (Figs. 4 and 5).
2. **LLE** embeds the points in as many dimensions as PCA needed for 95 %: the linear
   dimension bounds the nonlinear one (Section 4.4.1).
3. A **local-PCA intrinsic dimension** is read off the same k-nearest-neighbour
   neighbourhoods LLE uses; it answers "how many dimensions does the manifold have"
   where PCA only answers "how many does its linear span have".
4. A **dispersion read-out** per embedding axis (spread and a uniformity score) makes the
   paper's "less uniform dispersion = more complex" (Fig. 6, Section 5.1) a number.
5. **Regression groups**: parameters whose variance-weighted loadings point the same way in
   the retained principal subspace are grouped, and each output (meta) parameter gets
   the input (task) parameters of its group plus every input that no output claims
   (the paper's gamma_R(r, alpha, h) and gamma_beta(r, alpha, h), Eq. 9).

Everything is deterministic for a given ``random_state``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy.cluster.hierarchy import fcluster, linkage
from sklearn.decomposition import PCA
from sklearn.manifold import LocallyLinearEmbedding
from sklearn.neighbors import NearestNeighbors
from sklearn.preprocessing import StandardScaler

from .._json import to_jsonable
from .._validation import positive_int
from ..data.tables import data_row, read_table, validate_table
from ..errors import ValidationError

__all__ = [
    "DEFAULT_COUPLING_THRESHOLD",
    "DEFAULT_LLE_NEIGHBORS",
    "DEFAULT_N_BINS",
    "Dispersion",
    "ManifoldAnalysis",
    "analyze",
    "minimum_rows",
    "read_data",
]

SUMMARY_FORMAT = "dmpmanifold-analysis"
SUMMARY_VERSION = 1


# 12 neighbours: standard LLE needs k > d (the neighbours must span the d-dimensional
# tangent patch) and the local PCA estimate needs k + 1 > D points to see all D column
# directions, so k must exceed 5 for the throwing table; about twice D keeps every local fit
# over-determined and the weights stable (with the default regulariser), while 12 of a
# 100-1000 point data set stays small enough for the neighbourhood to be nearly flat.
DEFAULT_LLE_NEIGHBORS = 12
# Ten equal-width bins: the uniformity score then means the same for the paper's 125- and
# 1000-point data sets (its finite-sample bias, about (B - 1) / (2 n ln B), stays below
# 0.02 from n = 125 on), and ten bins are what one judges a scatter plot's evenness by.
DEFAULT_N_BINS = 10
# Average |cosine| of 0.5 (60 degrees) between variance-weighted loading vectors: a pair
# that shares more than a quarter of its (retained) variance direction belongs together.
DEFAULT_COUPLING_THRESHOLD = 0.5
VARIANCE_LEVELS: tuple[float, float] = (0.95, 0.99)
LOCAL_VARIANCE_LEVEL = 0.95
# numerical slack so that a cumulative ratio of 0.95 exactly (up to round-off) counts as 95 %
_LEVEL_SLACK = 1e-10
_MAX_ABS = 1e150  # largest |value| of an analysed column (see _column_matrix)
_DENSE_LIMIT = 5000  # largest n for which an ARPACK failure is retried with the dense solver


# --------------------------------------------------------------------------------------------
# result types
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Dispersion:
    """How the points spread along each axis of an embedding.

    Attributes
    ----------
    axes : tuple of str
        Axis names (``"PC1"``, ``"LLE1"``, ...).
    std, iqr, range : ndarray, shape (k,)
        Standard deviation, inter-quartile range and full range of the coordinates.
    uniformity : ndarray, shape (k,)
        Normalised histogram entropy ``H / ln(B)`` of the coordinates in ``n_bins`` = B
        equal-width bins spanning [min, max]: 1 for points spread evenly over their range,
        about 0.9 for a bell-shaped spread, towards 0 as they crowd into a few bins
        (0 for a constant axis). Read as in the paper: *less uniform = more complex*, i.e. the
        parameters are more constrained and need a finer map (more kernels, a larger network).
        Values are comparable between data sets of similar size and the same ``n_bins``.
    n_bins : int
        B.
    """

    axes: tuple[str, ...]
    std: np.ndarray
    iqr: np.ndarray
    range: np.ndarray
    uniformity: np.ndarray
    n_bins: int

    @property
    def mean_uniformity(self) -> float:
        """Mean uniformity over the axes (NaN-free; 0.0 if there are no axes)."""
        return float(np.mean(self.uniformity)) if self.uniformity.size else 0.0

    @property
    def min_uniformity(self) -> float:
        """The least uniform axis' score: where the strongest concentration is."""
        return float(np.min(self.uniformity)) if self.uniformity.size else 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe record."""
        return {
            "axes": list(self.axes),
            "std": _floats(self.std),
            "iqr": _floats(self.iqr),
            "range": _floats(self.range),
            "uniformity": _floats(self.uniformity),
            "mean_uniformity": self.mean_uniformity,
            "min_uniformity": self.min_uniformity,
            "n_bins": int(self.n_bins),
        }


@dataclass(frozen=True, eq=False)
class ManifoldAnalysis:
    """Result of :func:`analyze`. Arrays are read-only views; shapes use n rows, D columns.

    Attributes
    ----------
    columns : tuple of str
        The analysed parameters, in table order of the selection.
    values : ndarray, shape (n, D)
        The raw values (for colouring plots).
    mean, scale : ndarray, shape (D,)
        The standardisation: ``z = (x - mean) / scale`` (population standard deviation).
    explained_variance : ndarray, shape (D,)
        PCA eigenvalues of the standardised data (sum = D * n / (n - 1)).
    explained_variance_ratio, cumulative_variance_ratio : ndarray, shape (D,)
    n_components_95, n_components_99 : int
        Fewest components whose cumulative ratio reaches 95 % / 99 %.
    loadings : ndarray, shape (D, D)
        ``loadings[k, j]`` is the weight of parameter j in component k (sklearn's
        ``components_``), signed so that each component's largest-magnitude weight is positive.
    communality : ndarray, shape (D,)
        Share of each parameter's variance carried by the first ``n_components_95``
        components: the paper's "larger weights in the top components = more important".
    pca_scores : ndarray, shape (n, D)
        The standardised points in principal coordinates.
    lle_embedding : ndarray, shape (n, lle_n_components)
    lle_n_components, lle_neighbors : int
    lle_reconstruction_error : float
    lle_eigen_solver : str
        The solver that produced the embedding (``"arpack"`` or ``"dense"``).
    lle_plot_embedding : ndarray, shape (n, min(3, D))
        The first three LLE coordinates for Fig. 6; when ``lle_n_components < 3`` a separate
        embedding with more components is computed just for the plot (``lle_plot_is_extra``).
    lle_plot_is_extra : bool
    intrinsic_dimension : int
        Median over points (upper median) of the local dimension: the number of principal
        components of each point's neighbourhood (itself and its ``lle_neighbors`` nearest
        neighbours, standardised space) that explain 95 % of the local variance. Curvature
        inside a neighbourhood adds variance off its tangent plane, so a strongly bent manifold
        sampled sparsely reads one too high; with k + 1 points in D columns a full-dimensional
        cloud reads D or D - 1. ``local_dimension_fractions()`` shows how clear-cut it is.
    local_dimensions : ndarray of int, shape (n,)
    pca_dispersion, lle_dispersion : Dispersion
        Over the first ``n_components_95`` principal axes and over all LLE axes.
    coupling : ndarray, shape (D, D)
        |cosine| between parameters' variance-weighted loading vectors in the retained
        principal subspace (see :func:`analyze`); 1 on the diagonal.
    groups : tuple of tuple of str
        Parameters that belong in the same regression equation.
    outputs, inputs : tuple of str
        Which parameters are estimated (meta) and which feed the estimate (task, free meta).
    equations : dict of str to list of str
        For each output, the inputs its regression should use: the group's inputs first, then
        the inputs shared by every equation.
    equation_details : dict
        Per output: ``primary``, ``shared``, ``omitted`` inputs, ``coupling`` to each input and
        an optional ``note``.
    settings : dict
        The arguments the analysis ran with (neighbours, seed, thresholds, bins).
    """

    columns: tuple[str, ...]
    values: np.ndarray
    mean: np.ndarray
    scale: np.ndarray
    explained_variance: np.ndarray
    explained_variance_ratio: np.ndarray
    cumulative_variance_ratio: np.ndarray
    n_components_95: int
    n_components_99: int
    loadings: np.ndarray
    communality: np.ndarray
    pca_scores: np.ndarray
    lle_embedding: np.ndarray
    lle_n_components: int
    lle_neighbors: int
    lle_reconstruction_error: float
    lle_eigen_solver: str
    lle_plot_embedding: np.ndarray
    lle_plot_is_extra: bool
    intrinsic_dimension: int
    local_dimensions: np.ndarray
    pca_dispersion: Dispersion
    lle_dispersion: Dispersion
    coupling: np.ndarray
    groups: tuple[tuple[str, ...], ...]
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    equations: dict[str, list[str]]
    equation_details: dict[str, dict[str, Any]]
    settings: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"ManifoldAnalysis(n_samples={self.n_samples}, columns={self.columns}, "
            f"n_components_95={self.n_components_95}, n_components_99={self.n_components_99}, "
            f"lle_n_components={self.lle_n_components}, intrinsic_dimension={self.intrinsic_dimension}, "
            f"groups={self.groups})"
        )

    @property
    def n_samples(self) -> int:
        """Number of rows analysed."""
        return int(self.values.shape[0])

    @property
    def component_names(self) -> tuple[str, ...]:
        """``("PC1", ..., "PCD")``."""
        return tuple(f"PC{k + 1}" for k in range(len(self.columns)))

    def variance_table(self) -> pd.DataFrame:
        """One row per component: explained and cumulative variance, in per cent."""
        return pd.DataFrame(
            {
                "component": list(self.component_names),
                "explained_pct": 100.0 * self.explained_variance_ratio,
                "cumulative_pct": 100.0 * self.cumulative_variance_ratio,
            }
        )

    def loadings_table(self) -> pd.DataFrame:
        """Loadings as a table: rows are components, columns are parameters."""
        return pd.DataFrame(self.loadings, index=list(self.component_names), columns=list(self.columns))

    def local_dimension_fractions(self) -> dict[int, float]:
        """Fraction of points whose neighbourhood needs d components, for each d that occurs."""
        dims, counts = np.unique(self.local_dimensions, return_counts=True)
        return {int(d): float(c) / self.n_samples for d, c in zip(dims, counts)}

    def input_groups(
        self, input_columns: Sequence[str] | None = None, output_columns: Sequence[str] | None = None
    ) -> list[list[int]]:
        """The equations as column indices, the form a kernel map's ``input_groups`` takes.

        Parameters
        ----------
        input_columns : sequence of str, optional
            The estimator's input columns in its order (default: ``self.inputs``).
        output_columns : sequence of str, optional
            Its outputs in order (default: ``self.outputs``).

        Returns
        -------
        list of list of int
            For each output, the indices into ``input_columns`` of the inputs that feed it.
        """
        ins = list(self.inputs if input_columns is None else input_columns)
        outs = list(self.outputs if output_columns is None else output_columns)
        groups = []
        for out in outs:
            if out not in self.equations:
                raise ValidationError(f"no suggested equation for {out!r}; the analysis has {list(self.equations)}")
            missing = [c for c in self.equations[out] if c not in ins]
            if missing:
                raise ValidationError(f"the equation of {out} needs input(s) {missing}, not among {ins}")
            groups.append([ins.index(c) for c in self.equations[out]])
        return groups

    def complexity(self) -> dict[str, Any]:
        """The read-outs the paper judges complexity by, in one place.

        More components for 95 %, a higher intrinsic dimension, and lower (less uniform)
        dispersion scores each mean a more complex manifold: more kernels per axis, a deeper
        or wider network.
        """
        return {
            "n_components_95": self.n_components_95,
            "n_components_99": self.n_components_99,
            "intrinsic_dimension": self.intrinsic_dimension,
            "pca_mean_uniformity": self.pca_dispersion.mean_uniformity,
            "pca_min_uniformity": self.pca_dispersion.min_uniformity,
            "lle_mean_uniformity": self.lle_dispersion.mean_uniformity,
            "lle_min_uniformity": self.lle_dispersion.min_uniformity,
        }

    def to_dict(self) -> dict[str, Any]:
        """Every summary number as JSON-safe Python types (no per-point arrays)."""
        cols = list(self.columns)
        comps = list(self.component_names)
        return {
            "format": SUMMARY_FORMAT,
            "format_version": SUMMARY_VERSION,
            "columns": cols,
            "n_samples": self.n_samples,
            "settings": to_jsonable(self.settings),
            "standardisation": {"mean": _floats(self.mean), "scale": _floats(self.scale)},
            "pca": {
                "components": comps,
                "explained_variance": _floats(self.explained_variance),
                "explained_variance_ratio": _floats(self.explained_variance_ratio),
                "cumulative_variance_ratio": _floats(self.cumulative_variance_ratio),
                "n_components_95": self.n_components_95,
                "n_components_99": self.n_components_99,
                "loadings": {c: dict(zip(cols, _floats(row))) for c, row in zip(comps, self.loadings)},
                "communality": dict(zip(cols, _floats(self.communality))),
            },
            "lle": {
                "n_components": self.lle_n_components,
                "n_neighbors": self.lle_neighbors,
                "reconstruction_error": float(self.lle_reconstruction_error),
                "eigen_solver": self.lle_eigen_solver,
                "plot_n_components": int(self.lle_plot_embedding.shape[1]),
                "plot_is_extra": bool(self.lle_plot_is_extra),
            },
            "intrinsic_dimension": {
                "estimate": self.intrinsic_dimension,
                "method": "local PCA on each point and its lle_neighbors nearest neighbours; "
                "components for 95 % of local variance; upper median over points",
                "n_neighbors": self.lle_neighbors,
                "variance_level": LOCAL_VARIANCE_LEVEL,
                "fraction_by_dimension": {str(d): f for d, f in self.local_dimension_fractions().items()},
            },
            "dispersion": {"pca": self.pca_dispersion.to_dict(), "lle": self.lle_dispersion.to_dict()},
            "complexity": to_jsonable(self.complexity()),
            "grouping": {
                "coupling": {a: dict(zip(cols, _floats(row))) for a, row in zip(cols, self.coupling)},
                "groups": [list(g) for g in self.groups],
                "outputs": list(self.outputs),
                "inputs": list(self.inputs),
                "equations": {k: list(v) for k, v in self.equations.items()},
                "details": to_jsonable(self.equation_details),
            },
        }

    def describe(self, label: str | None = None) -> str:
        """A plain-text report: variance table, dimensions, dispersion, groups, equations."""
        head = f"Manifold analysis{f' [{label}]' if label else ''}: {self.n_samples} rows x "
        head += f"{len(self.columns)} standardised columns ({', '.join(self.columns)})"
        lines = [head, "", f"{'component':<10} {'explained %':>12} {'cumulative %':>13}"]
        for name, ev, cum in zip(self.component_names, self.explained_variance_ratio, self.cumulative_variance_ratio):
            lines.append(f"{name:<10} {100 * ev:>12.2f} {100 * cum:>13.2f}")
        lines.append("")
        lines.append(
            f"components for 95 % of variance: {self.n_components_95}; for 99 %: {self.n_components_99}"
        )
        how = "given" if self.settings.get("n_components_lle") is not None else "= PCA's 95 % count"
        lines.append(
            f"LLE: {self.lle_n_components} component(s) ({how}), {self.lle_neighbors} neighbours, "
            f"{self.lle_eigen_solver} solver, reconstruction error {self.lle_reconstruction_error:.3g}"
        )
        fr = ", ".join(f"d={d}: {100 * f:.0f} %" for d, f in self.local_dimension_fractions().items())
        lines.append(f"intrinsic dimension (local PCA, 95 %): {self.intrinsic_dimension}  ({fr})")
        lines.append("dispersion uniformity (1 = even, lower = more concentrated = more complex):")
        for tag, disp in (("PCA", self.pca_dispersion), ("LLE", self.lle_dispersion)):
            per_axis = "  ".join(f"{a} {u:.3f}" for a, u in zip(disp.axes, disp.uniformity))
            lines.append(f"  {tag}: {per_axis}   (mean {disp.mean_uniformity:.3f})")
        lines.append("")
        lines.append("groups: " + "  ".join("[" + ", ".join(g) + "]" for g in self.groups))
        if self.equations:
            lines.append("suggested regressions:")
            for out, ins in self.equations.items():
                det = self.equation_details[out]
                extra = f"   ({det['note']})" if det.get("note") else ""
                lines.append(f"  {out} <- {', '.join(ins) if ins else '(no inputs)'}{extra}")
        else:
            lines.append("suggested regressions: none (no output/input parameters among the columns)")
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# input handling
# --------------------------------------------------------------------------------------------
def minimum_rows(n_columns: int, lle_neighbors: int = DEFAULT_LLE_NEIGHBORS) -> int:
    """Fewest rows :func:`analyze` accepts: ``max(lle_neighbors + 1, n_columns + 1)``.

    Every point needs ``lle_neighbors`` other points for its LLE patch and local PCA, and
    PCA needs ``n_columns + 1`` points before D standardised columns can span D dimensions.
    Far more rows than that are needed for the answers to mean anything (the paper used 1000).
    """
    return max(int(lle_neighbors) + 1, int(n_columns) + 1)


def read_data(path: str | os.PathLike, columns: Sequence[str] | None = None,
              positive: Sequence[str] = ()) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a CSV (``#`` comments skipped) or Parquet data file; returns ``(table, metadata)``.

    Uses :func:`dmpmanifold.data.tables.read_table`, and validates with
    :func:`~dmpmanifold.data.tables.validate_table` the requested ``columns``, or else every
    numeric column (``positive`` names lengths that must be > 0): the analysis standardises, so units do not change
    its answer, but a table that cannot mean what it says (a negative radius, booleans,
    millimetres in a ``_m`` column) is refused here as everywhere else.
    """
    df, meta = read_table(path, required=())
    # booleans among them, so that validate_table refuses them naming the file
    required = tuple(columns) if columns else tuple(
        str(c) for c in df.columns if _is_numeric(df[c]) or pd.api.types.is_bool_dtype(df[c]))
    validate_table(df, required, source=str(path), positive=positive)
    return pd.DataFrame(df), dict(meta)


def _as_frame(table: Any) -> pd.DataFrame:
    if isinstance(table, pd.DataFrame):
        return table
    if isinstance(table, (str, os.PathLike)):
        return read_data(table)[0]
    if isinstance(table, Mapping):
        try:
            return pd.DataFrame(dict(table))
        except ValueError as exc:
            raise ValidationError(f"table cannot be made into a DataFrame: {exc}") from None
    raise ValidationError(
        f"table must be a pandas DataFrame, a mapping of column name to values, or a data-file path; "
        f"got {type(table).__name__}"
    )


def _split_names(value: str | Sequence[str] | None, what: str) -> list[str] | None:
    if value is None:
        return None
    names = [s.strip() for s in value.split(",")] if isinstance(value, str) else [str(s) for s in value]
    if any(not n for n in names):
        raise ValidationError(f"{what} contains an empty name: {value!r}")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ValidationError(f"{what} names a column more than once: {dup}")
    return names


def _select_columns(df: pd.DataFrame, columns: Sequence[str] | None) -> list[str]:
    available = [str(c) for c in df.columns]
    if columns is not None:
        unknown = [c for c in columns if c not in available]
        if unknown:
            raise ValidationError(f"unknown column(s) {unknown}; the table has {available}")
        chosen = list(columns)
    else:
        chosen = [str(c) for c in df.columns if _is_numeric(df[c])]
    if len(chosen) < 2:
        raise ValidationError(
            f"the analysis needs at least 2 numeric columns, got {chosen or 'none'} (table has {available})"
        )
    return chosen


def _is_numeric(series: pd.Series) -> bool:
    # pandas counts booleans as numeric; True is no measurement (read_data refuses them too)
    return (bool(pd.api.types.is_numeric_dtype(series)) and not pd.api.types.is_complex_dtype(series)
            and not pd.api.types.is_bool_dtype(series))


def _column_matrix(df: pd.DataFrame, columns: Sequence[str]) -> np.ndarray:
    lookup = {str(c): c for c in df.columns}
    out = np.empty((len(df), len(columns)))  # (n, D)
    for j, name in enumerate(columns):
        series = df[lookup[name]]
        if pd.api.types.is_bool_dtype(series):
            raise ValidationError(f"column {name} holds booleans ({series.iloc[0]} at {data_row(0)}), not numbers")
        if not _is_numeric(series):
            # name the first offending value and its row (from 1 after the header), as fit does
            bad = np.flatnonzero(pd.to_numeric(series, errors="coerce").isna().to_numpy() & series.notna().to_numpy())
            where = f": {series.iloc[int(bad[0])]!r} at {data_row(int(bad[0]))}" if len(bad) else ""
            raise ValidationError(f"column {name} is not numeric (dtype {series.dtype}){where}")
        col = series.to_numpy(dtype=np.float64)
        bad = ~np.isfinite(col)
        if bad.any():
            rows = np.flatnonzero(bad)
            raise ValidationError(
                f"column {name} has {rows.size} NaN or infinite value(s), first at {data_row(int(rows[0]))}"
            )
        out[:, j] = col
    for j, name in enumerate(columns):
        col = out[:, j]
        # squares of the standardisation overflow beyond this (1e6 rows of 1e150 still sum
        # below float64's 1.8e308); a column of 1e300 came out as "Input X contains NaN"
        peak = float(np.max(np.abs(col)))
        if peak > _MAX_ABS:
            raise ValidationError(f"column {name} has |value| up to {peak:g}, too large to standardise "
                                  f"(above {_MAX_ABS:g}); rescale it")
        # a column that does not vary cannot be standardised and carries no information
        if np.ptp(col) <= 1e-12 * max(1.0, peak):
            raise ValidationError(f"column {name} is constant ({col[0]:g}); leave it out of the columns")
    return out


def _resolve_roles(
    columns: Sequence[str], outputs: Sequence[str] | None, inputs: Sequence[str] | None
) -> tuple[list[str], list[str]]:
    def pick(given: Sequence[str] | None, what: str) -> list[str]:
        if given is None:
            return []
        missing = [c for c in given if c not in columns]
        if missing:
            raise ValidationError(f"{what} {missing} are not among the analysed columns {list(columns)}")
        return list(given)

    outs = pick(outputs, "outputs")
    ins = pick(inputs, "inputs")
    both = sorted(set(outs) & set(ins))
    if both:
        raise ValidationError(f"{both} cannot be both an output and an input of the regressions")
    return outs, ins


# --------------------------------------------------------------------------------------------
# the analysis
# --------------------------------------------------------------------------------------------
def analyze(
    table: pd.DataFrame | Mapping[str, Any] | str | os.PathLike,
    columns: str | Sequence[str] | None = None,
    lle_neighbors: int = DEFAULT_LLE_NEIGHBORS,
    random_state: int = 0,
    n_components_lle: int | None = None,
    *,
    outputs: str | Sequence[str] | None = None,
    inputs: str | Sequence[str] | None = None,
    coupling_threshold: float = DEFAULT_COUPLING_THRESHOLD,
    n_bins: int = DEFAULT_N_BINS,
) -> ManifoldAnalysis:
    """Analyse the structure of a parameter table as the paper does before learning a map.

    Parameters
    ----------
    table : DataFrame, mapping or path
        One row per sample (throw). A path is read with :func:`read_data`.
    columns : sequence of str or comma-separated str, optional
        Parameters to analyse. Default: every numeric column.
    lle_neighbors : int
        k of LLE and of the local-PCA neighbourhoods (default 12: see
        ``DEFAULT_LLE_NEIGHBORS``). Must exceed the LLE dimension.
    random_state : int
        Seeds the ARPACK start vector of the LLE eigen-solver; nothing else is random.
    n_components_lle : int, optional
        LLE dimension. Default: the number of principal components for 95 % of the variance
        (the linear dimension bounds the nonlinear one, Section 4.4.1).
    outputs, inputs : sequence of str, optional
        Roles for the regression suggestion (a task's meta parameters as outputs, its task
        parameters as inputs). Without both no equations are made.
    coupling_threshold : float in (0, 1)
        Average |cosine| above which parameters are grouped (default 0.5).
    n_bins : int
        Histogram bins of the uniformity score (default 10).

    Returns
    -------
    ManifoldAnalysis

    Raises
    ------
    ValidationError
        Unknown or duplicated columns, fewer than 2 columns, non-numeric (booleans included),
        NaN/inf, constant or too large (|value| > 1e150) columns, fewer rows than :func:`minimum_rows`, or inconsistent settings.

    Notes
    -----
    **Grouping.** Let ``m = n_components_95`` and ``a_j = (sqrt(lambda_k) * L[k, j])_{k<m}`` the
    variance-weighted loading vector of parameter j (its correlations with the retained
    components). The coupling of two parameters is ``|cos(a_i, a_j)|``: near 1 when their
    weights are high in the same components, near 0 when they live in different ones. Unlike
    "the component where a parameter's weight is largest" it does not change when two
    components have nearly equal variance and PCA mixes them arbitrarily (which happens
    on the throwing data: the angle and the distance blocks carry similar variance).
    Groups are the clusters of average-linkage hierarchical clustering on ``1 - coupling``
    cut at ``1 - coupling_threshold``.

    **Equations.** For each output: the inputs in its group (*primary*), then every input
    whose group holds no output (*shared*: weakly coupled parameters such as h, which must
    still enter each map because without them the inverse map is not a function). Inputs
    grouped with another output are *omitted*. An output whose group has no input gets its
    most-coupled input as primary, with a note.
    """
    df = _as_frame(table)
    chosen = _select_columns(df, _split_names(columns, "columns"))
    outs, ins = _resolve_roles(chosen, _split_names(outputs, "outputs"), _split_names(inputs, "inputs"))
    k = positive_int(lle_neighbors, "lle_neighbors", minimum=2)
    seed = positive_int(random_state, "random_state", minimum=0)
    bins = positive_int(n_bins, "n_bins", minimum=2)
    try:
        threshold = float(coupling_threshold)
    except (TypeError, ValueError):
        raise ValidationError(f"coupling_threshold must be a number in (0, 1), got {coupling_threshold!r}") from None
    if not 0.0 < threshold < 1.0:
        raise ValidationError(f"coupling_threshold must be in (0, 1), got {coupling_threshold!r}")
    n_cols = len(chosen)
    need = minimum_rows(n_cols, k)
    if len(df) < need:
        raise ValidationError(
            f"too few rows: {len(df)}; {n_cols} columns with lle_neighbors={k} need at least {need} "
            f"(max(lle_neighbors + 1, n_columns + 1))"
        )
    x = _column_matrix(df, chosen)  # (n, D)

    scaler = StandardScaler().fit(x)
    z = scaler.transform(x)  # (n, D), zero mean, unit population variance

    # full SVD: exact and deterministic; D is tiny
    pca = PCA(svd_solver="full").fit(z)
    comps = pca.components_.copy()  # (D, D): row k = component k
    # sklearn's sign is arbitrary: make the largest-magnitude weight positive so figures and
    # summaries read the same way from run to run and data set to data set
    flip = np.sign(comps[np.arange(n_cols), np.argmax(np.abs(comps), axis=1)])
    comps *= flip[:, None]
    scores = z @ comps.T  # (n, D)
    ev = pca.explained_variance_.copy()  # (D,)
    ratio = pca.explained_variance_ratio_.copy()
    cum = np.minimum(np.cumsum(ratio), 1.0)
    n95, n99 = (_components_for(cum, level) for level in VARIANCE_LEVELS)

    weighted = comps.T * np.sqrt(ev)[None, :]  # (D params, D comps): correlations x sqrt(n/(n-1))
    total = np.sum(weighted**2, axis=1)
    communality = np.sum(weighted[:, :n95] ** 2, axis=1) / np.where(total > 0, total, 1.0)
    coupling = _coupling(weighted[:, :n95])  # (D, D)
    groups = _groups(chosen, coupling, threshold)
    equations, details = _equations(chosen, groups, coupling, outs, ins)

    d = n95 if n_components_lle is None else positive_int(n_components_lle, "n_components_lle")
    if d > n_cols:
        raise ValidationError(f"n_components_lle={d} exceeds the number of columns ({n_cols})")
    if k <= d:
        raise ValidationError(f"lle_neighbors ({k}) must exceed the LLE dimension ({d})")
    embedding, recon, solver = _lle(z, d, k, seed)  # (n, d)
    plot_d = min(3, n_cols)
    if d >= plot_d:
        plot_embedding, extra = embedding[:, :plot_d], False
    elif k > plot_d:
        plot_embedding, extra = _lle(z, plot_d, k, seed)[0], True
    else:  # too few neighbours for a 3-D embedding: show what the analysis has
        plot_embedding, extra = embedding, False

    local = _local_dimensions(z, k)  # (n,)
    intrinsic = int(np.quantile(local, 0.5, method="higher"))

    pca_disp = _dispersion(scores[:, :n95], [f"PC{i + 1}" for i in range(n95)], bins)
    lle_disp = _dispersion(embedding, [f"LLE{i + 1}" for i in range(d)], bins)

    settings = {
        "lle_neighbors": k,
        "random_state": seed,
        "n_components_lle": None if n_components_lle is None else d,
        "coupling_threshold": threshold,
        "n_bins": bins,
        "variance_levels": list(VARIANCE_LEVELS),
        "local_variance_level": LOCAL_VARIANCE_LEVEL,
    }
    return ManifoldAnalysis(
        columns=tuple(chosen),
        values=_frozen(x),
        mean=_frozen(scaler.mean_),
        scale=_frozen(scaler.scale_),
        explained_variance=_frozen(ev),
        explained_variance_ratio=_frozen(ratio),
        cumulative_variance_ratio=_frozen(cum),
        n_components_95=n95,
        n_components_99=n99,
        loadings=_frozen(comps),
        communality=_frozen(communality),
        pca_scores=_frozen(scores),
        lle_embedding=_frozen(embedding),
        lle_n_components=d,
        lle_neighbors=k,
        lle_reconstruction_error=float(recon),
        lle_eigen_solver=solver,
        lle_plot_embedding=_frozen(plot_embedding),
        lle_plot_is_extra=bool(extra),
        intrinsic_dimension=intrinsic,
        local_dimensions=_frozen(local),
        pca_dispersion=pca_disp,
        lle_dispersion=lle_disp,
        coupling=_frozen(coupling),
        groups=groups,
        outputs=tuple(outs),
        inputs=tuple(ins),
        equations=equations,
        equation_details=details,
        settings=settings,
    )


def _components_for(cumulative: np.ndarray, level: float) -> int:
    """Fewest leading components whose cumulative ratio reaches ``level``."""
    reached = np.flatnonzero(cumulative >= level - _LEVEL_SLACK)
    return int(reached[0]) + 1 if reached.size else int(cumulative.size)


def _coupling(weighted: np.ndarray) -> np.ndarray:
    """|cos| between the rows of ``weighted`` (D, m); a zero row couples with nothing."""
    norms = np.linalg.norm(weighted, axis=1)  # (D,)
    safe = np.where(norms > 0, norms, 1.0)
    unit = weighted / safe[:, None]
    c = np.clip(np.abs(unit @ unit.T), 0.0, 1.0)  # (D, D)
    np.fill_diagonal(c, 1.0)
    return c


def _groups(names: Sequence[str], coupling: np.ndarray, threshold: float) -> tuple[tuple[str, ...], ...]:
    dist = 1.0 - coupling
    condensed = dist[np.triu_indices(len(names), k=1)]  # scipy's condensed order
    labels = fcluster(linkage(condensed, method="average"), t=1.0 - threshold, criterion="distance")
    order: dict[int, list[str]] = {}
    for name, lab in zip(names, labels):  # groups and members in column order
        order.setdefault(int(lab), []).append(name)
    return tuple(tuple(g) for g in order.values())


def _equations(
    names: Sequence[str],
    groups: Sequence[Sequence[str]],
    coupling: np.ndarray,
    outputs: Sequence[str],
    inputs: Sequence[str],
) -> tuple[dict[str, list[str]], dict[str, dict[str, Any]]]:
    if not outputs or not inputs:
        return {}, {}
    idx = {c: i for i, c in enumerate(names)}
    group_of = {c: gi for gi, g in enumerate(groups) for c in g}
    claimed = {group_of[o] for o in outputs}
    shared = [i for i in inputs if group_of[i] not in claimed]
    equations: dict[str, list[str]] = {}
    details: dict[str, dict[str, Any]] = {}
    for out in outputs:
        primary = [i for i in inputs if group_of[i] == group_of[out]]
        note = None
        if not primary:
            # an output needs at least one input it is tied to: take the closest one
            best = max(inputs, key=lambda i: coupling[idx[out], idx[i]])
            primary = [best]
            note = f"no input grouped with {out}; using the most coupled one, {best}"
        eq = primary + [i for i in shared if i not in primary]
        equations[out] = eq
        details[out] = {
            "primary": primary,
            "shared": [i for i in shared if i not in primary],
            "omitted": [i for i in inputs if i not in eq],
            "coupling": {i: float(coupling[idx[out], idx[i]]) for i in inputs},
            "note": note,
        }
    return equations, details


def _lle(z: np.ndarray, d: int, k: int, seed: int) -> tuple[np.ndarray, float, str]:
    """Standard LLE; ARPACK (seeded) as sklearn's 'auto' picks it, dense if ARPACK fails."""
    n = z.shape[0]
    solver = "arpack" if (n > 200 and d + 1 < 10) else "dense"  # sklearn's own 'auto' rule
    try:
        model = LocallyLinearEmbedding(
            n_neighbors=k, n_components=d, eigen_solver=solver, random_state=seed, method="standard"
        )
        emb = model.fit_transform(z)
    except ValueError:
        # ARPACK's shift-invert can hit an exactly singular matrix (e.g. repeated points)
        if solver != "arpack" or n > _DENSE_LIMIT:
            raise
        solver = "dense"
        model = LocallyLinearEmbedding(
            n_neighbors=k, n_components=d, eigen_solver=solver, random_state=seed, method="standard"
        )
        emb = model.fit_transform(z)
    # eigenvector signs are arbitrary: same convention as for PCA, per axis
    signs = np.sign(emb[np.argmax(np.abs(emb), axis=0), np.arange(d)])
    emb = emb * np.where(signs == 0, 1.0, signs)[None, :]
    return emb, float(model.reconstruction_error_), solver


def _local_dimensions(z: np.ndarray, k: int) -> np.ndarray:
    """Per point: components of its (k + 1)-point neighbourhood needed for 95 % of its variance."""
    _, idx = NearestNeighbors(n_neighbors=k + 1).fit(z).kneighbors(z)  # (n, k+1), self first
    patches = z[idx]  # (n, k+1, D)
    patches = patches - patches.mean(axis=1, keepdims=True)
    sv2 = np.linalg.svd(patches, compute_uv=False) ** 2  # (n, min(k+1, D)), descending
    total = sv2.sum(axis=1, keepdims=True)
    frac = np.cumsum(sv2, axis=1) / np.where(total > 0, total, 1.0)
    dims = np.sum(frac < LOCAL_VARIANCE_LEVEL - _LEVEL_SLACK, axis=1) + 1
    return np.where(total[:, 0] > 0, dims, 0).astype(np.int64)  # repeated points: dimension 0


def _dispersion(coords: np.ndarray, axes: Sequence[str], n_bins: int) -> Dispersion:
    q75, q25 = np.percentile(coords, [75, 25], axis=0)  # each (k,)
    return Dispersion(
        axes=tuple(axes),
        std=_frozen(coords.std(axis=0)),
        iqr=_frozen(q75 - q25),
        range=_frozen(np.ptp(coords, axis=0)),
        uniformity=_frozen(np.array([_uniformity(coords[:, j], n_bins) for j in range(coords.shape[1])])),
        n_bins=n_bins,
    )


def _uniformity(v: np.ndarray, n_bins: int) -> float:
    lo, hi = float(np.min(v)), float(np.max(v))
    if hi - lo <= 1e-12 * max(1.0, abs(lo), abs(hi)):
        return 0.0
    counts, _ = np.histogram(v, bins=n_bins, range=(lo, hi))
    p = counts[counts > 0] / v.size
    return float(-np.sum(p * np.log(p)) / math.log(n_bins))


# --------------------------------------------------------------------------------------------
# saving
# --------------------------------------------------------------------------------------------
# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a, copy=True)
    out.setflags(write=False)
    return out


def _floats(a: np.ndarray) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=np.float64).ravel()]
