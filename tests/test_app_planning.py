"""The planner behind ``dmpmanifold app`` (plain functions, no browser): the plan numbers are
the adapter's, a refused target says why and where to aim instead, a library names its
member, the downloads are ``dmpmanifold adapt``'s files byte for byte, and the floor's shading
is what a click would get."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import numpy as np
import pytest

from dmpmanifold.app import planning as P
from dmpmanifold.cli import main
from dmpmanifold.core.library import LibraryAdapter, TaskLibrary
from dmpmanifold.errors import ModelFileError, ValidationError
from dmpmanifold.robots.hp6 import DEFAULT_HP6
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.mat import MatLayout

APP = Path(P.__file__).parent


@pytest.fixture(scope="module")
def throw_model(fitted_throw_folder) -> P.LoadedModel:
    return P.load_model(fitted_throw_folder / "model")


@pytest.fixture(scope="module")
def library_folder(tmp_path_factory) -> Path:
    from dmpmanifold.tasks.throw.members import throw_library

    folder = tmp_path_factory.mktemp("app_library") / "lib"
    throw_library("ballistic", q=4, members=("far_c0", "near_l36")).save(folder)
    return folder


@pytest.fixture(scope="module")
def library_model(library_folder) -> P.LoadedModel:
    return P.load_model(library_folder)


def _inside(model: P.LoadedModel) -> dict[str, float]:
    rec = P.plan_target(model, model.default_target)
    assert isinstance(rec, P.PlanRecord), rec
    return model.default_target


def test_the_planning_modules_import_no_web_framework():
    # the page's logic is testable without Streamlit: only page.py and server.py may import it
    for name in ("planning.py", "figures.py", "__init__.py"):
        tree = ast.parse((APP / name).read_text(encoding="utf-8"))
        mods = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        mods |= {(n.module or "").split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert "streamlit" not in mods, name


def test_a_map_folder_loads_as_a_throw_model_with_the_maps_inputs(throw_model, fitted_throw_folder):
    adapter = Adapter.load(fitted_throw_folder / "model")
    assert throw_model.kind == "throw" and throw_model.on_floor
    assert throw_model.target_names == tuple(adapter.model.inputs)
    assert throw_model.takes_height == ("h_m" in adapter.model.inputs)


def test_bad_model_paths_are_refused_naming_the_path(tmp_path):
    with pytest.raises(ValidationError, match="no such model folder"):
        P.load_model(tmp_path / "missing")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValidationError, match="not a folder"):
        P.load_model(tmp_path / "file")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ModelFileError):
        P.load_model(tmp_path / "empty")


def test_a_target_inside_plans_the_numbers_adapter_plan_gives(throw_model, fitted_throw_folder):
    target = _inside(throw_model)
    rec = P.plan_target(throw_model, target)
    ref = Adapter.load(fitted_throw_folder / "model").plan(
        target["r_m"], np.deg2rad(target["alpha_deg"]), target.get("h_m"))
    assert rec.meta == ref.meta()
    assert rec.summary == ref.to_dict()
    assert rec.predicted["r_m"] == ref.predicted_r_m
    np.testing.assert_array_equal(rec.position, ref.trajectory.position)
    assert rec.release_time_s == ref.release_time_s
    # the predicted landing is on the floor where the drawn flight ends
    np.testing.assert_allclose(rec.flight_m[-1], ref.predicted_landing_m, atol=1e-9)
    np.testing.assert_allclose(rec.flight_m[0], ref.release_position_m, atol=0)


def test_joints_are_in_the_controller_convention_against_the_hp6_limits(throw_model):
    rec = P.plan_target(throw_model, _inside(throw_model))
    j = rec.joints
    assert j["q_deg"].shape == (len(rec.t), 6) and j["names"] == ("S", "L", "U", "R", "B", "T")
    np.testing.assert_array_equal(j["lower_deg"], DEFAULT_HP6.lower_limits_deg)
    np.testing.assert_array_equal(j["speed_limit_degps"], DEFAULT_HP6.speed_limits_deg_s)
    # a supported throw stays inside every limit (the arm was verified over the meta box)
    assert j["ik_ok"].all()
    assert np.all(j["min_margin_deg"] > 0) and np.all(j["max_speed_ratio"] <= 1)
    # the stick figure ends at the ball: its last point is the holder's position at that instant
    i = int(np.searchsorted(rec.t, rec.arm_pose_times_s[-1]))
    np.testing.assert_allclose(rec.arm_poses_m[-1, -1], rec.position[i], atol=1e-6)
    assert abs(rec.arm_pose_times_s[-1] - rec.release_time_s) <= rec.t[1] - rec.t[0]


def test_a_refused_target_gives_the_reason_and_a_nearest_target_that_plans(throw_model):
    target = {**throw_model.default_target, "r_m": 3.0}
    rec = P.plan_target(throw_model, target)
    assert isinstance(rec, P.Refusal)
    assert "outside the training range" in rec.reason and "r_m 3" in rec.reason
    assert rec.to_dict()["refused"] is True and rec.target == target
    assert set(rec.nearest) == set(throw_model.target_names)
    # the page's button plans the suggestion: the adapter's nearest if that plans, else a near grid point
    assert isinstance(P.plan_target(throw_model, rec.suggestion), P.PlanRecord)


def test_every_refused_point_of_the_floor_gets_a_suggestion_that_plans(throw_model):
    # the adapter suggests the nearest training target it accepts; the page offers it as its boxes
    # show it (0.1 mm, 0.001 deg), or as is where that rounding no longer plans
    grid = P.support_grid(throw_model)
    rng = np.random.default_rng(1)
    picked = rng.choice(np.flatnonzero(~grid.supported), 12, replace=False)
    h = {"h_m": throw_model.default_target["h_m"]} if throw_model.takes_height else {}
    for i in picked:
        rec = P.plan_target(throw_model, {"r_m": float(grid.r_m[i]), "alpha_deg": float(grid.alpha_deg[i]), **h}, grid)
        assert isinstance(rec, P.Refusal) and rec.suggestion is not None
        assert isinstance(P.plan_target(throw_model, rec.suggestion), P.PlanRecord)
        nearest = {n: float(rec.nearest[n]) for n in throw_model.target_names}
        shown = P.shown_target(nearest)
        assert rec.suggestion == (shown if isinstance(P.plan_target(throw_model, shown), P.PlanRecord) else nearest)


def test_a_refused_nearest_falls_back_to_the_nearest_shaded_point_that_plans(throw_model):
    # a model whose own suggestion is refused (not the throw adapter's any more): the page
    # offers the nearest point of the shaded floor that plans instead
    grid = P.support_grid(throw_model)
    h = {"h_m": throw_model.default_target["h_m"]} if throw_model.takes_height else {}
    target = {"r_m": 2.2, "alpha_deg": 0.0, **h}
    refusal = P.plan_target(throw_model, target, grid)
    assert isinstance(refusal, P.Refusal)
    refusal.nearest = {"r_m": 3.0, "alpha_deg": 0.0, **h}  # refused itself: outside the training range
    suggestion = P._suggest(throw_model, refusal, grid)
    assert suggestion is not None and suggestion["r_m"] < 3.0
    assert isinstance(P.plan_target(throw_model, suggestion), P.PlanRecord)
    supported = [(round(float(r), 4), round(float(a), 3)) for r, a in zip(grid.r_m[grid.supported],
                                                                          grid.alpha_deg[grid.supported])]
    assert (suggestion["r_m"], suggestion["alpha_deg"]) in supported


@pytest.mark.parametrize("bad, match", [({"r_m": None}, "needs r_m"), ({"r_m": "x"}, "must be a number"),
                                        ({"r_m": float("nan")}, "finite"),
                                        # an OverflowError and a silent 1.0 before
                                        ({"r_m": 10**400}, "must be finite, got an integer of 401 digits"),
                                        ({"r_m": True}, "must be a number, got True"),
                                        ({"r_m": np.True_}, "must be a number, got")])
def test_a_malformed_target_is_a_validation_error(throw_model, bad, match):
    with pytest.raises(ValidationError, match=match):
        P.plan_target(throw_model, {**throw_model.default_target, **bad})


def test_downloads_equal_the_files_dmpmanifold_adapt_writes(throw_model, fitted_throw_folder, tmp_path, capsys):
    target = _inside(throw_model)
    rec = P.plan_target(throw_model, target)
    files = P.plan_downloads(rec, ("trajectory", "joint_json"))
    # the YAML writer takes seconds for every sample: compared at every 10th (the same writer path)
    files["joint_yaml"] = P.plan_downloads(rec, ("joint_yaml",), stride=10)["joint_yaml"]
    model = str(fitted_throw_folder / "model")
    args = ["adapt", "--model", model, "--r-m", repr(target["r_m"]), "--alpha-deg", repr(target["alpha_deg"])]
    if "h_m" in target:
        args += ["--h-m", repr(target["h_m"])]
    assert main(args + ["--trajectory", str(tmp_path / "t.csv"), "--joint-trajectory", str(tmp_path / "j.json")]) == 0
    assert main(args + ["--joint-trajectory", str(tmp_path / "j.yaml"), "--stride", "10"]) == 0
    assert files["trajectory"] == (tmp_path / "t.csv").read_bytes()
    assert files["joint_json"] == (tmp_path / "j.json").read_bytes()
    assert files["joint_yaml"] == (tmp_path / "j.yaml").read_bytes()
    assert P.plan_downloads(rec, ("joint_json",)).keys() == {"joint_json"}
    assert P.plan_downloads(P.plan_target(throw_model, target), ("trajectory",)) == {"trajectory": files["trajectory"]}
    with pytest.raises(ValidationError, match="unknown download"):
        P.plan_downloads(rec, ("pdf",))


def test_a_library_reports_the_member_and_why_as_library_adapter(library_model, library_folder, tmp_path):
    assert library_model.kind == "library" and library_model.target_names == ("r_m", "alpha_deg")
    assert library_model.refine == 1  # adapt's default for members with a forward model
    ref_adapter = LibraryAdapter(TaskLibrary.load(library_folder))
    for target in ({"r_m": 1.2, "alpha_deg": 0.0}, {"r_m": 0.6, "alpha_deg": 60.0}):
        rec = P.plan_target(library_model, target)
        ref = ref_adapter.plan(target, refine=1)
        assert isinstance(rec, P.PlanRecord)
        assert rec.member == ref.member and rec.why == ref.why and rec.summary == ref.to_dict()
        assert rec.meta == ref.meta and rec.predicted == ref.predicted
        # the member's throw: the drawn flight lands where the member's forward model says
        assert np.hypot(*rec.landing_m[:2]) == pytest.approx(rec.predicted["r_m"], abs=1e-9)
        assert rec.joints is not None and rec.arm_poses_m.shape[1:] == (9, 3)
    assert {"far_c0", "near_l36"} >= {P.plan_target(library_model, t).member
                                      for t in ({"r_m": 1.2, "alpha_deg": 0.0}, {"r_m": 0.6, "alpha_deg": 60.0})}
    # the library's downloads are adapt's --trajectory and --joint-trajectory files
    rec = P.plan_target(library_model, {"r_m": 1.2, "alpha_deg": 0.0})
    assert main(["adapt", "--model", str(library_folder), "--r-m", "1.2", "--alpha-deg", "0.0",
                 "--trajectory", str(tmp_path / "lib.csv"), "--joint-trajectory", str(tmp_path / "lib.json")]) == 0
    files = P.plan_downloads(rec, ("trajectory", "joint_json"))
    assert files == {"trajectory": (tmp_path / "lib.csv").read_bytes(), "joint_json": (tmp_path / "lib.json").read_bytes()}


def test_a_target_no_member_holds_names_the_nearest_and_its_member(library_model):
    rec = P.plan_target(library_model, {"r_m": 2.3, "alpha_deg": -150.0})
    assert isinstance(rec, P.Refusal)
    assert "no member" in rec.reason and rec.member in ("far_c0", "near_l36")
    again = P.plan_target(library_model, rec.nearest)
    assert isinstance(again, P.PlanRecord) and again.member == rec.member


def test_a_library_plan_missing_the_outcome_tolerance_is_a_refusal_or_a_warning(library_model):
    # inside near_l36's support, but its refined plan lands beyond 2 % / 1 deg (the q = 4 maps are coarse)
    target = {"r_m": 0.9708243919473799, "alpha_deg": 87.63862534182438}
    assert library_model.adapter.candidates(target)
    rec = P.plan_target(library_model, target)
    assert isinstance(rec, P.Refusal) and rec.error == "OutOfManifoldError" and rec.member == "near_l36"
    assert "beyond the task's tolerance: alpha_deg predicted " in rec.reason and "tolerance 1 deg" in rec.message
    assert isinstance(P.plan_target(library_model, rec.suggestion), P.PlanRecord)
    # the same plan with the check waived carries its flag to the page, which shows it as a warning
    lplan = library_model.adapter.plan(target, refine=library_model.refine, allow_miss=True)
    flagged = P._library_record(library_model.adapter, lplan, target, True)
    assert flagged.flags == list(lplan.plan.flags) == [rec.reason.split("refuses it: ", 1)[1]]
    assert flagged.summary["flags"] == flagged.flags


@pytest.fixture(scope="module")
def reordered_throw_model(fitted_throw_folder, tmp_path_factory) -> P.LoadedModel:
    """The throw map with its inputs in another order (``fit --inputs alpha_deg,r_m,h_m``)."""
    out = tmp_path_factory.mktemp("reordered") / "model"
    assert main(["fit", "--data", str(fitted_throw_folder / "train.csv"), "--inputs", "alpha_deg,r_m,h_m",
                 "--outputs", "beta_deg,R_m", "--out", str(out)]) == 0
    model = P.load_model(out)
    assert model.target_names == ("alpha_deg", "r_m", "h_m")
    return model


@pytest.mark.parametrize("which", ["throw", "library", "reordered"])
def test_the_shaded_floor_is_what_a_click_gets(which, request):
    # "reordered": the grid's columns were stacked r, alpha, h whatever the map's order, so a map
    # taking alpha_deg first shaded nothing (every point's alpha read as r) though targets plan
    model = request.getfixturevalue({"throw": "throw_model", "library": "library_model",
                                      "reordered": "reordered_throw_model"}[which])
    grid = P.support_grid(model)
    assert grid.supported.any() and not grid.supported.all()
    np.testing.assert_allclose(np.hypot(grid.x_m, grid.y_m), grid.r_m)
    rng = np.random.default_rng(0)
    # supported points and the unsupported ones next to them (the edge is where it matters)
    sup = np.flatnonzero(grid.supported)
    near_edge = np.flatnonzero(~grid.supported & (np.min(np.hypot(grid.x_m[:, None] - grid.x_m[sup][None, :],
                                                                  grid.y_m[:, None] - grid.y_m[sup][None, :]),
                                                         axis=1) < 2.5 * P.GRID_SPACING_M))
    for i in np.concatenate([rng.choice(sup, 8, replace=False), rng.choice(near_edge, 8, replace=False)]):
        target = {"r_m": float(grid.r_m[i]), "alpha_deg": float(grid.alpha_deg[i])}
        if model.takes_height:
            target["h_m"] = model.default_target["h_m"]
        rec = P.plan_target(model, target)
        assert isinstance(rec, P.PlanRecord) == bool(grid.supported[i]), (target, rec)


def test_the_mat_marks_are_the_printed_mats():
    lay = MatLayout()
    marks = P.mat_marks(lay)
    assert [r for r, _ in marks["arcs"]] == list(lay.arc_radii_m)
    for radius, pts in marks["arcs"]:
        ok = np.isfinite(pts[:, 0])
        np.testing.assert_allclose(np.hypot(pts[ok, 0], pts[ok, 1]), radius)
        assert np.all((pts[ok, 0] >= lay.x_range_m[0] - 1e-12) & (np.abs(pts[ok, 1]) <= lay.y_range_m[1] + 1e-12))
    assert [a for a, _ in marks["rays"]] == pytest.approx(np.rad2deg(lay.ray_angles_rad))
    for angle, seg in marks["rays"]:
        np.testing.assert_allclose(np.rad2deg(np.arctan2(seg[:, 1], seg[:, 0])), angle)


@pytest.mark.parametrize("flight", ["ballistic", "drag"])
def test_the_drawn_flight_lands_where_the_flight_model_does(flight):
    from dmpmanifold.tasks.throw.flight import land

    p0, v0 = np.array([0.8, 0.1, 0.45]), np.array([1.6, 0.2, 1.2])
    ld = land(flight, p0[None], v0[None], checked=True)
    path = P.flight_path(flight, p0, v0, float(ld.time_s[0]))
    np.testing.assert_allclose(path[-1], ld.position_m[0], atol=1e-6)
    assert path[:, 2].max() > p0[2]  # it rises first: a real trajectory, not a straight line


def test_the_figures_carry_the_plan(throw_model):
    from dmpmanifold.app import figures as F

    rec = P.plan_target(throw_model, _inside(throw_model))
    grid = P.support_grid(throw_model)
    floor = F.floor_figure(grid, P.mat_marks(), rec)
    g = floor.data[F.GRID_TRACE]
    np.testing.assert_allclose(np.asarray(g.customdata)[:, 0], grid.r_m, rtol=1e-6)
    assert {t.name for t in floor.data} >= {"target", "predicted landing", "robot base"}
    fig3d = F.throw_3d_figure(rec, P.mat_marks())
    names = {t.name for t in fig3d.data}
    assert {"ball flight", "release", "ball holder path"} <= names
    assert all(t.type == "scatter3d" for t in fig3d.data)
    joints = F.joints_figure(rec)
    assert len(joints.data) == 6 * 4  # per joint: angle, speed and their limits
    lower = [float(np.asarray(tr.y, dtype=float)[0]) for tr in joints.data[1::4]]
    assert lower == list(DEFAULT_HP6.lower_limits_deg)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_dmpmanifold_app_refuses_a_bad_model_before_any_server(tmp_path, capsys):
    # a free port, not 1: the port is checked first, and a user other than root may not bind 1
    port = str(_free_port())
    assert main(["app", "--model", str(tmp_path / "nope"), "--port", port]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such model folder" in err
    # "" is Path("."): the error named a folder "." the user never typed (--model "$UNSET")
    assert main(["app", "--model", "", "--port", port]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--model '': an empty path" in err
    assert main(["app", "--port", "70000"]) == 2
    assert "--port must be in 1 .. 65535" in capsys.readouterr().err


def test_dmpmanifold_app_without_the_app_extra_says_what_to_install(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "streamlit", None)  # as if not installed: find_spec gives None
    assert main(["app", "--model", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "install the app extra: pip install 'dmpmanifold[app]'" in err


def test_dmpmanifold_app_refuses_a_port_in_use(capsys):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["app", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"127.0.0.1:{port}" in err


def test_folders_of_one_name_are_named_by_the_end_of_their_path_that_differs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert P.model_names(["a/model", "b/model", "lib"]) == ["a/model", "b/model", "lib"]
    assert P.model_names(["x/y/model", "z/y/model"]) == ["x/y/model", "z/y/model"]
    # a bare name beside a longer path: the bare one's parent folder tells it apart
    assert P.model_names(["model", "x/model"]) == [f"{tmp_path.name}/model", "x/model"]
    assert P.model_names(["model"]) == ["model"]  # one folder: its last part, as before
    assert P.model_names(["a/model", "a/../a/model"]) == ["model", "model"]  # one folder twice


def test_load_models_labels_every_entry_differently(fitted_throw_folder, tmp_path):
    import shutil

    for sub in ("a", "b"):
        shutil.copytree(fitted_throw_folder / "model", tmp_path / sub / "model")
    loaded = P.load_models([tmp_path / "a" / "model", tmp_path / "b" / "model", tmp_path / "a" / "model"])
    labels = [m.label for m in loaded]
    assert labels[0].startswith("a/model: throw map (") and labels[1].startswith("b/model: throw map (")
    assert labels[2] == labels[0] + " (2)"  # the same folder twice is still two entries
    assert [m.source for m in loaded] == [str(tmp_path / s / "model") for s in ("a", "b", "a")]


def test_the_opening_target_search_is_bounded_and_keeps_the_centre_when_nothing_plans(throw_model, monkeypatch):
    tried: list[dict] = []
    monkeypatch.setattr(P, "_plans_quietly", lambda model, x: tried.append(x) or False)
    s = throw_model.adapter.support
    first = {n: float(v) for n, v in zip(throw_model.target_names, 0.5 * (s.low + s.high))}
    got = P._opening_target(throw_model, first, s.inputs, 0.5 * (s.low + s.high), P._support_scale(s))
    assert got == first  # the page shows the centre's refusal: the truth about such a model
    assert len(tried) == P._MAX_OPENING_TRIES < len(s.inputs)
    # after the centre, the training targets nearest to it, each once
    d = [np.linalg.norm((np.array(list(t.values())) - 0.5 * (s.low + s.high)) / P._support_scale(s)) for t in tried[1:]]
    assert d == sorted(d) and len({tuple(t.values()) for t in tried}) == len(tried)
    assert all(any(np.array_equal(list(t.values()), row) for row in s.inputs) for t in tried[1:])


def test_every_opening_target_plans(throw_model, library_model):
    for model in (throw_model, library_model):
        assert isinstance(P.plan_target(model, model.default_target), P.PlanRecord)


@pytest.fixture(scope="module")
def strike_model() -> P.LoadedModel:
    from dmpmanifold.core.task import get_task
    from dmpmanifold.core.task_map import TaskMap
    from dmpmanifold.tasks.strike.data import simulate_strike_dataset

    task_map = TaskMap(get_task("strike"), "kernel").fit(simulate_strike_dataset("factorial", q=(7, 3)))
    return P.model_from_task_map(task_map, "strike", "test")


def test_a_flat_motion_is_drawn_flat_in_a_readable_box(strike_model):
    from dmpmanifold.app import figures as F

    rec = P.plan_target(strike_model, {**strike_model.default_target, "phi_deg": 0.0})
    assert isinstance(rec, P.PlanRecord) and rec.axes == ("x_m", "y_m", "z_m")
    extent = np.ptp(rec.position, axis=0)
    assert extent[0] > 0.1 and extent[1] < 1e-9 and extent[2] < 1e-9  # along x only: no depth of its own
    scene = F.motion_figure(rec).layout.scene
    assert scene.aspectmode == "manual"
    widths = np.array([np.diff(ax.range)[0] for ax in (scene.xaxis, scene.yaxis, scene.zaxis)])
    pad = 1 + 2 * F._SCENE_PAD
    np.testing.assert_allclose(widths, np.array([1.0, F.MIN_AXIS_FRACTION, F.MIN_AXIS_FRACTION]) * extent[0] * pad)
    # true proportions: the box's sides are the ranges' lengths, a metre as long on every axis;
    # its diagonal fixed (it fills the frame about as Plotly's default cube does)
    ratio = np.array([scene.aspectratio.x, scene.aspectratio.y, scene.aspectratio.z])
    np.testing.assert_allclose(ratio, widths * F._SCENE_DIAGONAL / np.linalg.norm(widths))
    # an invisible trace at the box's corners: Plotly scales an axis by one over the *data's*
    # extent, and the strike's z has 1e-16 m of it (the curve vanished, scaled by 1e15)
    fig = F.motion_figure(rec)
    corners = [t for t in fig.data if t.name == F._BOX_TRACE]
    assert len(corners) == 1 and corners[0].showlegend is False and corners[0].hoverinfo == "skip"
    for k, (ax, a) in enumerate(zip((scene.xaxis, scene.yaxis, scene.zaxis), "xyz")):
        assert list(getattr(corners[0], a)) == list(ax.range)
    assert fig.layout.showlegend is False  # one curve: no legend for it
    # the motion lies in the box, centred where it has no extent
    for k, ax in enumerate((scene.xaxis, scene.yaxis, scene.zaxis)):
        assert ax.range[0] < rec.position[:, k].min() <= rec.position[:, k].max() < ax.range[1]
        if extent[k] < 1e-9:
            assert np.mean(ax.range) == pytest.approx(rec.position[0, k], abs=1e-12)


def test_the_scene_box_keeps_extents_above_the_minimum_and_raises_the_rest():
    from dmpmanifold.app import figures as F

    # a pour3d-like motion: 0.45 m along x, 1.5 cm in y, 6 cm in z
    t = np.linspace(0, 1, 50)
    p = np.column_stack([0.45 * t, 0.015 * np.sin(np.pi * t), 0.3 + 0.06 * t**2])
    box = F.scene_box(p, min_fraction=0.1, pad=0.0)
    widths = [box[f"{a}axis"]["range"][1] - box[f"{a}axis"]["range"][0] for a in "xyz"]
    assert widths == pytest.approx([0.45, 0.045, 0.06])  # y raised to 10 % of x; z has more of its own
    r = np.array([1.0, 0.1, 0.06 / 0.45])
    assert [box["aspectratio"][a] for a in "xyz"] == pytest.approx(r * F._SCENE_DIAGONAL / np.linalg.norm(r))
    # a motion at rest, NaN rows (breaks in a drawn line) ignored: a finite box around it
    rest = F.scene_box(np.array([[1.0, 2.0, 3.0], [np.nan, 0.0, 0.0], [1.0, 2.0, 3.0]]))
    for a, c in zip("xyz", (1.0, 2.0, 3.0)):
        lo, hi = rest[f"{a}axis"]["range"]
        assert lo < c < hi and np.isfinite([lo, hi]).all()


def test_the_throw_3d_view_holds_every_drawn_point(throw_model):
    from dmpmanifold.app import figures as F

    rec = P.plan_target(throw_model, _inside(throw_model))
    fig = F.throw_3d_figure(rec, P.mat_marks())
    scene = fig.layout.scene
    pts = F._scene_points(fig)
    for k, ax in enumerate((scene.xaxis, scene.yaxis, scene.zaxis)):
        assert ax.range[0] < np.nanmin(pts[:, k]) and np.nanmax(pts[:, k]) < ax.range[1]
    assert scene.camera.eye.x == -1.2 and scene.xaxis.title.text == "x [m]"


@pytest.mark.parametrize("host, url", [("127.0.0.1", "http://127.0.0.1:8765"), ("0.0.0.0", "http://0.0.0.0:8765"),
                                       ("::1", "http://[::1]:8765"), ("::", "http://[::]:8765"),
                                       ("localhost", "http://localhost:8765")])
def test_the_page_address_puts_an_ipv6_host_in_brackets(host, url):
    from dmpmanifold.app.server import page_url

    assert page_url(host, 8765) == url


@pytest.mark.parametrize("typed", ["::1", "[::1]"])
def test_dmpmanifold_app_prints_an_ipv6_address_a_browser_opens(fitted_throw_folder, monkeypatch, capsys, typed):
    # "[::1]" as the printed address writes it: before, it went to getaddrinfo and bind as typed
    # ("--host [::1]: Name or service not known")
    from dmpmanifold.app import server

    served, checked = [], []
    # a machine may have no IPv6
    monkeypatch.setattr(server, "check_port_free", lambda host, port: checked.append(host))
    monkeypatch.setattr(server, "serve", lambda loaded, host, port: served.append((host, port)))
    assert main(["app", "--model", str(fitted_throw_folder / "model"), "--host", typed, "--port", "8765"]) == 0
    assert checked == ["::1"] and served == [("::1", 8765)]
    assert "at http://[::1]:8765 (Ctrl-C stops)" in capsys.readouterr().err


def test_the_server_shows_no_traceback_in_the_browser():
    pytest.importorskip("streamlit")
    from streamlit import config
    from streamlit.elements import exception as st_exception
    from streamlit.proto.Exception_pb2 import Exception as ExceptionProto

    from dmpmanifold.app.server import streamlit_flags

    value = streamlit_flags("127.0.0.1", 8501)["client.showErrorDetails"]
    assert value in {o.value for o in config.ShowErrorDetailsConfigOptions}  # a value this Streamlit accepts
    # what Streamlit sends the browser of an uncaught exception under that value
    old = config.get_option("client.showErrorDetails")
    config.set_option("client.showErrorDetails", value)
    try:
        try:
            raise RuntimeError("/srv/secret/path.py went wrong")
        except RuntimeError as exc:
            proto = ExceptionProto()
            st_exception.marshall(proto, exc, apply_show_error_details=True)
    finally:
        config.set_option("client.showErrorDetails", old)
    assert not proto.stack_trace and "/srv/secret" not in proto.message


def test_suggests_nearest_tells_the_rounded_nearest_from_a_grid_point():
    near = {"r_m": 1.1285727570336475, "alpha_deg": 0.0, "h_m": 0.8999999999999999}
    base = dict(target={"r_m": 3.0, "alpha_deg": 0.0, "h_m": 0.9}, reason="r", message="m", nearest=near)
    assert P.Refusal(**base, suggestion=dict(near)).suggests_nearest
    assert P.Refusal(**base, suggestion=P.shown_target(near)).suggests_nearest
    assert not P.Refusal(**base, suggestion={"r_m": 1.14, "alpha_deg": 1.5, "h_m": 0.9}).suggests_nearest
    assert not P.Refusal(**base, suggestion=None).suggests_nearest
    assert not P.Refusal(**{**base, "nearest": {}}, suggestion={"r_m": 1.14, "alpha_deg": 1.5}).suggests_nearest


def test_a_target_name_the_model_does_not_take_is_refused_not_dropped(library_model):
    # the library's members give h themselves: adapt refuses --h-m, and plan_target planned
    # without the 0.9 m asked for and said nothing
    with pytest.raises(ValidationError, match=r"target: unknown parameter\(s\) \['h_m'\]; expected r_m, alpha_deg"):
        P.plan_target(library_model, {"r_m": 1.2, "alpha_deg": 0.0, "h_m": 0.9})
    with pytest.raises(ValidationError, match=r"unknown parameter\(s\) \['alpha'\]"):
        P.plan_target(library_model, {"r_m": 1.2, "alpha_deg": 0.0, "alpha": 10.0})
    assert isinstance(P.plan_target(library_model, {"r_m": 1.2, "alpha_deg": 0.0}), P.PlanRecord)
