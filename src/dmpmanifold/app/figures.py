"""Plotly figures of the planner's records (:mod:`.planning`); no web framework here either.

The floor's top view is drawn as the robot sees it: forward (world x) up the page, the robot's
left (world +y) to the left, so horizontal = world y (axis reversed) and vertical = world x.
Its first trace is the clickable grid (:class:`~.planning.SupportGrid`): every point carries
``customdata = (r_m, alpha_deg)``, which is what a click hands back to the page.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from .planning import FLOOR_VIEW_M, PlanRecord, Refusal, SupportGrid

__all__ = ["floor_figure", "throw_3d_figure", "speed_figure", "joints_figure", "motion_figure", "GRID_TRACE",
           "scene_box", "MIN_AXIS_FRACTION"]

#: index of the clickable grid among the floor figure's traces
GRID_TRACE = 0
_SUPPORTED = "rgba(30, 100, 220, 0.40)"
_UNSUPPORTED = "rgba(120, 120, 120, 0.06)"
_MAT_FILL = "rgba(70, 150, 45, 0.20)"  # the mat's green plastic (tasks/throw/mat.py MAT_BGR)
_MARK = "rgba(40, 40, 40, 0.55)"
#: the shortest axis of a 3-D view, as a fraction of the longest (see :func:`scene_box`)
MIN_AXIS_FRACTION = 0.3
#: room around the drawn points in a 3-D view, as a fraction of each axis's range
_SCENE_PAD = 0.05
#: diagonal of a 3-D view's box in Plotly's scene units: a little less than the unit cube's
#: sqrt(3) (a throw's box, 2.5 x 2.6 x 1.2 m, drawn that large cut its z title off at the frame's edge)
_SCENE_DIAGONAL = 1.5
#: name of the invisible trace at a 3-D view's corners (see :func:`_set_scene`)
_BOX_TRACE = "scene box"


def floor_figure(grid: SupportGrid, marks: dict[str, Any], record: PlanRecord | Refusal | None = None,
                 height_px: int = 560) -> go.Figure:
    """Top view of the floor: the mat with its distance arcs and angle rays, the supported
    region shaded, the robot base, and the target / predicted landing / nearest supported target."""
    fig = go.Figure()
    # one number per point and a two-colour scale: the page sends ~14,000 points per rerun
    fig.add_trace(go.Scattergl(
        x=grid.y_m.astype(np.float32), y=grid.x_m.astype(np.float32), mode="markers", name="supported targets",
        marker={"size": 6, "color": grid.supported.astype(np.float32), "cmin": 0.0, "cmax": 1.0,
                "colorscale": [[0.0, _UNSUPPORTED], [1.0, _SUPPORTED]], "symbol": "square"},
        # a clicked point stays as it is drawn (no dimming of the others)
        selected={"marker": {"opacity": 1.0}}, unselected={"marker": {"opacity": 1.0}},
        customdata=np.column_stack([grid.r_m, grid.alpha_deg]).astype(np.float32),
        hovertemplate="r %{customdata[0]:.3f} m, alpha %{customdata[1]:.1f} deg<extra></extra>",
        showlegend=False))
    o = marks["outline"]
    fig.add_trace(go.Scatter(x=o[:, 1], y=o[:, 0], mode="lines", fill="toself", fillcolor=_MAT_FILL,
                             line={"color": _MARK, "width": 1}, hoverinfo="skip", name="mat", showlegend=False))
    notes: list[dict[str, Any]] = []  # the marks' labels, set in one go (one annotation at a time is slow)
    for radius, pts in marks["arcs"]:
        fig.add_trace(go.Scatter(x=pts[:, 1], y=pts[:, 0], mode="lines", line={"color": _MARK, "width": 1},
                                 hoverinfo="skip", showlegend=False))
        k = np.flatnonzero(np.isfinite(pts[:, 0]))
        mid = pts[k[len(k) // 2]]
        notes.append({"x": mid[1], "y": mid[0], "text": f"{radius:g} m", "showarrow": False, "font": {"size": 9},
                      "yshift": 7})
    for angle, seg in marks["rays"]:
        fig.add_trace(go.Scatter(x=seg[:, 1], y=seg[:, 0], mode="lines", line={"color": _MARK, "width": 1},
                                 hoverinfo="skip", showlegend=False))
        notes.append({"x": seg[1, 1], "y": seg[1, 0], "text": f"{angle:+.0f}°", "showarrow": False,
                      "font": {"size": 9}, "yshift": 8})
    # markers as WebGL traces: Plotly draws its WebGL layer above the SVG one, so an SVG marker
    # would hide under the (WebGL) grid
    fig.add_trace(go.Scattergl(x=[0.0], y=[0.0], mode="markers", marker={"size": 16, "color": "#444", "symbol": "circle"},
                             name="robot base", hoverinfo="name"))
    if record is not None:
        tx, ty = _xy(record.target)
        fig.add_trace(go.Scattergl(x=[ty], y=[tx], mode="markers", name="target",
                                 marker={"size": 14, "color": "#d62728", "symbol": "x"}))
        if isinstance(record, PlanRecord) and record.predicted is not None and "r_m" in record.predicted:
            px, py = _xy(record.predicted)
            fig.add_trace(go.Scattergl(x=[py], y=[px], mode="markers", name="predicted landing",
                                     marker={"size": 11, "color": "rgba(0,0,0,0)", "line": {"color": "#111", "width": 2}}))
        if isinstance(record, Refusal) and {"r_m", "alpha_deg"} <= set(record.nearest):
            nx, ny = _xy(record.nearest)
            fig.add_trace(go.Scattergl(x=[ny], y=[nx], mode="markers", name="adapter's nearest",
                                       marker={"size": 12, "color": "rgba(0,0,0,0)", "symbol": "diamond",
                                               "line": {"color": "#2ca02c", "width": 2}}))
        if isinstance(record, Refusal) and record.suggestion and {"r_m", "alpha_deg"} <= set(record.suggestion):
            sx, sy = _xy(record.suggestion)
            fig.add_trace(go.Scattergl(x=[sy], y=[sx], mode="markers", name="suggested (plans)",
                                       marker={"size": 13, "color": "#2ca02c", "symbol": "diamond"}))
    # only the grid answers clicks: a click near a marker still picks the grid point under it
    for trace in fig.data[1:]:
        trace.hoverinfo = "skip"
    (x0, x1), (y0, y1) = FLOOR_VIEW_M["x"], FLOOR_VIEW_M["y"]
    fig.update_layout(
        annotations=notes, height=height_px, margin={"l": 50, "r": 10, "t": 30, "b": 40}, clickmode="event+select",
        dragmode="pan", legend={"orientation": "h", "y": 1.06, "x": 0}, plot_bgcolor="white",
        xaxis={"title": "y [m] (robot's left)", "range": [y1, y0], "zeroline": False, "showgrid": False},
        yaxis={"title": "x [m] (forward)", "range": [x0, x1], "scaleanchor": "x", "scaleratio": 1,
               "zeroline": False, "showgrid": False},
    )
    return fig


def _every(n: int, most: int = 1000) -> slice:
    """A stride keeping at most ``most`` of ``n`` samples (plots only: a 5 s throw has 5001)."""
    return slice(None, None, max(1, -(-n // most)))


def _xy(target: dict[str, float]) -> tuple[float, float]:
    r, a = float(target["r_m"]), np.deg2rad(float(target["alpha_deg"]))
    return r * np.cos(a), r * np.sin(a)


def scene_box(points: np.ndarray, min_fraction: float = MIN_AXIS_FRACTION, pad: float = _SCENE_PAD
              ) -> dict[str, Any]:
    """Axis ranges and aspect ratio of a 3-D scene holding ``points`` ``(N, 3)`` (NaN ignored).

    Each axis spans the points' extent, but at least ``min_fraction`` of the largest extent,
    centred on the points, plus ``pad`` of itself on each side. The aspect ratio is the ranges'
    (a unit is as long on every axis), scaled so the box's diagonal is :data:`_SCENE_DIAGONAL`:
    a long thin box fills the frame about as Plotly's default cube does instead of being drawn
    small, at any camera angle.

    With Plotly's ``aspectmode="data"`` (the box sized by the data alone) a strike at psi 0,
    which moves along x only, collapsed into a band, and a pour3d motion (0.45 m in x, 0.015 m
    in y) ran out of the frame. Here a flat motion is a flat curve in a box of readable depth.

    Returns
    -------
    dict
        ``{"xaxis": {"range": [lo, hi]}, "yaxis": ..., "zaxis": ..., "aspectmode": "manual",
        "aspectratio": {"x": ..., "y": ..., "z": ...}}``, to merge into ``layout.scene``.
    """
    p = np.asarray(points, float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    if not len(p):
        p = np.zeros((1, 3))
    lo, hi = p.min(axis=0), p.max(axis=0)  # (3,)
    extent = hi - lo
    largest = float(extent.max()) if extent.max() > 0 else 1.0  # a motion at rest: a unit box around it
    span = np.maximum(extent, min_fraction * largest) * (1.0 + 2.0 * pad)  # (3,)
    centre = 0.5 * (lo + hi)
    ratio = span * (_SCENE_DIAGONAL / np.linalg.norm(span))
    box: dict[str, Any] = {f"{a}axis": {"range": [float(c - w / 2), float(c + w / 2)]}
                           for a, c, w in zip("xyz", centre, span)}
    box["aspectmode"] = "manual"
    box["aspectratio"] = {a: float(r) for a, r in zip("xyz", ratio)}
    return box


def _scene_points(fig: go.Figure) -> np.ndarray:
    """Every point the figure's 3-D traces draw, ``(N, 3)``."""
    parts = [np.column_stack([np.asarray(t.x, float), np.asarray(t.y, float), np.asarray(t.z, float)])
             for t in fig.data if t.type == "scatter3d" and t.name != _BOX_TRACE]
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def _set_scene(fig: go.Figure, titles: tuple[str, str, str], **scene: Any) -> None:
    """Axis titles and :func:`scene_box` of the figure's own points.

    Plus an invisible trace at two opposite corners of the box: Plotly scales each axis by
    one over the extent of the traces' data (not of the axis range) unless that extent is
    exactly zero, so a strike's z, constant but for 1e-16 m of rounding, was scaled by 1e15
    and the curve vanished in WebGL's single precision. With the corners the data's extent is
    the box's.
    """
    box = scene_box(_scene_points(fig))
    for a, title in zip("xyz", titles):
        box[f"{a}axis"]["title"] = title
    corners = {a: box[f"{a}axis"]["range"] for a in "xyz"}
    fig.add_trace(go.Scatter3d(**corners, mode="markers", name=_BOX_TRACE, showlegend=False, hoverinfo="skip",
                               marker={"size": 1, "color": "rgba(0,0,0,0)"}))
    fig.update_layout(scene={**box, **scene})


def throw_3d_figure(record: PlanRecord, marks: dict[str, Any] | None = None, height_px: int = 560) -> go.Figure:
    """The arm's motion in 3-D (stick figures over time, the release pose bold), the ball
    holder's path, the ball's flight from the release to the floor, and the landing."""
    fig = go.Figure()
    if marks is not None:
        o = marks["outline"]
        fig.add_trace(go.Scatter3d(x=o[:, 0], y=o[:, 1], z=np.zeros(len(o)), mode="lines", name="mat",
                                   line={"color": "rgb(70,150,45)", "width": 3}, hoverinfo="skip"))
    poses = record.arm_poses_m
    if poses is not None and len(poses):
        for i, pose in enumerate(poses[:-1]):
            fig.add_trace(go.Scatter3d(x=pose[:, 0], y=pose[:, 1], z=pose[:, 2], mode="lines",
                                       line={"color": "rgb(170,170,170)", "width": 3}, hoverinfo="skip",
                                       name="arm over time", showlegend=i == 0, legendgroup="arm"))
        rel = poses[-1]
        fig.add_trace(go.Scatter3d(x=rel[:, 0], y=rel[:, 1], z=rel[:, 2], mode="lines+markers",
                                   line={"color": "#ff7f0e", "width": 9}, marker={"size": 3, "color": "#ff7f0e"},
                                   name=f"arm at release (t {record.arm_pose_times_s[-1]:.3f} s)"))
    p = record.position[_every(len(record.t))]
    fig.add_trace(go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name="ball holder path",
                               line={"color": "#1f77b4", "width": 4}))
    if record.flight_m is not None:
        f = record.flight_m
        fig.add_trace(go.Scatter3d(x=f[:, 0], y=f[:, 1], z=f[:, 2], mode="lines", name="ball flight",
                                   line={"color": "#d62728", "width": 7}))
        rp = record.release_position_m
        fig.add_trace(go.Scatter3d(x=[rp[0]], y=[rp[1]], z=[rp[2]], mode="markers", name="release",
                                   marker={"size": 5, "color": "#d62728"}))
        q = record.landing_m
        fig.add_trace(go.Scatter3d(x=[q[0]], y=[q[1]], z=[q[2]], mode="markers", name="predicted landing",
                                   marker={"size": 5, "color": "#111", "symbol": "diamond"}))
    fig.update_layout(height=height_px, margin={"l": 0, "r": 0, "t": 10, "b": 0},
                      legend={"orientation": "h", "y": 1.0, "x": 0})
    _set_scene(fig, ("x [m]", "y [m]", "z [m]"), camera={"eye": {"x": -1.2, "y": -1.6, "z": 0.9}})
    return fig


def speed_figure(record: PlanRecord, height_px: int = 300) -> go.Figure:
    """Speed of the ball holder over time, the release instant marked."""
    k = _every(len(record.t))
    fig = go.Figure(go.Scatter(x=record.t[k], y=record.speed[k], mode="lines", name="|v|", line={"color": "#1f77b4"}))
    if record.release_time_s is not None:
        fig.add_vline(x=record.release_time_s, line={"color": "#d62728", "dash": "dash"},
                      annotation_text=f"release {record.release_time_s:.3f} s", annotation_position="top left")
    cartesian = all(a.endswith("_m") for a in record.axes)
    fig.update_layout(height=height_px, margin={"l": 50, "r": 10, "t": 30, "b": 40},
                      xaxis_title="t [s]", yaxis_title="speed [m/s]" if cartesian else "|velocity| [SI]")
    return fig


def joints_figure(record: PlanRecord, height_px: int = 420) -> go.Figure:
    """HP6 joint angles (top row) and speeds (bottom row) against the arm's limits (dashed)."""
    j = record.joints
    names = j["names"]
    fig = make_subplots(rows=2, cols=6, shared_xaxes=True, vertical_spacing=0.12, horizontal_spacing=0.04,
                        subplot_titles=[f"{n} [deg]" for n in names] + [f"{n} speed [deg/s]" for n in names])
    every = _every(len(record.t))
    t = record.t[every]
    ends = [float(record.t[0]), float(record.t[-1])]
    limit = {"color": "#d62728", "dash": "dash", "width": 1}
    traces, rows, cols = [], [], []  # added in one call: one add_trace per line is several times slower
    for k in range(6):
        for row, y, colour, lims in ((1, j["q_deg"][every, k], "#1f77b4", (j["lower_deg"][k], j["upper_deg"][k])),
                                     (2, j["qdot_degps"][every, k], "#9467bd",
                                      (-j["speed_limit_degps"][k], j["speed_limit_degps"][k]))):
            traces.append(go.Scatter(x=t, y=y, mode="lines", line={"color": colour}, showlegend=False,
                                     name=names[k] + (" speed" if row == 2 else "")))
            # both limits in one trace, a NaN between them
            traces.append(go.Scatter(x=ends + [None] + ends, y=[float(lims[0])] * 2 + [None] + [float(lims[1])] * 2,
                                     mode="lines", line=limit, showlegend=False, hoverinfo="skip"))
            rows += [row] * 2
            cols += [k + 1] * 2
    fig.add_traces(traces, rows=rows, cols=cols)
    fig.update_annotations(font_size=10)
    fig.update_layout(height=height_px, margin={"l": 40, "r": 10, "t": 30, "b": 30})
    return fig


def motion_figure(record: PlanRecord, height_px: int = 420) -> go.Figure:
    """A task's motion: a 3-D path for three Cartesian axes, else each axis over time."""
    every = _every(len(record.t))
    p, t = record.position[every], record.t[every]
    if p.shape[1] == 3:
        fig = go.Figure(go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", line={"width": 5},
                                     name="motion"))
        fig.update_layout(height=height_px, margin={"l": 0, "r": 0, "t": 10, "b": 0}, showlegend=False)
        _set_scene(fig, (record.axes[0], record.axes[1], record.axes[2]))
        return fig
    fig = go.Figure([go.Scatter(x=t, y=p[:, k], mode="lines", name=a) for k, a in enumerate(record.axes)])
    fig.update_layout(height=height_px, xaxis_title="t [s]", yaxis_title="position (SI)",
                      margin={"l": 50, "r": 10, "t": 30, "b": 40})
    return fig
