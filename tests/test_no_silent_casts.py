"""Inputs that NumPy or scikit-learn would cast are refused, naming the argument.

* The vectorised tolerance check (``TaskAdapter.outcomes_within_tolerance``) and
  ``LibraryAdapter.supports`` check their targets as ``plan`` checks one
  (:meth:`ParameterSpace.rows <dmpmanifold.core.spaces.ParameterSpace.rows>`): ``np.asarray(X, float)`` made True 1.0 and
  ``"0.5"`` 0.5, and a task without a tolerance answered True for any shape.
* The maps' ``fit``/``predict`` (kernel, network, baselines) refuse booleans and strings
  before scikit-learn's ``check_array``, which casts them
  (:func:`~dmpmanifold._validation.refuse_casts`); ``check_estimator`` still passes
  (tests/test_kernel.py, tests/test_dnn.py, tests/test_baselines.py).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from dmpmanifold._validation import refuse_casts
from dmpmanifold.core.adapter import TaskAdapter
from dmpmanifold.core.library import LibraryAdapter, TaskLibrary
from dmpmanifold.core.task import OutcomeTolerance
from dmpmanifold.core.task_map import TaskMap
from dmpmanifold.errors import ValidationError
from dmpmanifold.estimators.baselines import KNNBaseline, LinearExtrapolationBaseline
from dmpmanifold.estimators.dnn import DNNEstimator
from dmpmanifold.estimators.kernel import KernelEstimator
from toy_tasks import WarpedReach


# ----------------------------------------------------------------------------- adapter
class Reach(WarpedReach):
    name = "toy_cast_reach"


class StrictReach(Reach):
    name = "toy_cast_reach_strict"
    outcome_tolerance = OutcomeTolerance(absolute={"x_m": 0.01}, relative={"y_m": 0.05})


def _table(n: int = 7) -> pd.DataFrame:
    task = Reach()
    gx, gy = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    meta = np.column_stack([gx.ravel(), gy.ravel()])
    out = np.array([task.forward(m) for m in meta])
    return pd.DataFrame({"gx_m": meta[:, 0], "gy_m": meta[:, 1], "x_m": out[:, 0], "y_m": out[:, 1]})


@pytest.fixture(scope="module")
def adapters() -> dict[str, TaskAdapter]:
    table = _table()
    return {"strict": TaskAdapter(TaskMap(StrictReach()).fit(table)), "plain": TaskAdapter(TaskMap(Reach()).fit(table))}


@pytest.fixture(scope="module")
def library_adapter() -> LibraryAdapter:
    return LibraryAdapter(TaskLibrary.from_maps({"strict": TaskMap(StrictReach()).fit(_table())}))


# the last two are each other swapped, and judged apart (y_m = 0: a 5 % tolerance of nothing)
TARGETS = np.array([[0.5, 0.5], [0.0, 0.3], [0.3, 0.0]])

BAD_TARGETS = [
    # what np.asarray(X, float) cast
    (np.array([[True, False]]), r"X must be real numbers, got booleans"),
    ([[0.5, True]], r"X must be real numbers, got a bool \(True\) at \[0, 1\]"),
    ([["0.5", "0.5"]], r"X must be real numbers, got strings"),
    (np.array([[0.5, "0.5"]], dtype=object), r"X must be real numbers, got dtype object"),
    # what failed deep inside, or (a task without a tolerance) was answered
    ([[np.nan, 0.5]], r"X contains 1 NaN or infinite value\(s\)"),
    ([[0.5, np.inf]], r"X contains 1 NaN or infinite value\(s\)"),
    ([[0.5, 0.5, 0.5]], r"X must have 2 columns \(x_m, y_m\), got shape \(1, 3\)"),
    ([0.5], r"X must have 2 columns \(x_m, y_m\), got shape \(1, 1\)"),
    (np.full((2, 3, 2), 0.5), r"X must have 1 or 2 dimension\(s\), got shape \(2, 3, 2\)"),
    (0.5, r"X must have 1 or 2 dimension\(s\), got shape \(\)"),
    (pd.DataFrame({"x_m": [True], "y_m": [0.5]}), r"X: column x_m holds booleans, not numbers"),
    (pd.DataFrame({"x_m": [0.5]}), r"X: missing column\(s\) \['y_m'\]"),
]


@pytest.mark.parametrize("kind", ["strict", "plain"])
@pytest.mark.parametrize("X, match", BAD_TARGETS)
def test_outcomes_within_tolerance_checks_its_targets_as_plan_does(adapters, kind, X, match):
    # "plain" has no tolerance: it answered np.ones(len(X)) whatever X held
    with pytest.raises(ValidationError, match=match):
        adapters[kind].outcomes_within_tolerance(X)


@pytest.mark.parametrize("X, match", BAD_TARGETS)
def test_library_supports_checks_its_targets_as_plan_does(library_adapter, X, match):
    with pytest.raises(ValidationError, match=match):
        library_adapter.supports(X)


@pytest.mark.parametrize("x, match", [
    ([0.5, True], r"x must be real numbers, got a bool \(True\) at \[1\]"),
    (np.array(["0.5", "0.5"]), r"x must be real numbers, got strings"),
    ([0.5, np.nan], r"x .*NaN"),
    ([0.5, 0.5, 0.5], r"x must have 2 columns \(x_m, y_m\), got shape \(1, 3\)"),
    ([[0.5, 0.5], [0.2, 0.2]], r"x must be one target \(x_m, y_m\), got shape \(2, 2\)"),
])
def test_library_nearest_checks_its_target(library_adapter, x, match):
    # it took a bare array: True as 1.0, and a wrong length failed in NumPy's broadcasting words
    with pytest.raises(ValidationError, match=match):
        library_adapter.nearest(x)


def test_library_nearest_of_a_valid_target_is_a_training_target_it_plans(library_adapter):
    # the check in front must not change the answer: still a training target the library plans
    member, near = library_adapter.nearest(np.array([1.5, 0.5]))
    point = [near["x_m"], near["y_m"]]
    assert member == "strict"
    assert np.isclose(library_adapter.adapters["strict"].support.inputs, point).all(axis=1).any()
    assert library_adapter.supports([point]).tolist() == [True]
    assert library_adapter.nearest([1.5, 0.5]) == (member, near)  # a list as the array


@pytest.mark.parametrize("kind", ["strict", "plain"])
@pytest.mark.parametrize("refine", [True, -1, 51, 1.0, "1"])
def test_outcomes_within_tolerance_checks_refine_as_plan_does(adapters, kind, refine):
    # int(refine) read True as one step and "1" as one step
    with pytest.raises(ValidationError, match=r"refine must be an integer in 0 \.\. 50, got"):
        adapters[kind].outcomes_within_tolerance(TARGETS, refine)


def test_the_tolerance_check_of_valid_targets_is_unchanged(adapters, library_adapter):
    ad = adapters["strict"]
    want = [ad._meets_tolerance(x, 0) for x in TARGETS]  # plan()'s scalar arithmetic
    got = ad.outcomes_within_tolerance(TARGETS)
    assert got.dtype == bool and got.tolist() == want == [True, True, False]
    # a list, one (k,) row and a DataFrame by column name (not position) say the same
    assert ad.outcomes_within_tolerance(TARGETS.tolist()).tolist() == want
    assert ad.outcomes_within_tolerance(TARGETS[1]).tolist() == want[1:2]
    swapped = pd.DataFrame({"y_m": TARGETS[:, 1], "x_m": TARGETS[:, 0]})
    assert ad.outcomes_within_tolerance(swapped).tolist() == want
    assert ad.outcomes_within_tolerance(np.empty((0, 2))).shape == (0,)
    assert adapters["plain"].outcomes_within_tolerance(TARGETS).tolist() == [True] * 3
    np.testing.assert_array_equal(library_adapter.supports(TARGETS.tolist()), library_adapter.supports(TARGETS))


def test_space_rows_is_the_array_counterpart_of_target_values():
    space = Reach().task_space
    A = np.array([[0.1, 0.2], [0.3, 0.4]])
    out = space.rows(A)
    assert out.dtype == np.float64 and np.array_equal(out, A)
    assert np.array_equal(space.rows([1, 2]), [[1.0, 2.0]])  # ints are numbers
    assert space.rows([]).shape == space.rows(np.empty((0, 2))).shape == (0, 2)  # no rows, either way
    with pytest.raises(ValidationError, match=r"targets must be real numbers, got booleans"):
        space.rows(np.ones((2, 2), dtype=bool), "targets")


# ----------------------------------------------------------------------------- maps
RNG = np.random.default_rng(0)
X_FIT = RNG.random((30, 2))
Y_FIT = np.column_stack([X_FIT.sum(axis=1), X_FIT[:, 0] - X_FIT[:, 1]])
MAPS = [
    pytest.param(lambda: KernelEstimator(), id="kernel"),
    pytest.param(lambda: KNNBaseline(neighbors_grid=(1, 3), cv=3), id="knn"),
    pytest.param(lambda: LinearExtrapolationBaseline(), id="taylor"),
    # its own check looked at arrays only: a bool in a list or a DataFrame's column got through
    pytest.param(lambda: DNNEstimator(hidden_layers=(1,), neurons=(4,), learning_rates=(0.01,), max_epochs=3,
                                      random_state=0), id="network"),
]


def _with_first(a: np.ndarray, value) -> np.ndarray:
    out = a.astype(object)
    out[0, 0] = value
    return out


BAD_FIT = [
    ("X", lambda: (X_FIT > 0.5, Y_FIT), r"X must be real numbers, got booleans"),
    ("y", lambda: (X_FIT, Y_FIT > 0.5), r"y must be real numbers, got booleans"),
    ("y", lambda: (X_FIT, Y_FIT[:, 0] > 1.0), r"y must be real numbers, got booleans"),
    ("X", lambda: ([[True, 0.5]] + X_FIT[1:].tolist(), Y_FIT), r"X must be real numbers, got a bool \(True\) at \[0, 0\]"),
    ("y", lambda: (X_FIT, [False] + Y_FIT[1:, 0].tolist()), r"y must be real numbers, got a bool \(False\) at \[0\]"),
    ("X", lambda: (X_FIT.astype(str), Y_FIT), r"X must be real numbers, got strings"),
    ("X", lambda: (_with_first(X_FIT, "0.5"), Y_FIT), r"X must be real numbers, got a string \('0.5'\)"),
    ("X", lambda: (_with_first(X_FIT, np.True_), Y_FIT), r"X must be real numbers, got a bool \(np.True_\)"),
    ("y", lambda: (X_FIT, Y_FIT.astype(str)), r"y must be real numbers, got strings"),
    ("X", lambda: (pd.DataFrame({"r": X_FIT[:, 0] > 0.5, "h": X_FIT[:, 1]}), Y_FIT),
     r"X: column 'r' holds booleans, not numbers"),
    ("X", lambda: (pd.DataFrame({"r": pd.array([True] * 30, dtype="boolean"), "h": X_FIT[:, 1]}), Y_FIT),
     r"X: column 'r' holds booleans, not numbers"),
    ("X", lambda: (pd.DataFrame({"r": [True] + X_FIT[1:, 0].tolist(), "h": X_FIT[:, 1]}), Y_FIT),
     r"X: column 'r' holds a bool \(True\), not numbers"),
    ("X", lambda: (pd.DataFrame({"r": X_FIT[:, 0].astype(str), "h": X_FIT[:, 1]}), Y_FIT),
     r"X: column 'r' holds a string \('0\.6"),
    ("y", lambda: (X_FIT, pd.Series(Y_FIT[:, 0] > 1.0)), r"y must be real numbers, got booleans"),
    ("y", lambda: (X_FIT, pd.DataFrame({"R": Y_FIT[:, 0], "beta": Y_FIT[:, 1] > 0})),
     r"y: column 'beta' holds booleans, not numbers"),
]


@pytest.mark.parametrize("make", MAPS)
@pytest.mark.parametrize("arg, data, match", BAD_FIT)
def test_fit_refuses_booleans_and_strings_naming_the_argument(make, arg, data, match):
    X, y = data()
    with pytest.raises(ValidationError, match=match):
        make().fit(X, y)


@pytest.mark.parametrize("make", MAPS)
@pytest.mark.parametrize("X, match", [
    (X_FIT[:3] > 0.5, r"X must be real numbers, got booleans"),
    ([[0.2, True]], r"X must be real numbers, got a bool \(True\) at \[0, 1\]"),
    ([["0.2", "0.3"]], r"X must be real numbers, got strings"),
    (pd.DataFrame({"a": [True], "b": [0.3]}), r"X: column 'a' holds booleans, not numbers"),
])
def test_predict_refuses_booleans_and_strings(make, X, match):
    est = make().fit(X_FIT, Y_FIT)
    with pytest.raises(ValidationError, match=match):
        est.predict(X)


def test_the_gaussian_process_refuses_booleans_with_its_standard_deviation_too():
    from dmpmanifold.estimators.baselines import GaussianProcessBaseline

    est = GaussianProcessBaseline(n_restarts_optimizer=0).fit(X_FIT, Y_FIT)
    mean, std = est.predict(X_FIT[:2], return_std=True)
    assert mean.shape == std.shape == (2, 2)
    with pytest.raises(ValidationError, match=r"X must be real numbers, got booleans"):
        est.predict(X_FIT[:2] > 0.5, return_std=True)
    # "no" is truthy: it returned (mean, std) where the caller asked for the mean alone
    for flag in ("no", 1, None):
        with pytest.raises(ValidationError, match=r"return_std must be True or False"):
            est.predict(X_FIT[:2], return_std=flag)
    np.testing.assert_array_equal(est.predict(X_FIT[:2], return_std=np.False_), mean)


@pytest.mark.parametrize("make", MAPS)
def test_numbers_in_any_container_are_taken_as_before(make):
    # object arrays of numbers (scikit-learn's check_dtype_object) and lists: the numbers of
    # the float64 array, bit for bit; ints and DataFrames of floats are taken
    ref = make().fit(X_FIT, Y_FIT)
    Q = X_FIT[:5]
    want = ref.predict(Q)
    for X, y in ((X_FIT.astype(object), Y_FIT.astype(object)), (X_FIT.tolist(), Y_FIT.tolist())):
        est = make().fit(X, y)
        np.testing.assert_array_equal(est.predict(Q.astype(object) if isinstance(X, np.ndarray) else Q.tolist()), want)
    assert ref.predict(np.round(Q).astype(int)).shape == want.shape
    # (a DataFrame is copied column-major by scikit-learn: the same to round-off, not bit for bit)
    est = make().fit(pd.DataFrame(X_FIT, columns=["r", "h"]), pd.DataFrame(Y_FIT, columns=["R", "beta"]))
    np.testing.assert_allclose(est.predict(pd.DataFrame(Q, columns=["r", "h"])), want, rtol=1e-12, atol=1e-14)


def test_refuse_casts_leaves_the_rest_to_scikit_learn():
    # complex data, dicts, sparse matrices and ragged lists get scikit-learn's own errors,
    # which check_estimator asserts (check_complex_data, check_dtype_object, the sparse checks)
    import scipy.sparse as sp

    for value in (np.ones((2, 2), complex), _with_first(np.ones((2, 2)), {"a": 1}), sp.csr_matrix(np.eye(2)),
                  [[1.0, 2.0], [3.0]], np.ones((2, 2), np.float32), np.ones((2, 2), int), None):
        refuse_casts(value, "X")
    with pytest.raises(TypeError, match="argument must be a string.* number"):
        KernelEstimator().fit(_with_first(X_FIT, {"foo": "bar"}), Y_FIT)
