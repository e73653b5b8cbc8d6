"""The planner's page (a Streamlit script; started by ``dmpmanifold app``, see :mod:`.server`).

Every interaction reruns this script top to bottom (Streamlit's model): it reads the task
chosen, the target (typed, or the grid point last clicked on the floor), plans it with
:func:`~dmpmanifold.app.planning.plan_target` and lays out what the record holds. The page
holds no planning logic of its own.

Elements the end-to-end test waits for carry keys (CSS classes ``st-key-<key>``): ``plan``
(the plan's numbers), ``refusal`` (reason and nearest target), ``throw3d`` (the 3-D view),
``floor`` (the top view). The address may name the task and target of a first visit:
``?task=1&r_m=1.3&alpha_deg=30`` (task by its 0-based place in the selector).

The selector's value is the model's place in :data:`MODELS`, not its label: two folders may
read alike, and a lookup by text would plan every one of them with the first.
"""

from __future__ import annotations

import numpy as np
import streamlit as st

from dmpmanifold.app import figures, planning, server

st.set_page_config(page_title="dmpmanifold planner", layout="wide")

MODELS = server.models()
LABELS = [m.label for m in MODELS]


#: floor grids kept (~0.5 MB each): one per (model, typed endpoint height), so without a bound
#: every height anyone types would stay in the server's memory until it stops
GRID_CACHE_ENTRIES = 16


@st.cache_resource(show_spinner=False, max_entries=GRID_CACHE_ENTRIES)
def _grid(index: int, h_m: float | None) -> planning.SupportGrid:
    # one grid per (model, endpoint height): the shading is the same for every visitor
    return planning.support_grid(MODELS[index], h_m=h_m)


@st.cache_resource(show_spinner=False)
def _marks() -> dict:
    return planning.mat_marks()


def _key(index: int, name: str) -> str:
    return f"target_{index}_{name}"


def _kept(index: int, name: str) -> str:
    """Where a task's last target value is kept while another task is shown: Streamlit deletes a
    widget's state (``_key``) on every rerun that does not draw the widget."""
    return f"kept_{index}_{name}"


def _set_target(index: int, target: dict) -> None:
    """Callback: put a target into the number inputs (runs before the rerun draws them)."""
    for name, value in target.items():
        if name in MODELS[index].target_names:
            st.session_state[_key(index, name)] = float(value)


_STEPS = {"_m": 0.01, "_deg": 0.5}


def _number_input(index: int, name: str, container) -> float:
    step = next((v for suffix, v in _STEPS.items() if name.endswith(suffix)), 0.01)
    # the decimals the opening target, a click and a suggestion are rounded to: the box shows what is planned
    decimals = planning.box_decimals(name)
    fmt = "%.4g" if decimals is None else f"%.{decimals}f"
    label = {"r_m": "target r [m]", "alpha_deg": "target alpha [deg]", "h_m": "endpoint height h [m]"}.get(name, name)
    return container.number_input(label, key=_key(index, name), step=step, format=fmt)


def _from_link(index: int) -> tuple[dict, list[str]]:
    """A first visit's target from the address (``?task=1&r_m=1.3&alpha_deg=30``), where it names
    one, and what the address says that the page cannot use (shown, not dropped without a word).

    A value that is not a finite number is skipped like a missing one: the input would hold a
    NaN or an infinity the browser cannot show (an empty box, "-NaN cannot be parsed" in the
    console) and the page would open on an error instead of the model's default target.
    """
    names = MODELS[index].target_names
    out, notes = {}, []
    for name in names:
        if name not in st.query_params:
            continue
        text = st.query_params[name]
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if np.isfinite(value):
            out[name] = value
        else:
            notes.append(f"{name}={text!r} is not a finite number: {name} opens at the model's default")
    for name in st.query_params:  # a misspelt name (``?r=1.3``) would otherwise be ignored silently
        if name != "task" and name not in names:
            notes.append(f"{name!r} is not a parameter of this task (its target: {', '.join(names)})")
    return out, notes


def _task_from_link() -> tuple[int, str | None]:
    """``?task=N`` (0-based, in the selector's order): N, or 0 and why when N names no task."""
    if "task" not in st.query_params:
        return 0, None
    text = st.query_params["task"]
    try:
        asked = int(text)
    except ValueError:
        return 0, f"task={text!r} is not a task number: opened the first task"
    # a negative N would index from the end (?task=-1 the last task): out of range like N >= len
    if 0 <= asked < len(MODELS):
        return asked, None
    return 0, f"task={asked} names no task (0 .. {len(MODELS) - 1}): opened the first task"


# ---------------------------------------------------------------------------------- the task
st.sidebar.title("dmpmanifold planner")
first_visit = "task" not in st.session_state
link_notes: list[str] = []  # what the address of a first visit says that the page cannot use
if first_visit:  # ?task=N (0-based, in the selector's order) opens that task; any other N the first
    st.session_state["task"], task_note = _task_from_link()
    link_notes += [task_note] if task_note else []
index = st.sidebar.selectbox("task", range(len(MODELS)), format_func=LABELS.__getitem__, key="task")
model = MODELS[index]
st.sidebar.caption(f"model: {model.source}")
if model.on_floor:  # a task model has no floor to click, and its parameters are not r and alpha
    st.sidebar.markdown(
        "Click the floor (the shaded region is what the model supports) or type the target. "
        "Units: metres, degrees; alpha = atan2(y, x) from the robot base.")
else:
    st.sidebar.markdown("Type the target: one number per task parameter, in the units its name ends with.")
linked, target_notes = _from_link(index) if first_visit else ({}, [])
for name, value in {**model.default_target, **linked}.items():
    # back on a task shown before: its last target, not the default again
    st.session_state.setdefault(_key(index, name), st.session_state.get(_kept(index, name), float(value)))
for note in link_notes + target_notes:
    st.sidebar.warning(f"address: {note}")

# a new click on the floor (the chart's selection) becomes the typed target
chart_key = f"floor_{index}"
event = st.session_state.get(chart_key) or {}  # Streamlit's record of the chart's selection (dict-like)
selection = (event.get("selection") if hasattr(event, "get") else None) or {}
points = selection.get("points") or []
clicked = [p for p in points if p.get("curve_number", 0) == figures.GRID_TRACE and "point_index" in p]
if clicked:
    signature = (clicked[-1]["point_index"],)
    if st.session_state.get(f"{chart_key}_done") != signature:
        st.session_state[f"{chart_key}_done"] = signature
        # the grid of this rerun is the grid that was clicked (same model and height)
        h_key = _key(index, "h_m")
        g = _grid(index, st.session_state.get(h_key) if model.takes_height else None)
        i = int(clicked[-1]["point_index"])
        if 0 <= i < len(g.r_m):
            _set_target(index, planning.floor_target(g.r_m[i], g.alpha_deg[i]))
else:  # the selection was cleared (a second click on a point toggles it off): the next click counts again
    st.session_state[f"{chart_key}_done"] = None

st.title("Plan a throw" if model.on_floor else "Plan a motion")
left, right = st.columns([1.05, 1.0], gap="medium")
inputs = left.columns(len(model.target_names))
target = {name: _number_input(index, name, col) for name, col in zip(model.target_names, inputs)}
for name, value in target.items():
    st.session_state[_kept(index, name)] = value
grid = _grid(index, target.get("h_m")) if model.on_floor else None
problem = None  # a malformed typed target (r 0, a NaN): said where the plan would be
try:
    record = planning.plan_target(model, target, grid)
except ValueError as exc:
    record, problem = None, str(exc)

# ---------------------------------------------------------------------------------- the floor
if model.on_floor:
    fig = figures.floor_figure(grid, _marks(), record)
    with left.container(key="floor"):
        st.plotly_chart(fig, key=chart_key, on_select="rerun", selection_mode=("points",),
                        config={"displayModeBar": False, "scrollZoom": False}, width="stretch")
        st.caption(f"shaded: supported targets ({100 * grid.fraction:.1f} % of the grid; a click plans the "
                   f"nearest grid point, {planning.GRID_SPACING_M * 100:.0f} cm apart)"
                   # 4 significant digits: a typed h of 1e300 is "1e+300", not 300 digits
                   + (f", at h = {target['h_m']:.4g} m" if model.takes_height else ""))

# ---------------------------------------------------------------------------------- the answer
if problem is not None:  # after the floor: a click on it is a way out of a malformed target
    right.error(problem)
    st.stop()
with right:
    if isinstance(record, planning.Refusal):
        with st.container(key="refusal"):
            st.error(f"refused ({record.error}): {record.reason}")
            if record.nearest:
                # as adapt prints it (shortest text reading back as the float): a value cut to
                # 4 digits from a target on the data's edge typed back was refused again
                near = ", ".join(f"{k} = {float(v)!r}" for k, v in record.nearest.items())
                st.caption(f"nearest supported target (as `dmpmanifold adapt` names it): {near}"
                           + (f" (member {record.member})" if record.member else ""))
            if record.suggestion:
                # to the boxes' decimals: 4 significant digits read r 1.1286 (what it plans) as 1.129
                text = ", ".join(f"{k} = {v:.4g}" if planning.box_decimals(k) is None
                                 else f"{k} = {v:.{planning.box_decimals(k)}f}" for k, v in record.suggestion.items())
                st.button(f"plan the nearest target that plans: {text}", key="nearest",
                          on_click=_set_target, args=(index, record.suggestion))
                # the suggestion is the nearest rounded to the boxes' decimals when that plans:
                # only a grid point found in its stead means the nearest was refused
                if record.nearest and not record.suggests_nearest:
                    st.caption("(the adapter's nearest is its nearest training target, itself refused at the edge "
                               "of the data; the button plans the nearest shaded point that plans)")
            else:
                st.caption("no target near this one plans")
        st.stop()

    with st.container(key="plan"):
        if record.member:
            why = record.why or {}
            st.success(f"member used: **{record.member}** (rule {why.get('rule')}, score {why.get('score', float('nan')):.3f}; "
                       f"candidates: {', '.join(why.get('candidates', {}))})")
            # a candidate ranked first that refused the target (infeasible, or its plan missed)
            for name, reason in (why.get("skipped") or {}).items():
                st.caption(f"skipped {name}: {reason}")
        st.subheader("endpoint meta parameters")
        cols = st.columns(max(1, len(record.meta)))
        for col, (k, v) in zip(cols, record.meta.items()):
            col.metric(k, f"{v:.4f}")
        if record.predicted:
            st.subheader("predicted landing" if model.on_floor else "predicted outcome")
            cols = st.columns(max(1, len(record.predicted)))
            for col, (k, v) in zip(cols, record.predicted.items()):
                delta = v - record.target[k] if k in record.target else None
                col.metric(k, f"{v:.4f}", None if delta is None else f"{delta:+.4f} off target", delta_color="off")
        if record.release_time_s is not None:
            rv = np.linalg.norm(record.release_velocity_mps)
            st.caption(f"release at t = {record.release_time_s:.3f} s, {rv:.3f} m/s; flight {record.flight_time_s:.3f} s")
        if record.joints is not None:
            j = record.joints
            worst = int(np.nanargmax(j["max_speed_ratio"]))
            st.caption(f"HP6: smallest joint-limit margin {np.nanmin(j['min_margin_deg']):.1f} deg; fastest joint "
                       f"{j['names'][worst]} at {100 * j['max_speed_ratio'][worst]:.1f} % of its speed limit")
        for flag in record.flags:
            st.warning(flag)
        if record.note:
            st.caption(f"feasibility: {record.note}")

    st.subheader("downloads")
    st.caption("the files `dmpmanifold adapt` writes: `--trajectory` (Cartesian CSV) and, for the throw's "
               "maps, `--joint-trajectory` (ROS JointTrajectory)")
    d1, d2, d3 = st.columns(3)
    d1.download_button("trajectory.csv", key="dl_csv", mime="text/csv",
                       data=lambda: planning.plan_downloads(record, ("trajectory",))["trajectory"],
                       file_name=planning.DOWNLOAD_NAMES["trajectory"])
    if record.kind == "throw" or record.exports_joints:
        d2.download_button("joint_trajectory.json", key="dl_json", mime="application/json",
                           data=lambda: planning.plan_downloads(record, ("joint_json",))["joint_json"],
                           file_name=planning.DOWNLOAD_NAMES["joint_json"])
        d3.download_button("joint_trajectory.yaml", key="dl_yaml", mime="application/x-yaml",
                           data=lambda: planning.plan_downloads(record, ("joint_yaml",))["joint_yaml"],
                           file_name=planning.DOWNLOAD_NAMES["joint_yaml"])
    else:
        d2.caption("`adapt` writes no joint trajectory for this model (not the throw's arm)")
    with st.expander("the plan as `dmpmanifold adapt --json` prints it"):
        st.json(record.summary)

# ---------------------------------------------------------------------------------- the motion
a, b = st.columns([1.3, 1.0], gap="medium")
with a.container(key="throw3d"):
    st.subheader("the arm's motion and the ball's flight" if record.flight_m is not None else "the motion")
    fig3d = figures.throw_3d_figure(record, _marks()) if model.on_floor else figures.motion_figure(record)
    st.plotly_chart(fig3d, key=f"fig3d_{index}", width="stretch")
with b:
    st.subheader("speed profile")
    st.plotly_chart(figures.speed_figure(record), key=f"speed_{index}", width="stretch")
if record.joints is not None:
    st.subheader("HP6 joint angles and speeds (controller convention; dashed: limits)")
    st.plotly_chart(figures.joints_figure(record), key=f"joints_{index}", width="stretch")
