"""A task's map with any scikit-learn regressor, a Pipeline included: fit, predict and plan as
with the package's own maps; save refuses it (model files are never pickles) and writes nothing."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.linear_model import Ridge
from sklearn.multioutput import MultiOutputRegressor
from sklearn.neighbors import KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures, StandardScaler
from sklearn.svm import SVR

from dmpmanifold.core import TaskAdapter, TaskLibrary, TaskMap, load_task
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.strike import StrikeTask, simulate_strike_dataset

REACH = Path(__file__).resolve().parent.parent / "examples" / "reach2d"


@pytest.fixture(scope="module")
def reach():
    return load_task(REACH / "task.toml"), pd.read_csv(REACH / "measured.csv")


def _rows(task, table):
    return task.task_space.check(table, "t"), task.meta_space.check(table, "t")


@pytest.mark.parametrize("make", [lambda: make_pipeline(StandardScaler(), KNeighborsRegressor(n_neighbors=3)),
                                  lambda: make_pipeline(PolynomialFeatures(2), Ridge(alpha=1e-3))],
                         ids=["scaler+knn", "poly+ridge"])
def test_pipeline_fits_predicts_and_plans_like_the_same_pipeline_by_hand(reach, make):
    task, table = reach
    given = make()
    model = TaskMap(task, given).fit(table)
    X, Y = _rows(task, table)
    ref = make().fit(X, Y)  # what the map must be: the pipeline fitted on the task -> meta rows
    # the instance passed holds settings only (sklearn's clone), never the fitted state
    assert model.estimator_ is not given
    assert not hasattr(given.steps[-1][1], "n_features_in_")
    assert model.estimator_.get_params(deep=False).keys() == given.get_params(deep=False).keys()
    q = np.array([[1.3, 25.0], [1.0, 15.0], [1.6, 40.0]])
    np.testing.assert_allclose(model.predict(q), ref.predict(q), rtol=0, atol=1e-12)
    meta = model.predict_meta(d_m=1.3, phi_deg=25.0)
    assert list(meta) == ["goal_x_m", "goal_y_m"]
    np.testing.assert_allclose(list(meta.values()), ref.predict(q[:1])[0], atol=1e-12)
    plan = TaskAdapter(model).plan(d_m=1.3, phi_deg=25.0)
    np.testing.assert_allclose(list(plan.meta.values()), ref.predict(q[:1])[0], atol=1e-12)
    # the motion ends at the predicted goal (the "goal" landmark rule), to the DMP's settling error
    np.testing.assert_allclose(plan.motion.position[-1], ref.predict(q[:1])[0], atol=5e-3)


def test_pipeline_plans_with_refine_on_the_strike_task():
    task = StrikeTask()
    table = simulate_strike_dataset("factorial", q=7, task=task)
    model = TaskMap(task, make_pipeline(StandardScaler(), PolynomialFeatures(3), Ridge(alpha=1e-6))).fit(table)
    plan = TaskAdapter(model).plan(d_m=1.3, phi_deg=5.0, refine=2)
    d, phi = plan.predicted["d_m"], plan.predicted["phi_deg"]
    assert abs(d - 1.3) / 1.3 < 1e-3 and abs(phi - 5.0) < 0.05


def test_plain_regressor_and_multioutput_wrapper_work(reach):
    task, table = reach
    X, Y = _rows(task, table)
    q = np.array([[1.2, 30.0]])
    np.testing.assert_allclose(TaskMap(task, Ridge()).fit(table).predict(q), Ridge().fit(X, Y).predict(q))
    wrapped = MultiOutputRegressor(make_pipeline(StandardScaler(), SVR(C=10.0)))
    ref = MultiOutputRegressor(make_pipeline(StandardScaler(), SVR(C=10.0))).fit(X, Y)
    np.testing.assert_allclose(TaskMap(task, wrapped).fit(table).predict(q), ref.predict(q), atol=1e-12)


def test_single_output_regressor_on_two_meta_parameters_names_the_wrapper(reach):
    task, table = reach
    with pytest.raises(ValidationError, match=r"estimator Pipeline\(StandardScaler, SVR\) could not be fitted on the 2 "
                                              r"meta parameters \['goal_x_m', 'goal_y_m'\].*MultiOutputRegressor"):
        TaskMap(task, make_pipeline(StandardScaler(), SVR())).fit(table)


class _OneColumn(RegressorMixin, BaseEstimator):
    """Predicts one column whatever it was fitted on (a map that would be misread)."""

    def fit(self, X, y):
        self.n_features_in_ = X.shape[1]
        return self

    def predict(self, X):
        return np.zeros(len(X))


class _NoParams:
    def fit(self, X, y):
        return self

    def predict(self, X):
        return np.zeros((len(X), 2))


@pytest.mark.parametrize("est, match", [
    (_OneColumn(), r"estimator _OneColumn predicts an array of shape \(\d+,\) for \d+ rows; the map needs \(\d+, 2\)"),
    (_NoParams(), r"estimator _NoParams cannot be cloned by sklearn.base.clone"),
    (Ridge, r"estimator must be an estimator instance, got the class Ridge; pass Ridge\(\)"),
    (StandardScaler(), r"a scikit-learn regressor with fit and predict, got StandardScaler"),
    (KNeighborsRegressor(), None),
])
def test_what_is_no_map_is_refused_by_name(reach, est, match):
    task, table = reach
    if match is None:  # a bare KNeighborsRegressor is a map like any other
        assert TaskMap(task, est).fit(table).predict([[1.3, 25.0]]).shape == (1, 2)
        return
    with pytest.raises(ValidationError, match=match):
        TaskMap(task, est).fit(table)


def test_classifier_is_refused(reach):
    from sklearn.neighbors import KNeighborsClassifier
    task, table = reach
    with pytest.raises(ValidationError, match=r"estimator KNeighborsClassifier is a classifier; .* needs a regressor"):
        TaskMap(task, KNeighborsClassifier()).fit(table)


def test_save_refuses_a_pipeline_and_writes_nothing(reach, tmp_path):
    task, table = reach
    model = TaskMap(task, make_pipeline(StandardScaler(), KNeighborsRegressor())).fit(table)
    out = tmp_path / "model"
    with pytest.raises(ValidationError, match=r"^cannot save this TaskMap: its estimator Pipeline\(StandardScaler, "
                                              r"KNeighborsRegressor\) has no file form but a pickle, .*JSON \+ npz.*"
                                              r"'kernel'.*'knn'"):
        model.save(out)
    assert not out.exists() and list(tmp_path.iterdir()) == []
    # the package's own maps still save and load (the refusal is for the foreign ones only)
    own = TaskMap(task, "knn").fit(table)
    back = TaskMap.load(own.save(out))
    np.testing.assert_array_equal(back.predict([[1.3, 25.0]]), own.predict([[1.3, 25.0]]))


def test_library_of_pipelines_fits_and_refuses_save_leaving_no_folder(reach, tmp_path):
    task, table = reach
    lib = TaskLibrary({"a": task, "b": task}, estimator=make_pipeline(StandardScaler(), Ridge())).fit(
        {"a": table, "b": table})
    assert lib.maps_["a"].estimator_ is not lib.maps_["b"].estimator_
    with pytest.raises(ValidationError, match=r"cannot save this TaskMap: its estimator Pipeline\(StandardScaler, Ridge\)"):
        lib.save(tmp_path / "lib")
    assert not (tmp_path / "lib").exists()
