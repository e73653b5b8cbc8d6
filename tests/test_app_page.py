"""The page script itself, run headless by Streamlit's own test runner (no browser): every kind
of model draws its plan, a typed target outside the support shows the reason, and the
suggestion's button plans it. The browser test (test_app_browser.py) covers clicks and WebGL."""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.app import planning as P, server

pytest.importorskip("streamlit")  # the test extra installs it; without it test_app_planning says what to install
from streamlit.testing.v1 import AppTest  # noqa: E402


@pytest.fixture(autouse=True)
def _keep_main_module():
    """Streamlit's runner installs the page as ``sys.modules["__main__"]`` and leaves it there;
    a later test that spawns processes (Dask's LocalCluster) would then run the page in every
    child. Put the real one back."""
    import sys

    main = sys.modules["__main__"]
    yield
    sys.modules["__main__"] = main


@pytest.fixture(scope="module")
def models(fitted_throw_folder, tmp_path_factory):
    from dmpmanifold.core.task import get_task
    from dmpmanifold.core.task_map import TaskMap
    from dmpmanifold.tasks.strike.data import simulate_strike_dataset
    from dmpmanifold.tasks.throw.members import throw_library

    d = tmp_path_factory.mktemp("app_page")
    throw_library("ballistic", q=4, members=("far_c0", "near_l36")).save(d / "lib")
    TaskMap(get_task("strike"), "kernel").fit(simulate_strike_dataset("factorial", q=(7, 3))).save(d / "strike")
    loaded = [P.load_model(fitted_throw_folder / "model"), P.load_model(d / "lib"), P.load_model(d / "strike")]
    server.set_models(loaded)
    yield loaded
    server.set_models([])


def _run(index: int, models) -> AppTest:
    at = AppTest.from_file(str(server.PAGE), default_timeout=120)
    at.session_state["task"] = index  # the selector holds the model's place, not its label
    at.run()
    assert not at.exception, at.exception
    return at


def _metrics(at: AppTest) -> dict[str, str]:
    return {m.label: m.value for m in at.metric}


@pytest.mark.parametrize("index", [0, 1, 2])
def test_every_kind_of_model_draws_its_plan(models, index):
    model = models[index]
    at = _run(index, models)
    rec = P.plan_target(model, model.default_target)
    shown = _metrics(at)
    for k, v in rec.meta.items():
        assert shown[k] == f"{v:.4f}"
    assert [n.label for n in at.number_input] == [
        {"r_m": "target r [m]", "alpha_deg": "target alpha [deg]", "h_m": "endpoint height h [m]"}.get(n, n)
        for n in model.target_names]
    if model.kind == "library":
        assert any(rec.member in s.value for s in at.success)
    assert not at.error


def test_a_typed_target_outside_is_refused_and_the_suggestion_plans(models):
    at = _run(0, models)
    model = models[0]
    at.number_input[0].set_value(3.0).run()  # r 3 m: outside the training range
    assert at.error and "outside the training range" in at.error[0].value
    expected = P.plan_target(model, {**model.default_target, "r_m": 3.0})
    # the caption's nearest target, read back from its text as a user types it, is the
    # adapter's own (not cut to a few digits)
    caption = next(c.value for c in at.caption if c.value.startswith("nearest supported target"))
    typed = dict(kv.split(" = ") for kv in caption.split(": ", 1)[1].split(" (member")[0].split(", "))
    assert {k: float(v) for k, v in typed.items()} == {k: float(v) for k, v in expected.nearest.items()}
    button = at.button(key="nearest")
    assert button.label.startswith("plan the nearest target that plans")
    button.click().run()
    assert not at.error
    assert at.number_input[0].value == pytest.approx(expected.suggestion["r_m"])
    shown = _metrics(at)
    again = P.plan_target(model, expected.suggestion)
    assert shown["R_m"] == f"{again.meta['R_m']:.4f}"


def test_the_address_opens_a_task_at_a_target(models):
    at = AppTest.from_file(str(server.PAGE), default_timeout=120)
    at.query_params["task"] = "1"
    at.query_params["r_m"] = "1.3"
    at.query_params["alpha_deg"] = "10"
    at.run()
    assert at.selectbox(key="task").value == 1 and at.selectbox(key="task").options[1] == models[1].label
    assert [n.value for n in at.number_input] == [1.3, 10.0]
    rec = P.plan_target(models[1], {"r_m": 1.3, "alpha_deg": 10.0})
    assert isinstance(rec, P.PlanRecord) and any(rec.member in s.value for s in at.success)
    assert np.isfinite(rec.predicted["r_m"])


@pytest.fixture()
def serving():
    """Serve other models for one test, then the module's again. The page's caches are keyed
    by a model's place (a server's models never change): emptied on each change."""
    import streamlit as st

    before = list(server._MODELS)  # not server.models(): that would train the built-in models
    st.cache_resource.clear()
    yield server.set_models
    server.set_models(before)
    st.cache_resource.clear()


@pytest.fixture(scope="module")
def same_named_folders(fitted_throw_folder, tmp_path_factory) -> list:
    """``a/model`` (the kernel map) and ``b/model`` (a linear map) of the same data: the
    README's ``--out model`` twice."""
    from dmpmanifold.cli import main

    d = tmp_path_factory.mktemp("same_name")
    data = str(fitted_throw_folder / "train.csv")
    assert main(["fit", "--method", "kernel", "--data", data, "--out", str(d / "a" / "model")]) == 0
    assert main(["fit", "--method", "linear", "--data", data, "--out", str(d / "b" / "model")]) == 0
    return [d / "a" / "model", d / "b" / "model"]


def test_two_folders_of_one_name_are_told_apart_and_each_plans_with_its_own_model(same_named_folders, serving):
    loaded = P.load_models(same_named_folders)
    assert loaded[0].label.startswith("a/model: ") and loaded[1].label.startswith("b/model: ")
    serving(loaded)
    at = AppTest.from_file(str(server.PAGE), default_timeout=120)
    at.run()
    assert at.selectbox(key="task").options == [m.label for m in loaded]
    at.selectbox(key="task").select_index(1).run()
    assert not at.exception and not at.error
    assert at.sidebar.caption[0].value == f"model: {loaded[1].source}"
    own = P.plan_target(loaded[1], loaded[1].default_target)
    other = P.plan_target(loaded[0], loaded[1].default_target)
    assert isinstance(own, P.PlanRecord) and own.meta != getattr(other, "meta", None)  # the two maps differ here
    shown = _metrics(at)
    for k, v in own.meta.items():  # the linear map's plan, not the kernel map's
        assert shown[k] == f"{v:.4f}"


@pytest.fixture(scope="module")
def centre_refused_folder(tmp_path_factory):
    """A map without the endpoint height whose centre target misses the landing tolerance
    (fitted on the q = 4 factorial: its plan of the centre lands 2.1 % long)."""
    from dmpmanifold.cli import main

    d = tmp_path_factory.mktemp("centre_refused")
    assert main(["dataset", "--flight", "ballistic", "--design", "factorial", "--q", "4", "--member", "single",
                 "--out", str(d / "single.csv")]) == 0
    assert main(["fit", "--data", str(d / "single.csv"), "--inputs", "r_m,alpha_deg",
                 "--outputs", "R_m,beta_deg,h_m", "--out", str(d / "map2d")]) == 0
    return d / "map2d"


def test_the_page_opens_on_a_target_that_plans_when_the_centre_is_refused(centre_refused_folder, serving):
    model = P.load_model(centre_refused_folder)
    s = model.adapter.support
    centre = {n: float(v) for n, v in zip(model.target_names, 0.5 * (s.low + s.high))}
    assert isinstance(P.plan_target(model, centre), P.Refusal)  # what the page opened on before
    serving([model])
    at = AppTest.from_file(str(server.PAGE), default_timeout=120)
    at.run()
    assert not at.exception and not at.error
    assert [n.value for n in at.number_input] == [model.default_target[n] for n in model.target_names]
    rec = P.plan_target(model, model.default_target)
    assert isinstance(rec, P.PlanRecord)
    shown = _metrics(at)
    for k, v in rec.meta.items():
        assert shown[k] == f"{v:.4f}"


@pytest.mark.parametrize("task", ["-1", "-3", "3", "99", "x"])
def test_a_task_number_outside_the_selector_opens_the_first_task(models, task):
    at = AppTest.from_file(str(server.PAGE), default_timeout=120)
    at.query_params["task"] = task
    at.run()
    assert not at.exception
    assert at.selectbox(key="task").value == 0  # -1 is no task number (not Python's "last one")


def test_a_huge_typed_height_reads_short_and_the_floor_grids_kept_are_bounded(models):
    from streamlit.runtime.caching.cache_resource_api import _resource_caches

    assert models[0].takes_height
    at = AppTest.from_file(str(server.PAGE), default_timeout=120)
    at.query_params["h_m"] = "1e300"
    at.run()
    assert not at.exception
    floor = [c.value for c in at.caption if c.value.startswith("shaded: supported targets")]
    assert len(floor) == 1 and floor[0].endswith(", at h = 1e+300 m") and len(floor[0]) < 150
    # the page's grid cache (Streamlit's registry; "global" caches are filed under None)
    grids = [c for c in _resource_caches._function_caches.get(None, {}).values() if c.display_name.endswith("._grid")]
    assert len(grids) == 1
    bound = grids[0].max_entries
    one = P.support_grid(models[0], h_m=1e300)
    grid_bytes = sum(a.nbytes for a in (one.x_m, one.y_m, one.r_m, one.alpha_deg, one.supported))
    assert bound < float("inf") and bound * grid_bytes < 32e6  # every typed height no longer stays for good


def test_only_a_model_with_a_floor_says_to_click_it(models):
    for index in range(3):
        text = " ".join(m.value for m in _run(index, models).sidebar.markdown)
        assert ("Click the floor" in text) == models[index].on_floor
        if not models[index].on_floor:
            assert "alpha = atan2" not in text and "Type the target" in text


@pytest.mark.parametrize("value", ["nan", "1e400", "abc"])
def test_an_address_value_that_is_no_finite_number_is_named_and_the_default_opens(models, value):
    # ?r_m=nan put a NaN in the input: the browser showed an empty box ("-NaN cannot be parsed")
    # and the page opened on "must be finite" with no floor; ?r_m=abc was dropped without a word
    at = AppTest.from_file(str(server.PAGE), default_timeout=120)
    at.query_params["r_m"] = value
    at.run()
    assert not at.exception and not at.error
    assert at.number_input[0].value == models[0].default_target["r_m"]
    notes = [w.value for w in at.sidebar.warning]
    assert len(notes) == 1 and f"r_m='{value}' is not a finite number" in notes[0]


def test_an_address_name_that_is_no_parameter_of_the_task_is_named(models):
    at = AppTest.from_file(str(server.PAGE), default_timeout=120)
    at.query_params["task"] = "7"
    at.query_params["r"] = "1.3"  # r_m misspelt
    at.run()
    assert not at.exception and at.selectbox(key="task").value == 0
    notes = " ".join(w.value for w in at.sidebar.warning)
    assert "task=7 names no task (0 .. 2)" in notes and "'r' is not a parameter of this task" in notes


def test_a_malformed_typed_target_is_said_and_the_floor_stays_to_click(models):
    at = _run(0, models)
    at.number_input[0].set_value(0.0).run()  # r 0: the adapter's ValidationError, not a refusal
    assert not at.exception
    assert [e.value for e in at.error] == ["r_m must be > 0 m (a landing radius from the base axis): got 0 m"]
    # the floor is still drawn (before, the page stopped above it: no click could set a target)
    assert any(c.value.startswith("shaded: supported targets") for c in at.caption)
    assert not at.metric  # and no plan


def test_a_task_chosen_again_keeps_its_typed_target(models):
    at = _run(0, models)
    at.number_input[0].set_value(1.2).run()
    at.selectbox(key="task").select_index(2).run()  # another task: the throw's inputs are not drawn
    assert not at.exception
    at.selectbox(key="task").select_index(0).run()
    assert not at.exception
    # before, Streamlit had deleted the inputs' state with the widgets: the default came back
    assert at.number_input[0].value == 1.2
    rec = P.plan_target(models[0], {**models[0].default_target, "r_m": 1.2})
    shown = _metrics(at)
    if isinstance(rec, P.PlanRecord):
        assert shown["R_m"] == f"{rec.meta['R_m']:.4f}"
    else:
        assert at.error and rec.reason[:40] in at.error[0].value


def test_the_boxes_show_the_suggested_target_as_it_is_planned(models):
    # a suggestion (like a click) is a floor grid point to 0.1 mm and 0.001 deg; the boxes showed
    # 1 mm and 0.01 deg, so the target on screen was not the one planned and downloaded
    at = _run(0, models)
    at.number_input[0].set_value(3.0).run()
    at.button(key="nearest").click().run()
    assert not at.error
    boxes = {box.label: box for box in at.number_input}
    for label in ("target r [m]", "target alpha [deg]"):
        box = boxes[label]
        assert float(box.proto.format % box.value) == box.value, (label, box.proto.format, box.value)


def test_a_suggestion_that_is_the_nearest_rounded_is_not_called_a_grid_point(models):
    # r 3 m: the adapter's nearest (a training target) plans, and the button plans it as the
    # boxes show it (r to 0.1 mm); the page said that nearest was refused at the edge of the
    # data and that the button planned a shaded grid point instead
    for index, r_m in ((0, 3.0), (1, 3.0)):
        at = _run(index, models)
        at.number_input[0].set_value(r_m).run()
        expected = P.plan_target(models[index], {**models[index].default_target, "r_m": r_m})
        assert isinstance(expected, P.Refusal) and expected.suggestion
        assert isinstance(P.plan_target(models[index], expected.nearest), P.PlanRecord)
        assert at.button(key="nearest")
        assert not [c.value for c in at.caption if "itself refused" in c.value]


@pytest.mark.parametrize("index", [0, 1, 2])
def test_the_opening_boxes_show_the_target_planned(models, index):
    # the opening target (the centre of the training range, e.g. d 1.306878 m) was planned at
    # full precision while the boxes showed it to their decimals (1.307): `adapt` given the
    # numbers shown planned other meta parameters than the page showed (4th decimal)
    at = _run(index, models)
    shown = {name: float(box.proto.format % box.value) for name, box in zip(models[index].target_names, at.number_input)}
    assert shown == {name: box.value for name, box in zip(models[index].target_names, at.number_input)}
    again = P.plan_target(models[index], shown)  # what adapt plans for the numbers read off the page
    metrics = _metrics(at)
    for k, v in again.meta.items():
        assert metrics[k] == f"{v:.4f}"


def test_the_suggestion_button_names_the_numbers_it_plans(models):
    # the label read 'r_m = 1.129, ..., h_m = 0.9' (4 significant digits) for a button planning r 1.1286 m
    at = _run(0, models)
    at.number_input[0].set_value(3.0).run()
    expected = P.plan_target(models[0], {**models[0].default_target, "r_m": 3.0})
    label = at.button(key="nearest").label.split(": ", 1)[1]
    named = {k: float(v) for k, v in (kv.split(" = ") for kv in label.split(", "))}
    assert named == expected.suggestion
