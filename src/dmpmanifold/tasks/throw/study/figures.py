"""Figures of the study: Fig. 7 (number of kernels), Fig. 8 (data-set size), Table I, the throw."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
# Figures are built on their own Agg canvas, never through pyplot: the study draws without a
# display, and importing this module must not change the backend of a user's session.
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from ....study.task_report import save_study_figure

METHOD_STYLE = {
    "kernel": dict(color="tab:blue", marker="o", lw=2.2, label="kernel estimation (KR)"),
    "dnn": dict(color="tab:orange", marker="s", lw=2.2, label="network (NN)"),
    "gp": dict(color="tab:green", marker="^", lw=1.2, ls="--", label="Gaussian process"),
    "kernel_ridge": dict(color="tab:purple", marker="v", lw=1.2, ls="--", label="kernel ridge"),
    "knn": dict(color="tab:brown", marker="x", lw=1.2, ls="--", label="k nearest neighbours"),
    "linear": dict(color="tab:gray", marker="d", lw=1.2, ls=":", label="linear extrapolation"),
}


def _subplots(nrows: int, ncols: int, figsize: tuple[float, float], squeeze: bool = True):
    """``pyplot.subplots`` without pyplot: a Figure on its own Agg canvas, and its axes."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, squeeze=squeeze)


def plot_kernels(kernels: dict[str, Any], path: Path) -> Path:
    """Fig. 7 analogue: errors of R, r (scaled, %) and beta, alpha (deg) vs the number of kernels."""
    flights = list(kernels)
    fig, axes = _subplots(len(flights), 2, (10, 3.6 * len(flights)), squeeze=False)
    for row, flight in enumerate(flights):
        ks = sorted(int(k) for k in kernels[flight])
        n = [k**3 for k in ks]
        s = [kernels[flight][str(k)]["summary"] for k in ks]
        ax = axes[row, 0]
        ax.plot(n, [100 * x["R_msae"] for x in s], "o-", label="R (endpoint)")
        ax.plot(n, [100 * x["r_msae"] for x in s], "s-", label="r (landing, re-thrown)")
        ax.set(xscale="log", yscale="log", xlabel="number of kernels (k³)", ylabel="MSAE [%]", title=f"{flight}: radii")
        ax = axes[row, 1]
        ax.plot(n, [x["beta_mae_deg"] for x in s], "o-", label="beta (endpoint)")
        ax.plot(n, [x["alpha_mae_deg"] for x in s], "s-", label="alpha (landing, re-thrown)")
        ax.set(xscale="log", yscale="log", xlabel="number of kernels (k³)", ylabel="MAE [deg]", title=f"{flight}: angles")
        for ax in axes[row]:
            ax.set_xticks(n, [str(v) for v in n])
            # the counts are labelled above; log minor labels (2x10^1, ...) overprinted them
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
    return save_study_figure(fig, path)


def plot_sizes(sizes: dict[str, Any], path: Path) -> Path:
    """Fig. 8 analogue: task errors (r %, alpha deg) and meta errors (R %, beta deg) vs data-set size."""
    flights = list(sizes)
    fig, axes = _subplots(len(flights), 4, (17, 3.7 * len(flights)), squeeze=False)
    # the titles say which error a panel shows: all four read only "ballistic"
    panels = [("r_msae", 100, "landing r: MSAE [%]", "task (landing, re-thrown)"),
              ("alpha_mae_deg", 1, "landing alpha: MAE [deg]", "task (landing, re-thrown)"),
              ("R_msae", 100, "endpoint R: MSAE [%]", "meta (endpoint)"),
              ("beta_mae_deg", 1, "endpoint beta: MAE [deg]", "meta (endpoint)")]
    for row, flight in enumerate(flights):
        for col, (key, scale, label, what) in enumerate(panels):
            ax = axes[row, col]
            for method, by_q in sizes[flight].items():
                qs = sorted(int(q) for q in by_q)
                ax.plot([q**3 for q in qs], [scale * by_q[str(q)]["summary"][key] for q in qs], **METHOD_STYLE.get(method, {"label": method}))
            ax.set(xscale="log", yscale="log", xlabel="training tuples", ylabel=label, title=f"{flight}: {what}")
            # the sizes trained as the x labels, as Fig. 7 labels its counts: decade ticks
            # (10^1, 10^2) named none of the 8, 27, 125 tuples a quick run trains on
            n = sorted({int(q) ** 3 for by_q in sizes[flight].values() for q in by_q})
            ax.set_xticks(n, [str(v) for v in n])
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.grid(True, which="both", alpha=0.3)
        axes[row, 0].legend(fontsize=7)
    return save_study_figure(fig, path)


def plot_table1(table1: dict[str, Any], path: Path) -> Path:
    """Table I as bars: MSAE_r and MAE_alpha per training source, with SDs."""
    sources = list(table1)
    # the bars are named as Table I's rows, with the size trained on; the axis had no label
    names = [f"{s} ({table1[s]['n_train']})" for s in sources]
    n_test = table1[sources[0]]["n_test"]
    fig, axes = _subplots(1, 2, (9, 3.6))
    for ax, key, scale, label, what in ((axes[0], "r_msae", 100, "MSAE r [%]", "landing radius r"),
                                        (axes[1], "alpha_mae_deg", 1, "MAE alpha [deg]", "landing angle alpha")):
        vals = [scale * table1[s]["summary"][key] for s in sources]
        sds = [scale * table1[s]["summary"][key + "_sd"] for s in sources]
        ax.bar(names, vals, yerr=sds, color=["tab:red", "tab:blue", "tab:green"][: len(sources)], capsize=4)
        ax.set(xlabel="training set (tuples trained on)", ylabel=label, title=what)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle(f"Table I: errors on the robot's {n_test} test targets (mean, whiskers one SD)")
    return save_study_figure(fig, path)


def plot_typical_throw(data: dict[str, Any], path: Path) -> Path:
    """The typical throw: path in the vertical plane, speed profile and the release at peak speed.

    Parameters
    ----------
    data : dict
        :func:`dmpmanifold.tasks.throw.study.steps.typical_throw_data` (the run computes it; this only draws).
    path : Path
        PNG to write.
    """
    pos, t = np.asarray(data["position_m"]), np.asarray(data["t_s"])
    p_rel, v_rel = np.asarray(data["release_position_m"]), np.asarray(data["release_velocity_mps"])
    flight = np.asarray(data["flight_m"])
    start, end, meta = np.asarray(data["start_m"]), np.asarray(data["endpoint_m"]), data["endpoint_meta"]
    fig, axes = _subplots(1, 2, (10, 3.8))
    ax = axes[0]
    ax.plot(pos[:, 0], pos[:, 2], lw=2, label="ball holder path")
    ax.plot(flight[:, 0], flight[:, 2], "--", color="tab:red", label="ball flight (ballistic)")
    ax.plot(start[0], start[2], "ko", label="start")
    ax.plot(end[0], end[2], "ks", label=f"endpoint (R {meta['R_m']:.1f} m, h {meta['h_m']:.1f} m)")
    ax.plot(p_rel[0], p_rel[2], "r*", ms=12, label="release (peak speed)")
    ax.axvline(0.0, color="gray", lw=6, alpha=0.4)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.text(0.02, 0.02, "robot base axis", rotation=90, fontsize=8, color="gray", va="bottom")
    ax.set(xlabel="x (forward) [m]", ylabel="z (height) [m]", title="typical throw, side view", xlim=(-0.05, 1.7), ylim=(-0.02, 1.2))
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    ax = axes[1]
    ax.plot(t, np.asarray(data["speed_mps"]), lw=2)
    ax.axvline(data["release_time_s"], color="r", ls="--",
               label=f"release t = {data['release_time_s']:.3f} s, {np.linalg.norm(v_rel):.2f} m/s")
    ax.set(xlabel="time [s]", ylabel="end-effector speed [m/s]", title=f"speed profile (tau = {t[-1] - t[0]:g} s)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save_study_figure(fig, path)
