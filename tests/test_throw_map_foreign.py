"""The throw's map (TaskMetaMap) with any scikit-learn regressor, a Pipeline included: fitted,
predicted, evaluated and planned with as the package's own maps, with TaskMap's checks and words;
save refuses it (model files are never pickles) and writes nothing."""

import numpy as np
import pytest
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import NotFittedError
from sklearn.linear_model import Ridge
from sklearn.neighbors import KNeighborsClassifier, KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures, StandardScaler
from sklearn.svm import SVR

from dmpmanifold.core.task import get_task
from dmpmanifold.core.task_map import TaskMap
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.evaluation import map_meta_errors
from dmpmanifold.tasks.throw.map import TaskMetaMap

INPUTS, OUTPUTS = ["r_m", "alpha_deg", "h_m"], ["R_m", "beta_deg"]


@pytest.fixture(scope="module")
def table():
    return simulate_dataset("factorial", "ballistic", q=4)[0]


def _targets(table, rows):
    t = table.iloc[rows]
    return t["r_m"].to_numpy(float), np.deg2rad(t["alpha_deg"].to_numpy(float)), t["h_m"].to_numpy(float)


@pytest.mark.parametrize("make", [lambda: make_pipeline(StandardScaler(), KNeighborsRegressor(n_neighbors=3)),
                                  lambda: make_pipeline(StandardScaler(), PolynomialFeatures(2), Ridge(alpha=1e-6))],
                         ids=["scaler+knn", "scaler+poly+ridge"])
def test_pipeline_fits_predicts_and_plans_like_the_same_pipeline_by_hand(table, make):
    given = make()
    model = TaskMetaMap(given).fit(table)
    assert (model.inputs, model.outputs) == (tuple(INPUTS), tuple(OUTPUTS))
    ref = make().fit(table[INPUTS].to_numpy(float), table[OUTPUTS].to_numpy(float))
    # the instance passed holds settings only (sklearn's clone), never the fitted state
    assert model.estimator is given and model.estimator_ is not given
    assert not hasattr(given.steps[-1][1], "n_features_in_")

    rows = [5, 20, 37, 50]
    r, a, h = _targets(table, rows)
    want = ref.predict(np.column_stack([r, np.rad2deg(a), h]))  # (4, 2): R_m, beta_deg
    pred = model.predict_table(table.iloc[rows])
    np.testing.assert_allclose(pred[OUTPUTS].to_numpy(), want, rtol=0, atol=1e-12)
    assert pred["in_support"].tolist() == [True] * 4
    R, beta, h_out, inside = model.predict_meta(r, a, h)
    np.testing.assert_allclose(R, want[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(beta, np.deg2rad(want[:, 1]), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(h_out, h)
    assert inside.tolist() == [True] * 4
    # a target beyond the training range is flagged, as for the package's own maps
    assert model.predict_meta(5.0, 0.1, 1.0)[3].tolist() == [False]

    adapter = Adapter(model)
    batch = adapter.plan_many(r, a, h, on_refusal="flag")
    np.testing.assert_allclose(batch.R_m, want[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(batch.beta_rad, np.deg2rad(want[:, 1]), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(batch.h_m, h)
    plan = adapter.plan(float(r[0]), float(a[0]), float(h[0]), allow_extrapolation=True)  # the one-target path
    np.testing.assert_allclose([plan.R_m, plan.beta_rad, plan.h_m], [want[0, 0], np.deg2rad(want[0, 1]), h[0]],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(plan.weights, batch.weights[0], rtol=0, atol=1e-9)
    # refined, the plan lands on the target (the map's endpoint is Newton's start)
    h_mid = float(np.sort(table["h_m"].unique())[2])  # a target well inside the data's hull
    refined = adapter.plan(1.2, 0.1, h_mid, refine=2)
    assert abs(refined.predicted_r_m - 1.2) < 1e-3 and abs(refined.predicted_alpha_rad - 0.1) < 1e-3
    errors = map_meta_errors(model, table)
    np.testing.assert_allclose(errors["R_m"]["mae"], np.mean(np.abs(ref.predict(table[INPUTS].to_numpy(float))[:, 0]
                                                                  - table["R_m"].to_numpy())), rtol=1e-12)


def test_refit_takes_a_fresh_clone_and_custom_columns_work(table):
    model = TaskMetaMap(make_pipeline(StandardScaler(), Ridge()), ["r_m", "alpha_deg"], ["R_m", "beta_deg", "h_m"])
    first = model.fit(table).estimator_
    assert model.fit(table.iloc[:40]).estimator_ is not first
    ref = make_pipeline(StandardScaler(), Ridge()).fit(table.iloc[:40][["r_m", "alpha_deg"]].to_numpy(float),
                                                       table.iloc[:40][["R_m", "beta_deg", "h_m"]].to_numpy(float))
    R, beta, h, _ = model.predict_meta(1.1, 0.05)
    np.testing.assert_allclose([R[0], np.rad2deg(beta[0]), h[0]], ref.predict([[1.1, np.rad2deg(0.05)]])[0],
                               rtol=0, atol=1e-12)


class _NoParams:
    def fit(self, X, y):
        return self

    def predict(self, X):
        return np.zeros((len(X), 2))


class _OneColumn(RegressorMixin, BaseEstimator):
    def fit(self, X, y):
        return self

    def predict(self, X):
        return np.zeros(len(X))


@pytest.mark.parametrize("est, match", [
    (Ridge, r"^estimator must be an estimator instance, got the class Ridge; pass Ridge\(\)"),
    (StandardScaler(), r"^estimator must be a method name \(kernel, .*\) or a scikit-learn regressor with fit and "
                       r"predict, got StandardScaler$"),
    (_NoParams(), r"^estimator _NoParams cannot be cloned by sklearn.base.clone"),
    (KNeighborsClassifier(), r"^estimator KNeighborsClassifier is a classifier; .* needs a regressor$"),
])
def test_what_is_no_map_is_refused_by_name_at_construction_in_taskmap_words(table, est, match):
    with pytest.raises(ValidationError, match=match) as throw_err:
        TaskMetaMap(est)
    with pytest.raises(ValidationError) as task_err:  # the same check: the same words
        TaskMap(get_task("throw"), est).fit(table)
    assert str(throw_err.value) == str(task_err.value)


@pytest.mark.parametrize("est, match", [
    (make_pipeline(StandardScaler(), SVR()), r"^estimator Pipeline\(StandardScaler, SVR\) could not be fitted on the "
                                             r"2 meta parameters \['R_m', 'beta_deg'\] .*MultiOutputRegressor$"),
    (_OneColumn(), r"^estimator _OneColumn predicts an array of shape \(64,\) for 64 rows; the map needs \(64, 2\)"),
])
def test_what_fits_wrongly_is_refused_by_name_at_fit(table, est, match):
    with pytest.raises(ValidationError, match=match):
        TaskMetaMap(est).fit(table)


def test_save_refuses_a_pipeline_and_writes_nothing(table, tmp_path):
    model = TaskMetaMap(make_pipeline(StandardScaler(), KNeighborsRegressor()))
    with pytest.raises(NotFittedError, match="not fitted"):
        model.predict_meta(1.1, 0.0, 1.0)
    with pytest.raises(NotFittedError, match="not fitted"):
        model.save(tmp_path / "unfitted")
    model.fit(table)
    words = (r"^cannot save this TaskMetaMap: its estimator Pipeline\(StandardScaler, KNeighborsRegressor\) has no "
             r"file form but a pickle, and model files are JSON \+ npz only; .*'kernel'.*'knn'")
    with pytest.raises(ValidationError, match=words):
        model.save(tmp_path / "map")
    with pytest.raises(ValidationError, match=words):
        Adapter(model).save(tmp_path / "adapter")
    assert list(tmp_path.iterdir()) == []
    # the package's own maps still save and load (the refusal is for the foreign ones only)
    own = TaskMetaMap("knn").fit(table)
    back = TaskMetaMap.load(own.save(tmp_path / "own"))
    np.testing.assert_array_equal(back.predict_meta(1.1, 0.0, 1.0)[0], own.predict_meta(1.1, 0.0, 1.0)[0])
