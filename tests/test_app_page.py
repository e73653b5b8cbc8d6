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
    at.session_state["task"] = models[index].label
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
    assert at.selectbox(key="task").value == models[1].label
    assert [n.value for n in at.number_input] == [1.3, 10.0]
    rec = P.plan_target(models[1], {"r_m": 1.3, "alpha_deg": 10.0})
    assert isinstance(rec, P.PlanRecord) and any(rec.member in s.value for s in at.success)
    assert np.isfinite(rec.predicted["r_m"])
