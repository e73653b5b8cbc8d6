"""Figures of the manifold analysis, after the paper's Figs. 4-6, rendered off-screen (Agg).

The functions build :class:`matplotlib.figure.Figure` objects directly with an Agg canvas,
never through ``pyplot``: no global backend is switched, no window is opened, and nothing
leaks between calls. Each takes a :class:`~dmpmanifold.analysis.manifold.ManifoldAnalysis`
and an optional label (e.g. ``"ballistic"``) shown in the title.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

import mpl_toolkits.mplot3d  # noqa: F401  (registers the "3d" projection)

from ..errors import ValidationError
from ..persistence import atomic_write_bytes
from .manifold import ManifoldAnalysis

__all__ = [
    "FIGURE_FILES",
    "display_name",
    "plot_embeddings",
    "plot_explained_variance",
    "plot_loadings",
    "save_figures",
]

FIGURE_FILES: dict[str, str] = {
    "explained_variance": "fig4_explained_variance.png",
    "loadings": "fig5_loadings.png",
    "embeddings": "fig6_embeddings.png",
}

_GREEK = {"alpha": "α", "beta": "β", "gamma": "γ", "theta": "θ", "phi": "φ", "tau": "τ"}
_UNITS = {"m": "m", "mm": "mm", "deg": "deg", "rad": "rad", "s": "s", "mps": "m/s", "kg": "kg"}
_DPI = 120


def display_name(column: str) -> str:
    """``"beta_deg"`` -> ``"β [deg]"``, ``"R_m"`` -> ``"R [m]"``; other names unchanged
    (a ``$`` escaped, so that matplotlib shows it rather than reading math)."""
    base, _, unit = column.rpartition("_")
    if base and unit in _UNITS:
        return _literal(f"{_GREEK.get(base, base)} [{_UNITS[unit]}]")
    return _literal(_GREEK.get(column, column))


def _literal(text: str) -> str:
    # matplotlib renders text between two $ as math: a label "$\frac{$" failed the whole
    # figure (ParseSyntaxException) and "cost $5 to $6" lost its dollars to italics
    return text.replace("$", r"\$")


def _title(text: str, label: str | None) -> str:
    return f"{text} — {_literal(label)}" if label else text


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def plot_explained_variance(result: ManifoldAnalysis, label: str | None = None) -> Figure:
    """Fig. 4: explained variance per component (bars) and its cumulative sum (line).

    Dashed lines mark 95 % and 99 %; the legend says how many components reach each.
    """
    fig = _new_figure(6.4, 4.2)
    ax = fig.add_subplot()
    d = len(result.columns)
    x = np.arange(1, d + 1)
    pct = 100.0 * result.explained_variance_ratio
    cum = 100.0 * result.cumulative_variance_ratio
    ax.bar(x, pct, color="tab:blue", alpha=0.75, label="explained by the component")
    ax.plot(x, cum, "o-", color="tab:red", label="cumulative")
    for level, n_k, style in ((95, result.n_components_95, "--"), (99, result.n_components_99, ":")):
        ax.axhline(level, color="0.3", linestyle=style, linewidth=1.0, label=f"{level} %: {n_k} component(s)")
    for xi, c in zip(x, cum):
        ax.annotate(f"{c:.1f}", (xi, c), textcoords="offset points", xytext=(0, 6), ha="center", fontsize=8)
    ax.set_xticks(x, [f"PC{i}" for i in x])
    ax.set_xlabel("principal component")
    ax.set_ylabel("variance explained [%]")
    ax.set_ylim(0, 108)
    ax.legend(loc="center right", fontsize=8)
    ax.set_title(_title("Explained variance of the standardised parameters", label))
    return fig


def plot_loadings(result: ManifoldAnalysis, label: str | None = None) -> Figure:
    """Fig. 5: weight of each parameter in each component, and the coupling that groups them.

    Left: the loadings as an annotated heat map (rows: parameters with units; columns:
    components with their share of variance). Right: the coupling matrix the grouping is
    computed from, with the parameters ordered by group and the groups outlined.
    """
    names = [display_name(c) for c in result.columns]
    d = len(names)
    fig = _new_figure(11.0, 0.55 * d + 3.0)
    ax, ax2 = fig.subplots(1, 2, width_ratios=[1.25, 1.0])

    weights = result.loadings.T  # (params, components)
    im = ax.imshow(weights, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    comp_labels = [f"PC{k + 1}\n{100 * r:.1f} %" for k, r in enumerate(result.explained_variance_ratio)]
    ax.set_xticks(range(d), comp_labels, fontsize=8)
    ax.set_yticks(range(d), names)
    ax.set_xlabel("principal component (share of variance)")
    for i in range(d):
        for k in range(d):
            w = weights[i, k]
            ax.text(k, i, f"{w:+.2f}", ha="center", va="center", fontsize=8, color="white" if abs(w) > 0.6 else "black")
    ax.axvline(result.n_components_95 - 0.5, color="k", linewidth=1.5)
    ax.set_title(f"Weights (left of the line: the {result.n_components_95} components for 95 %)", fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8, label="weight")

    order = [result.columns.index(c) for g in result.groups for c in g]
    coup = result.coupling[np.ix_(order, order)]
    im2 = ax2.imshow(coup, cmap="Greys", vmin=0, vmax=1)
    ax2.set_xticks(range(d), [names[i] for i in order], rotation=45, ha="right")
    ax2.set_yticks(range(d), [names[i] for i in order])
    for i in range(d):
        for j in range(d):
            ax2.text(j, i, f"{coup[i, j]:.2f}", ha="center", va="center", fontsize=8, color="white" if coup[i, j] > 0.6 else "black")
    start = 0
    for g in result.groups:
        size = len(g)
        ax2.add_patch(Rectangle((start - 0.5, start - 0.5), size, size, fill=False, edgecolor="tab:red", linewidth=2.0))
        start += size
    ax2.set_title("Coupling |cos| of the weighted loadings; boxes = groups", fontsize=9)
    fig.colorbar(im2, ax=ax2, shrink=0.8, label="coupling")
    fig.suptitle(_title("Weights of the parameters in the principal components", label))
    return fig


def _default_color(result: ManifoldAnalysis) -> str:
    # colour by the first map output (a meta parameter): the manifold is its graph
    outputs = list(getattr(result, "outputs", ()) or ())
    return outputs[0] if outputs else result.columns[0]


def plot_embeddings(result: ManifoldAnalysis, label: str | None = None, color_by: str | None = None) -> Figure:
    """Fig. 6: the top-3 PCA scores and the top-3 LLE coordinates as 3-D scatter plots.

    Points are coloured by ``color_by`` (a column of the analysis; default ``R_m`` if present,
    else the first column). With fewer than three coordinates the panels are 2-D. When the
    analysis' LLE dimension is below three, the LLE panel shows a 3-component embedding
    computed for display only, and its title says so. LLE coordinates are shown scaled to unit
    variance (LLE itself returns unit-norm eigenvectors).
    """
    color_col = color_by or _default_color(result)
    if color_col not in result.columns:
        raise ValidationError(f"color_by {color_col!r} is not one of the analysed columns {list(result.columns)}")
    colors = result.values[:, result.columns.index(color_col)]
    fig = _new_figure(11.0, 5.2)
    pca = result.pca_scores[:, : min(3, result.pca_scores.shape[1])]
    lle = result.lle_plot_embedding
    # LLE's coordinates are unit-norm eigenvectors (about 1/sqrt(n) each): scale them to
    # unit variance so the tick labels stay short; the shape is unchanged
    lle = lle / np.where(lle.std(axis=0) > 0, lle.std(axis=0), 1.0)
    if result.lle_plot_is_extra:
        lle_title = (
            f"LLE, {lle.shape[1]} components for display only (analysis uses {result.lle_n_components}; "
            f"k = {result.lle_neighbors})"
        )
    else:
        lle_title = f"LLE, top {lle.shape[1]} of {result.lle_n_components} components (k = {result.lle_neighbors})"
    panels = [
        (pca, "PC", f"PCA, top {pca.shape[1]} components", result.pca_dispersion),
        (lle, "LLE", lle_title, result.lle_dispersion),
    ]
    scatter = None
    for i, (coords, prefix, title, disp) in enumerate(panels):
        three_d = coords.shape[1] >= 3
        ax = fig.add_subplot(1, 2, i + 1, projection="3d" if three_d else None)
        if three_d:
            scatter = ax.scatter(coords[:, 0], coords[:, 1], coords[:, 2], c=colors, s=6, cmap="viridis", depthshade=False)
            ax.set_zlabel(f"{prefix}3")
            ax.set_box_aspect(None, zoom=0.82)  # leaves room for the z label inside the panel
        elif coords.shape[1] == 2:
            scatter = ax.scatter(coords[:, 0], coords[:, 1], c=colors, s=6, cmap="viridis")
        else:  # one coordinate: spread against the colouring parameter
            scatter = ax.scatter(coords[:, 0], colors, c=colors, s=6, cmap="viridis")
        ax.set_xlabel(f"{prefix}1")
        ax.set_ylabel(f"{prefix}2" if coords.shape[1] >= 2 else display_name(color_col))
        if not result.lle_plot_is_extra or prefix == "PC":
            uni = "  ".join(f"{u:.2f}" for u in disp.uniformity[: coords.shape[1]])
            title += f"\nuniformity per axis (95 % axes): {uni}" if prefix == "PC" else f"\nuniformity per axis: {uni}"
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
        for axis in (ax.xaxis, ax.yaxis, *((ax.zaxis,) if three_d else ())):
            axis.set_major_locator(MaxNLocator(5))
    if scatter is not None:
        fig.colorbar(scatter, ax=fig.axes, shrink=0.7, label=display_name(color_col))
    fig.suptitle(_title("Top components of PCA and LLE", label))
    return fig


def _png_bytes(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    return buf.getvalue()


def save_figures(
    result: ManifoldAnalysis,
    out_dir: str | os.PathLike,
    label: str | None = None,
    color_by: str | None = None,
) -> dict[str, Path]:
    """Render the three figures to PNG files in ``out_dir`` (atomically); returns their paths."""
    out = Path(out_dir)
    figs = {
        "explained_variance": plot_explained_variance(result, label),
        "loadings": plot_loadings(result, label),
        "embeddings": plot_embeddings(result, label, color_by=color_by),
    }
    paths: dict[str, Path] = {}
    for key, fig in figs.items():
        paths[key] = atomic_write_bytes(out / FIGURE_FILES[key], _png_bytes(fig))
    return paths
