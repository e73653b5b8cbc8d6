"""The report of a task study (:mod:`.task_study`): figures, ``results.json``, ``report.md``, ``index.html``.

Blocks are rendered by :func:`~dmpmanifold.study.render.render_markdown`
and :func:`~dmpmanifold.study.render.render_html`, so both formats say the same. Nothing is
computed here: every number comes from the results record.
"""

from __future__ import annotations

import datetime as _dt
import io
import json
import math
from pathlib import Path
from typing import Any

# Figures on their own Agg canvas, never through pyplot: no display, and no change to a
# user's backend on import.
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, NullFormatter

from ..persistence import atomic_write_bytes, atomic_write_text
from .report_folder import remove_stale_outputs
from .render import Block, render_html, render_markdown, results_json

__all__ = ["build_task_blocks", "cache_text", "count_text", "steps_time_text", "write_task_report", "plot_task_kernels", "plot_task_sizes",
           "plain_log_ticks", "save_study_figure"]

_STYLE = {"kernel": dict(color="tab:blue", marker="o", lw=2.2, label="kernel estimation (KR)"),
          "dnn": dict(color="tab:orange", marker="s", lw=2.2, label="network (NN)")}


def _is_relative(results: dict[str, Any], space: str, name: str) -> bool:
    names = [r[0] for r in results["task"][space]]
    kinds = results["task"][f"{space}_kinds"]
    return kinds[names.index(name)] in ("length", "time", "speed")


def _value(results: dict[str, Any], space: str, name: str, err: dict[str, Any]) -> float:
    """The headline error of a parameter: mean relative error (lengths, times, speeds) or MAE."""
    return err["mean_relative_error"] if _is_relative(results, space, name) else err["mae"]


def _fmt(results: dict[str, Any], space: str, name: str, err: dict[str, Any]) -> str:
    v = _value(results, space, name, err)
    if v is None:
        return "–"
    if _is_relative(results, space, name):
        return f"{100 * v:.3g} %"
    unit = name.rsplit("_", 1)[-1]
    return f"{v:.3g} {'°' if unit == 'deg' else unit}"


def _label(results: dict[str, Any], space: str, name: str) -> str:
    return f"{name}: {'mean relative error [%]' if _is_relative(results, space, name) else 'MAE [' + name.rsplit('_', 1)[-1] + ']'}"


def _names(results: dict[str, Any], space: str) -> list[str]:
    return [r[0] for r in results["task"][space]]


def _figure(n_panels: int) -> tuple[Figure, list[Any]]:
    fig = Figure(figsize=(4.4 * n_panels, 3.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, n_panels, squeeze=False)[0]
    return fig, list(axes)


def plain_log_ticks(ax: Any) -> None:
    """Label a log y axis 0.2, 1, 5 rather than 2x10^-1, which reads at a glance.

    Shared by the throw study's figures and the task studies'.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        An axes with a log y scale, its data already plotted (the view decides the labels).
    """
    fmt = FuncFormatter(lambda v, _: f"{v:g}")
    ax.yaxis.set_major_formatter(fmt)
    lo, hi = sorted(ax.get_ylim())
    powers_in_view = math.floor(math.log10(hi)) - math.ceil(math.log10(lo)) + 1
    if powers_in_view >= 2:
        ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
        return
    # fewer than two powers of ten in view: with blank minor ticks such an axis shows one
    # number or none (Fig. 7's attenuated panels had none), so label the minor ticks too,
    # 2, 3, 5 of each decade unless the view is narrower than 0.4 decades (as matplotlib's own)
    keep = set(range(1, 10)) if math.log10(hi / lo) < 0.4 else {2, 3, 5}

    def minor(v: float, _pos: Any) -> str:
        mantissa = round(v / 10 ** math.floor(math.log10(v) + 1e-9))
        return f"{v:g}" if lo <= v <= hi and mantissa in keep else ""

    ax.yaxis.set_minor_formatter(FuncFormatter(minor))


def save_study_figure(fig: Figure, path: Path) -> Path:
    """Write a study figure to ``path`` as PNG: log y axes in plain numbers (:func:`plain_log_ticks`),
    laid out tight, rendered in memory and written atomically. The one writer of the throw
    study's figures and the task studies'.

    Savefig into the report folder left a truncated PNG on Ctrl-C, and a full disk's error
    named no file; log axes read 6x10^0 and 4x10^-1.
    """
    for ax in fig.axes:
        if ax.get_yscale() == "log":
            plain_log_ticks(ax)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return atomic_write_bytes(path, buf.getvalue())


def plot_task_kernels(results: dict[str, Any], path: Path) -> Path:
    """Fig. 7 analogue: meta and task errors vs the number of kernels, one panel per parameter."""
    ks = sorted(int(k) for k in results["kernels"])
    panels = [("meta", n) for n in _names(results, "meta")] + [("task", n) for n in _names(results, "task")]
    fig, axes = _figure(len(panels))
    for ax, (space, name) in zip(axes, panels):
        recs = [results["kernels"][str(k)][f"{space}_errors"][name] for k in ks]
        scale = 100 if _is_relative(results, space, name) else 1
        n_kern = [results["kernels"][str(k)]["kernels"] for k in ks]
        ax.plot(n_kern, [scale * _value(results, space, name, r) for r in recs], "o-")
        ax.set(xscale="log", yscale="log", xlabel="number of kernels", ylabel=_label(results, space, name),
               title=f"{'meta' if space == 'meta' else 'task (re-simulated)'}: {name}")
        ax.set_xticks(n_kern, [str(v) for v in n_kern])
        # the counts are labelled above; log minor labels (6x10^0, ...) printed between them
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
    return save_study_figure(fig, path)


def plot_task_sizes(results: dict[str, Any], path: Path) -> Path:
    """Fig. 8 analogue: task and meta errors vs training-set size, kernel map and network."""
    panels = [("task", n) for n in _names(results, "task")] + [("meta", n) for n in _names(results, "meta")]
    fig, axes = _figure(len(panels))
    for ax, (space, name) in zip(axes, panels):
        scale = 100 if _is_relative(results, space, name) else 1
        for method, by_q in results["sizes"].items():
            qs = sorted(by_q, key=int)
            ax.plot([by_q[q]["n_train"] for q in qs], [scale * _value(results, space, name, by_q[q][f"{space}_errors"][name]) for q in qs],
                    **_STYLE.get(method, {"label": method}))
        ax.set(xscale="log", yscale="log", xlabel="training rows", ylabel=_label(results, space, name),
               title=f"{'task (re-simulated)' if space == 'task' else 'meta'}: {name}")
        # the sizes the run trained on as the x labels: log minor labels (3x10^1 and 4x10^1)
        # overprinted each other
        n_rows = sorted({rec["n_train"] for by_q in results["sizes"].values() for rec in by_q.values()})
        ax.set_xticks(n_rows, [str(v) for v in n_rows])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    return save_study_figure(fig, path)


def _plateau_text(findings: dict[str, Any]) -> str:
    """The kernel plateau's sentence, or why it was not looked for (a study of one kernel count)."""
    if "kernel_plateau" not in findings:
        return f"Plateau: not checked, {findings.get('not_checked', {}).get('kernel_plateau', 'not in the results')}."
    pl = findings["kernel_plateau"]

    def one(n: str, v: dict[str, Any]) -> str:
        if v.get("reached", True):
            return f"{n}: {v['kernels']} kernels (k = {v['k_per_axis']})"
        # the rule's pick is the last count: the error still fell there, no plateau was seen
        return (f"{n}: not reached, the error still fell by more than 10 % to the most kernels tested, "
                f"{v['kernels']} (k = {v['k_per_axis']})")

    return "Plateau (" + pl["criterion"] + "): " + "; ".join(one(n, v) for n, v in pl["ours"].items()) + "."


def count_text(n: int, singular: str, plural: str | None = None) -> str:
    """``"1 depth"``, ``"4 depths"``: a count with its noun in the number the count needs.

    Parameters
    ----------
    n : int
        The count.
    singular : str
        The noun for one (``"depth"``, ``"learning rate"``).
    plural : str, optional
        The noun for any other count; default ``singular + "s"``.
    """
    return f"{n} {singular if n == 1 else (plural or singular + 's')}"


def network_grid_text(cfg: Any) -> str:
    """``"1 depth × 2 widths × 1 learning rate"``: the network grid a study searches.

    The quick runs search one depth and one learning rate, which read "1 depths" and
    "1 learning rates".
    """
    return (f"{count_text(len(cfg.dnn_hidden_layers), 'depth')} × {count_text(len(cfg.dnn_neurons), 'width')} × "
            f"{count_text(len(cfg.dnn_learning_rates), 'learning rate')}")


def cache_text(results: dict[str, Any]) -> str:
    """``cache: N units reused, M computed``, the study's cache use in this run."""
    return f"cache: {count_text(results['cache']['hits'], 'unit')} reused, {results['cache']['misses']} computed"


def steps_time_text(results: dict[str, Any], spec: str) -> str:
    """What ``timings_s.total`` is, for the report's first paragraph (``spec`` formats the seconds).

    It is the sum of this invocation's steps (units reused from the cache take next to no
    time), not the command's wall time: start-up, imports and writing the report are outside it.
    """
    return (f"the study's steps took {results['timings_s']['total']:{spec}} s in this run (start-up and writing "
            f"the report not counted; {cache_text(results)})")


def build_task_blocks(results: dict[str, Any], cfg: Any) -> list[Block]:
    """The report as blocks (headings, paragraphs, tables, figures)."""
    from .. import __version__

    name = results["task"]["name"]
    meta, task = _names(results, "meta"), _names(results, "task")
    b: list[Block] = []
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    b.append(("h1", f"dmpmanifold: the paper's method on the {name} task"))
    b.append(("p", f"The study of Cohen, Bar-Shira & Berman, Robotica 39 (2021) 1299–1315 (Sections 4–5), run on the "
                   f"task {name!r} with dmpmanifold {__version__}. Run {now}"
                   f"{' (quick mode: reduced grids, not the full study)' if cfg.quick else ''}; seed {cfg.seed}; "
                   f"{steps_time_text(results, '.1f')}."))
    rows = [["meta", n, f"{lo:g} – {hi:g}", k] for (n, lo, hi), k in zip(results["task"]["meta"], results["task"]["meta_kinds"])]
    rows += [["task", n, f"{lo:g} – {hi:g}", k] for (n, lo, hi), k in zip(results["task"]["task"], results["task"]["task_kinds"])]
    b.append(("table", (["space", "parameter", "bounds", "kind"], rows)))
    b.append(("p", "Errors per the parameter's kind (paper Eq. 7–8): mean relative error for lengths, times and speeds, "
                   "mean absolute error for angles and unitless values. Meta errors are those of the predicted meta "
                   "parameters; task errors those of the outcome the predicted meta parameters reach through the "
                   "task's forward model (clipped to the meta box first), against the test target."))

    f = results["findings"]
    b.append(("h2", "The paper's findings, checked"))
    rows = []
    for key, label in (("kernel_better_on_small_data", "Kernel map better than the network on small data sets"),
                       ("similar_on_large_data", "Similar errors on large data sets")):
        if key not in f:  # a study of one data-set size
            rows.append([label, "yes", "not checked", f.get("not_checked", {}).get(key, "")])
            continue
        rec = f[key]
        how = (f"task errors averaged over {', '.join(map(str, rec['sizes']))} rows" if "sizes" in rec
               else f"{rec['size']} rows, {rec['criterion']}")
        rows.append([label, "yes", ("yes" if rec["ours"] else "no") + " (" + ", ".join(
            f"{n} {'yes' if v else 'no'}" for n, v in rec["holds"].items()) + ")", how])
    b.append(("table", (["finding", "paper", "ours", "how decided"], rows)))

    comp = results["complexity"]
    b.append(("h2", "1. Data complexity: PCA and LLE (paper Section 5.1, Figs. 4–6)"))
    pca = comp["pca"]
    b.append(("p", f"{comp['n_samples']} uniform samples of the meta box through the forward model; columns "
                   f"{', '.join(comp['columns'])} standardised."))
    b.append(("table", (["components > 95 %", "components > 99 %", "cumulative variance [%]", "suggested regressions"],
                        [[str(pca["n_components_95"]), str(pca["n_components_99"]),
                          " ".join(f"{100 * c:.1f}" for c in pca["cumulative_variance_ratio"]),
                          "; ".join(f"{k} ← {', '.join(v)}" for k, v in comp.get("grouping", {}).get("equations", {}).items()) or "–"]])))
    for key, caption in (("explained_variance", "cumulative explained variance (Fig. 4)"),
                         ("loadings", "weight of each parameter in each component (Fig. 5)"),
                         ("embeddings", "top PCA and LLE components (Fig. 6)")):
        if key in comp["files"]:
            b.append(("figure", (comp["files"][key], f"{name}: {caption}")))

    b.append(("h2", "2. Number of kernels (paper Section 5.2, Fig. 7)"))
    first = next(iter(results["kernels"].values()))
    b.append(("p", f"Kernel map trained on the {first['n_train']}-row factorial set (q = {cfg.kernels_train_q} per meta axis), "
                   f"tested on the {cfg.test_n}-row uniform test set."))
    rows = []
    for k in sorted(results["kernels"], key=int):
        rec = results["kernels"][k]
        rows.append([k, str(rec["kernels"])] + [_fmt(results, "meta", n, rec["meta_errors"][n]) for n in meta]
                    + [_fmt(results, "task", n, rec["task_errors"][n]) for n in task])
    b.append(("table", (["k per axis", "kernels"] + [f"meta {n}" for n in meta] + [f"task {n}" for n in task], rows)))
    b.append(("p", _plateau_text(f)))
    b.append(("figure", ("fig7_kernels.png", "Errors vs the number of kernels.")))

    b.append(("h2", "3. Data-set size: kernel map vs network (paper Section 5.3, Fig. 8)"))
    b.append(("p", f"Kernel map ({count_text(cfg.sizes_n_kernels, 'kernel')} per axis) on factorial sets, the network "
                   f"(grid of {network_grid_text(cfg)}, at most {count_text(cfg.dnn_max_epochs, 'epoch')}) on uniform "
                   "sets of the same size; the same test set."))
    rows = []
    for method, by_q in results["sizes"].items():
        for q in sorted(by_q, key=int):
            rec = by_q[q]
            rows.append([method, str(rec["n_train"]), rec["design"]] + [_fmt(results, "task", n, rec["task_errors"][n]) for n in task]
                        + [_fmt(results, "meta", n, rec["meta_errors"][n]) for n in meta]
                        # out of the test points: a bare "10" did not say of how many
                        + [f"{rec['n_clipped_to_meta_box']}/{len(next(iter(rec['task_point_errors'].values())))}"])
    b.append(("table", (["method", "rows", "design"] + [f"task {n}" for n in task] + [f"meta {n}" for n in meta]
                        + ["test points with the prediction clipped to the box"], rows)))
    b.append(("figure", ("fig8_sizes.png", "Errors vs training-set size: kernel map and network.")))
    rows = [[str(rec["n_train"]), json.dumps(rec.get("best_params", {}))] for q, rec in sorted(results["sizes"]["dnn"].items(), key=lambda kv: int(kv[0]))]
    b.append(("table", (["rows", "network chosen by the grid search"], rows)))

    b.append(("h2", "4. Statistics (paper Section 4.6)"))
    b.append(("p", "Dependent variable: the task error of each test point (the measure its kind gets). Primary: a two-way "
                   "repeated-measures ANOVA with method and data-set size both within subjects and the test points as "
                   "subjects, because every test point is scored by both methods at every size (a paired design). "
                   "Beside it, the paper's layout: a mixed ANOVA with method between subjects (each method's points "
                   "counted as different subjects) and size within, which ignores the pairing. The number-of-kernels "
                   "step: a one-way repeated-measures ANOVA over the kernel count (Greenhouse–Geisser corrected). "
                   "The other F tests and p values are uncorrected for sphericity; where a Mauchly's test (the "
                   "repeated-measures ANOVA's, and the mixed ANOVA's of the size on the covariance pooled within "
                   "the methods) rejects sphericity, the line says so and gives the Greenhouse–Geisser epsilon and "
                   "corrected p after the uncorrected test; in the mixed ANOVA the size's epsilon corrects size "
                   "and size × method alike."))
    st = results["statistics"]
    for n in task:
        rec = st.get(f"sizes_{n}", {})
        b.append(("h3", f"Task error of {n} ({rec.get('measure', '')}) vs method and size"))
        if "skipped" in rec:
            b.append(("p", f"Skipped: {rec['skipped']}."))
            continue
        b.append(("p", "Repeated measures, method × size within:"))
        b.append(("list", rec["rm_method_size"]["text"]))
        b.append(("p", "Mixed, method between, size within (the paper's layout):"))
        b.append(("list", rec["mixed_method_between"]["text"]))
    for n in task:
        rec = st.get(f"kernels_{n}", {})
        b.append(("h3", f"Task error of {n} vs the number of kernels"))
        b.append(("p", f"Skipped: {rec['skipped']}.") if "skipped" in rec else ("list", rec["text"]))

    b.append(("h2", "Files"))
    sets = results.get("data_sets", [])
    b.append(("p", f"results.json holds every number above (per-point errors included); data/ holds the {len(sets)} data "
                   "sets this run used (CSV, units in the column names): " + ", ".join(sets) + "."))
    return b


def write_task_report(results: dict[str, Any], cfg: Any, out: Path) -> dict[str, Path]:
    """Figures, ``results.json``, ``report.md`` and ``index.html`` of a task study into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    plot_task_kernels(results, out / "fig7_kernels.png")
    plot_task_sizes(results, out / "fig8_sizes.png")
    blocks = build_task_blocks(results, cfg)
    html = render_html(blocks, out).replace("<title>dmpmanifold study report</title>",
                                           f"<title>dmpmanifold study report: {results['task']['name']}</title>")
    paths = {
        "results": atomic_write_text(out / "results.json", results_json(results)),
        "markdown": atomic_write_text(out / "report.md", render_markdown(blocks)),
        "html": atomic_write_text(out / "index.html", html),
    }
    # a reused report folder: a throw study's (or another task's) figures and analyses left there
    remove_stale_outputs(out, ("fig7_kernels.png", "fig8_sizes.png"), (results["task"]["name"],))
    return paths
