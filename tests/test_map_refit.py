"""A map loaded from disk keeps its hyper-parameters and can be refitted (scikit-learn's
convention): ``fit`` on a loaded TaskMap or TaskMetaMap refits with the saved settings, and
``sklearn.base.clone`` of one gives an unfitted map with them; for the kernel and network maps."""

import json

import numpy as np
import pytest
from sklearn.base import clone

from dmpmanifold.core.task import get_task
from dmpmanifold.core.task_map import TaskMap
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap


def _tiny_network():
    from dmpmanifold.estimators.dnn import DNNEstimator
    return DNNEstimator(hidden_layers=1, neurons=4, learning_rates=0.01, max_epochs=3, patience=2)


# how each kind of map is made: "kernel" by its method name (the default map), the network by a
# tiny grid so that it trains in a moment
MAKERS = {"kernel": lambda: "kernel", "network": _tiny_network}


@pytest.fixture(scope="module")
def table():
    return simulate_dataset("factorial", "ballistic", q=4)[0]


def _settings(est):
    """An estimator's hyper-parameters as a model file holds them (tuples as lists)."""
    return json.loads(json.dumps(est.get_params(deep=False), default=str))


Q = np.array([[1.1, 3.0], [0.9, -12.0]])  # task parameters r_m, alpha_deg of the throw task


def _loaded_task_map(table, tmp_path, kind):
    first = TaskMap(get_task("throw"), MAKERS[kind](), random_state=3).fit(table)
    loaded = TaskMap.load(first.save(tmp_path / "map"))
    np.testing.assert_array_equal(loaded.predict(Q), first.predict(Q))
    return first, loaded


@pytest.mark.parametrize("kind", list(MAKERS))
def test_a_loaded_task_map_refits_with_its_saved_settings(table, tmp_path, kind):
    first, loaded = _loaded_task_map(table, tmp_path, kind)
    half = table.iloc[::2]
    fresh = TaskMap(first.task, MAKERS[kind](), random_state=3).fit(half)  # what the refit must be
    assert loaded.fit(half) is loaded
    np.testing.assert_allclose(loaded.predict(Q), fresh.predict(Q), rtol=0, atol=1e-12)
    assert len(loaded.train_inputs_) == len(half)
    # the refitted map saves and loads again
    again = TaskMap.load(loaded.save(tmp_path / "again"))
    np.testing.assert_array_equal(again.predict(Q), loaded.predict(Q))


@pytest.mark.parametrize("kind", list(MAKERS))
def test_a_loaded_task_map_clones_to_an_unfitted_map_with_its_saved_settings(table, tmp_path, kind):
    first, loaded = _loaded_task_map(table, tmp_path, kind)
    cloned = clone(loaded)
    assert type(cloned) is TaskMap and not hasattr(cloned, "estimator_")  # unfitted
    assert cloned.task is loaded.task and cloned.random_state == 3
    assert not hasattr(cloned.estimator, "n_features_in_")
    assert _settings(cloned.estimator) == _settings(first.estimator_)
    np.testing.assert_array_equal(loaded.predict(Q), first.predict(Q))  # the loaded map is left as it was
    half = table.iloc[::2]
    fresh = TaskMap(first.task, MAKERS[kind](), random_state=3).fit(half)
    np.testing.assert_allclose(cloned.fit(half).predict(Q), fresh.predict(Q), rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", list(MAKERS))
def test_a_loaded_throw_map_refits_and_clones_with_its_saved_settings(table, tmp_path, kind):
    make = MAKERS[kind]
    first = TaskMetaMap(make()).fit(table)
    loaded = TaskMetaMap.load(first.save(tmp_path / "map"))
    target = (np.array([1.1, 0.95]), np.deg2rad([3.0, -12.0]), np.array([0.9, 1.0]))
    target = target if "h_m" in first.inputs else target[:2]

    cloned = clone(loaded)
    assert type(cloned) is TaskMetaMap
    assert (cloned.inputs, cloned.outputs, cloned.method) == (loaded.inputs, loaded.outputs, loaded.method)
    assert cloned.estimator is not loaded.estimator and not hasattr(cloned.estimator, "n_features_in_")
    assert cloned.training_inputs is None  # unfitted
    assert _settings(cloned.estimator) == _settings(first.estimator)
    np.testing.assert_array_equal(loaded.predict_meta(*target)[0], first.predict_meta(*target)[0])

    half = table.iloc[::2]
    fresh = TaskMetaMap(make()).fit(half)
    assert loaded.fit(half) is loaded
    for got, want in zip(loaded.predict_meta(*target), fresh.predict_meta(*target)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cloned.fit(half).predict_meta(*target)[0], fresh.predict_meta(*target)[0],
                               rtol=0, atol=1e-12)
    assert loaded.training_inputs.shape[0] == len(half)


def test_settings_are_read_and_set_as_scikit_learn_names_them(table):
    task = get_task("throw")
    tm = TaskMap(task, _tiny_network())
    assert tm.get_params()["estimator__max_epochs"] == 3
    tm.set_params(estimator__max_epochs=2, random_state=5)
    assert (tm.estimator.max_epochs, tm.random_state) == (2, 5)
    with pytest.raises(ValidationError, match=r"TaskMap has no setting 'sigma'"):
        tm.set_params(sigma=1.0)
    with pytest.raises(ValidationError, match=r"estimator 'kernel' has no settings of its own"):
        TaskMap(task).set_params(estimator__ridge=1e-6)
    assert clone(TaskMap(task)).estimator == "kernel"

    m = TaskMetaMap("knn")
    m.set_params(estimator__n_neighbors=2)
    assert m.get_params()["estimator__n_neighbors"] == 2 == clone(m).estimator.n_neighbors
    with pytest.raises(ValidationError, match=r"columns \['R_m'\] cannot be both inputs and outputs"):
        m.set_params(inputs=["r_m", "R_m"])
    assert m.inputs == ("r_m", "alpha_deg", "h_m")  # a refused call changes nothing


def test_a_refused_set_params_leaves_the_task_map_as_it_was():
    task = get_task("throw")
    tm = TaskMap(task)
    # the nested setting is refused (an estimator given by name has none): the seed set in the
    # same call must not stay set (it did, set before the nested one was looked at)
    with pytest.raises(ValidationError, match=r"has no settings of its own"):
        tm.set_params(random_state=5, estimator__ridge=1e-6)
    assert (tm.random_state, tm.estimator) == (0, "kernel")
    with pytest.raises(ValidationError, match=r"task must be a Task"):
        tm.set_params(random_state=7, task="throw")
    assert tm.random_state == 0 and tm.task is task
