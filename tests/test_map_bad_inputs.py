"""Bad input to the maps and their data: the project's own error, naming the argument.

Covers empty batches (which used to reach scikit-learn's "Found array with 0 sample(s)"),
``predict_table``'s column checks (those of ``fit``), ``info`` records that ``save`` could
not write, unfitted maps (scikit-learn's NotFittedError, nothing written), a non-numeric
query to ``predict_one``, ``write_table``/``read_table`` given the wrong kind of thing, and
seeds NumPy would refuse with errors that name no argument. Valid input keeps its numbers.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from sklearn.exceptions import NotFittedError

import dmpmanifold as dm
from dmpmanifold.cli import main as cli_main
from dmpmanifold.core import ParameterSpace, Task, TaskMap, Typical
from dmpmanifold.data.designs import check_seed
from dmpmanifold.errors import ValidationError
from dmpmanifold.estimators.methods import METHODS, estimator_for
from dmpmanifold.persistence import MAX_RECORD_DEPTH, json_record
from dmpmanifold.tasks.throw.map import TaskMetaMap


@pytest.fixture(scope="module")
def data():
    return dm.simulate_dataset("factorial", "ballistic", q=3)


@pytest.fixture(scope="module")
def model(data):
    train, meta = data
    return TaskMetaMap("kernel").fit(train, info={"data_metadata": meta})


# ------------------------------------------------------------------ 1. empty batches
@pytest.mark.parametrize("args, name", [
    (([], [], []), "r_m"),
    (([], 0.1, 0.8), "r_m"),
    ((1.0, [], 0.8), "alpha_rad"),
    ((1.0, 0.1, np.array([])), "h_m"),
])
def test_predict_meta_refuses_no_targets(model, args, name):
    with pytest.raises(ValidationError, match=rf"^no targets: {name} is empty$"):
        model.predict_meta(*args)


def test_predict_table_and_array_refuse_no_rows(model, data):
    with pytest.raises(ValidationError, match=r"no targets: table is empty \(0 rows\)"):
        model.predict_table(data[0].iloc[:0])
    with pytest.raises(ValidationError, match="no targets: X has 0 rows"):
        model.predict_array(np.zeros((0, 3)))


# a task of two inputs and two outputs, small enough to fit in a test
class _Line(Task):
    name = "line_bad_inputs"

    def __init__(self):
        self.meta_space = ParameterSpace({"goal_x_m": [0.0, 1.0], "goal_y_m": [0.0, 1.0]})
        self.task_space = ParameterSpace({"d_m": [0.0, 3.0], "e_m": [0.0, 3.0]})
        t = np.linspace(0.0, 1.0, 11)
        self.typical = Typical(t, np.column_stack([t, t]), ("x_m", "y_m"))

    def landmarks(self, meta_si):
        return self.typical.start, np.asarray(meta_si, float)


@pytest.fixture(scope="module")
def task_map():
    rng = np.random.default_rng(0)
    g = rng.uniform(0.0, 1.0, (40, 2))
    table = pd.DataFrame({"goal_x_m": g[:, 0], "goal_y_m": g[:, 1], "d_m": 2 * g[:, 0] + g[:, 1],
                          "e_m": g[:, 0] + 2 * g[:, 1]})
    return TaskMap(_Line(), "linear").fit(table), table


@pytest.mark.parametrize("X, match", [
    ([], r"no targets: X is empty"),
    (np.zeros((0, 2)), r"no targets: X is empty"),
    ([["a", 1.0]], "X must be real numbers, got strings"),
    ([[np.nan, 1.0]], "X contains 1 NaN"),
    ([[1.0, 1.0, 1.0]], r"X must have 2 columns \(d_m, e_m\), got shape \(1, 3\)"),
])
def test_task_map_predict_refuses(task_map, X, match):
    with pytest.raises(ValidationError, match=match):
        task_map[0].predict(X)


@pytest.mark.parametrize("table", [None, "train.csv", [1.0, 2.0], {"d_m": [1.0]}, (pd.DataFrame(), {})],
                         ids=["None", "path", "list", "dict", "tuple"])
def test_task_map_fit_refuses_what_is_not_a_dataframe(table):
    # the task's own column check came first and failed as "'tuple' object has no attribute
    # 'columns'": the (table, info) pair the throw's simulate_dataset returns, passed whole
    with pytest.raises(ValidationError, match=f"^data: expected a pandas DataFrame, got {type(table).__name__}$"):
        TaskMap(_Line(), "linear").fit(table)


def test_task_map_predict_numbers_unchanged(task_map):
    m, table = task_map
    X = table[["d_m", "e_m"]].to_numpy()[:5]
    want = m.estimator_.predict(X)
    np.testing.assert_array_equal(m.predict(X), want)
    np.testing.assert_array_equal(m.predict(X[0].tolist()), want[:1])  # one 1-D row
    np.testing.assert_array_equal(m.predict(table.iloc[:5]), want)


# ------------------------------------------------------------------ 2. predict_table's columns
@pytest.mark.parametrize("change, match", [
    (dict(r_m=np.nan), r"column r_m has a missing or non-numeric value at data row 1 \(the 1st after the header\)"),
    (dict(r_m="a"), r"column r_m has a missing or non-numeric value at data row 1 \(the 1st after the header\)"),
    (dict(h_m=np.inf), r"column h_m has an infinite value at data row 1 \(the 1st after the header\)"),
    (dict(alpha_deg=True), "column alpha_deg holds booleans"),
    (dict(r_m=800.0), "column r_m has .value. up to 800, implausible in m"),
    (dict(r_m=-1.0), "column r_m must be > 0"),
])
def test_predict_table_checks_columns_as_fit_does(model, data, change, match):
    with pytest.raises(ValidationError, match=match):
        model.predict_table(data[0].assign(**change))


def test_predict_table_names_row_and_missing_column(model, data):
    bad = data[0].copy()
    bad.loc[bad.index[4], "alpha_deg"] = np.nan
    with pytest.raises(ValidationError, match=r"column alpha_deg has a missing or non-numeric value at data row 5 \(the 5th after the header\)"):
        model.predict_table(bad)
    with pytest.raises(ValidationError, match=r"lacks column\(s\) \['h_m'\]"):
        model.predict_table(data[0].drop(columns=["h_m"]))


def test_predict_table_numbers_unchanged(model, data):
    train = data[0]
    out = model.predict_table(train)
    X = train[list(model.inputs)].to_numpy(float)
    np.testing.assert_array_equal(out[list(model.outputs)].to_numpy(), model.estimator.predict(X))
    assert out["in_support"].all() and list(out.index) == list(train.index)


# ------------------------------------------------------------------ 3. info that save cannot write
@pytest.mark.parametrize("info, match", [
    ({"x": float("nan")}, r"info\['x'\] must be a finite number"),
    ({"x": [1.0, float("inf")]}, r"info\['x'\]\[1\] must be a finite number"),
    ({"x": np.array([1.0])}, r"info\['x'\] holds a value of type ndarray.*\.tolist\(\)"),
    ({"d": {1: "x", "a": 2}}, r"info\['d'\] has key 1 of type int; keys must be strings"),
    ({"data_metadata": {"when": object()}}, r"info\['data_metadata'\]\['when'\] holds a value of type object"),
    ({"n": np.float32("nan")}, r"info\['n'\] must be a finite number"),
])
def test_fit_refuses_info_save_cannot_write(data, info, match):
    with pytest.raises(ValidationError, match=match):
        TaskMetaMap("kernel").fit(data[0], info=info)


def test_fit_refuses_too_deep_info(data):
    deep: dict = {}
    node = deep
    for _ in range(MAX_RECORD_DEPTH + 1):
        node["a"] = {}
        node = node["a"]
    with pytest.raises(ValidationError, match=f"nested more than {MAX_RECORD_DEPTH} levels"):
        TaskMetaMap("kernel").fit(data[0], info=deep)


def test_info_numpy_scalars_and_tuples_are_saved_as_json(data, tmp_path):
    info = {"q": np.int64(3), "w": np.float32(0.5), "ok": np.bool_(True), "box": (1, 2.5), "none": None}
    m = TaskMetaMap("kernel").fit(data[0], info=info)
    assert m.training_info["q"] == 3 and type(m.training_info["q"]) is int
    assert type(m.training_info["ok"]) is bool and m.training_info["box"] == [1, 2.5]
    again = TaskMetaMap.load(m.save(tmp_path / "m"))
    assert again.training_info == {"q": 3, "w": 0.5, "ok": True, "box": [1, 2.5], "none": None, "n_rows": len(data[0])}


def test_task_map_fit_refuses_nan_info(task_map):
    _, table = task_map
    with pytest.raises(ValidationError, match=r"info\['x'\] must be a finite number"):
        TaskMap(_Line(), "linear").fit(table, info={"x": float("nan")})
    with pytest.raises(ValidationError, match="info must be a mapping"):
        TaskMap(_Line(), "linear").fit(table, info=[1])


def test_json_record_returns_plain_copy():
    rec = {"a": [np.int32(1), (np.float64(2.0),)], "b": {"c": "x"}}
    out = json_record(rec, "rec")
    assert out == {"a": [1, [2.0]], "b": {"c": "x"}}
    assert json.loads(json.dumps(out, allow_nan=False)) == out


# ------------------------------------------------------------------ 4. unfitted maps
@pytest.mark.parametrize("method", sorted(METHODS))
def test_unfitted_in_support_is_not_fitted_error(method):
    with pytest.raises(NotFittedError, match="not fitted"):
        estimator_for(method).in_support(np.zeros((2, 3)))


def test_unfitted_save_is_not_fitted_error_and_writes_nothing(tmp_path):
    with pytest.raises(NotFittedError, match="KernelEstimator is not fitted; call fit before save"):
        dm.KernelEstimator().save(tmp_path / "k")
    with pytest.raises(NotFittedError, match="this TaskMetaMap is not fitted; call fit before save"):
        TaskMetaMap("kernel").save(tmp_path / "m")
    assert list(tmp_path.iterdir()) == []
    assert issubclass(NotFittedError, ValueError)  # `except ValueError` callers keep working


# ------------------------------------------------------------------ 5. predict_one / predict_floats
@pytest.mark.parametrize("x", [["a", 0.5, 0.5], ["1.0", 0.5, 0.5], [1j, 0.5, 0.5], [True, False, True]])
def test_predict_one_refuses_non_numbers(model, x):
    with pytest.raises(ValidationError, match=r"^x must be real numbers"):
        model.estimator.predict_one(x)


def test_predict_floats_refuses_non_numbers(model):
    with pytest.raises(ValidationError, match="x must be a sequence of 3 real numbers"):
        model.estimator.predict_floats(["a", 0.5, 0.5])
    with pytest.raises(ValidationError, match="x must be a sequence of 3 real numbers"):
        model.estimator.predict_floats(1.0)


def test_predict_one_numbers_unchanged(model, data):
    x = data[0][list(model.inputs)].to_numpy(float)[3]
    want = model.estimator.predict(x[None, :])[0]
    np.testing.assert_array_equal(model.estimator.predict_one(x), model.estimator.predict_one(x.tolist()))
    np.testing.assert_allclose(model.estimator.predict_one(x.tolist()), want, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValidationError, match=r"x must have shape \(3,\)"):
        model.estimator.predict_one([0.5, 0.5])


# ------------------------------------------------------------------ 6. tables
def test_write_table_refuses_non_dataframe(tmp_path):
    with pytest.raises(ValidationError, match="df must be a pandas DataFrame.*got ndarray"):
        dm.write_table(np.zeros((2, 2)), tmp_path / "x.csv")
    with pytest.raises(ValidationError, match="metadata must be a mapping"):
        dm.write_table(pd.DataFrame({"r_m": [1.0]}), tmp_path / "x.csv", metadata=[1])
    with pytest.raises(ValidationError, match="metadata cannot be written as JSON"):
        dm.write_table(pd.DataFrame({"r_m": [1.0]}), tmp_path / "x.csv", metadata={"a": np.zeros(2)})
    assert list(tmp_path.iterdir()) == []


def test_read_table_says_a_folder_is_a_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="is a folder, not a file"):
        dm.read_table(tmp_path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        dm.read_table(tmp_path / "missing.csv")


def test_cli_fit_on_a_folder_is_a_clean_error(tmp_path, capsys):
    status = cli_main(["fit", "--method", "linear", "--data", str(tmp_path), "--out", str(tmp_path / "m")])
    err = capsys.readouterr().err
    assert status == 2 and "is a folder, not a file" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


# ------------------------------------------------------------------ 7. seeds

@pytest.mark.parametrize("seed", [-1, 1.5, "1", True, np.int64(-3)])
def test_simulate_dataset_refuses_bad_seed(seed):
    with pytest.raises(ValidationError, match=r"^seed must be a non-negative integer, got "):
        dm.simulate_dataset("uniform", n=3, seed=seed)


@pytest.mark.parametrize("flight", ["cell", "ballistic"])
@pytest.mark.parametrize("seed", [-1, 1.5, "1"])
def test_simulate_throws_refuses_bad_seed(flight, seed):
    with pytest.raises(ValidationError, match=r"^seed must be a non-negative integer"):
        dm.simulate_throws([0.6], [0.0], [0.8], flight=flight, seed=seed)


def test_good_seeds_keep_their_numbers():
    a, _ = dm.simulate_dataset("uniform", n=4, seed=7)
    b, _ = dm.simulate_dataset("uniform", n=4, seed=np.int64(7))
    pd.testing.assert_frame_equal(a, b)
    # the design draws what default_rng(7) draws, as before the check
    from dmpmanifold.tasks.throw.designs import uniform

    R, _, _ = uniform(4, 7)
    np.testing.assert_array_equal(a["R_m"].to_numpy(), R)
    assert check_seed(np.uint8(5)) == 5 and type(check_seed(np.uint8(5))) is int
    with pytest.raises(ValidationError, match="my_seed must be a non-negative integer"):
        check_seed(-2, "my_seed")


def test_fit_refuses_endpoints_outside_the_verified_meta_box():
    # no throw the arm can make has them: a library set without its member column, or a slip
    train, _ = dm.simulate_dataset("factorial", "ballistic", q=3)
    bad = train.copy()
    bad.loc[5, "beta_deg"] = 100.0
    with pytest.raises(ValidationError, match=r"column beta_deg = 100 at data row 6 \(the 6th after the header\) is outside its bounds \[-45, 45\], the meta box"):
        dm.TaskMetaMap("kernel").fit(bad)
    dm.TaskMetaMap("kernel").fit(train)  # the box's own edges are inside


# ------------------------------------------------------------------ training inputs that span no region
def test_fit_refuses_inputs_that_span_no_region(data):
    # 10 copies of one throw used to fit a "map" whose R was off by half a metre on real data;
    # its support (the hull of the training inputs) is one point: no target is inside it
    train, _ = data
    same = pd.concat([train.iloc[[4]]] * 10, ignore_index=True)
    with pytest.raises(ValidationError, match=r"^table: input column r_m has the same value [\d.]+ in every row: "
                                              r"the inputs span no region, .*; use training data that vary r_m$"):
        TaskMetaMap("kernel").fit(same)
    # one height only: a column with zero spread, named
    flat_h = train[train["h_m"] == train["h_m"].min()]
    with pytest.raises(ValidationError, match="input column h_m has the same value 0.4 in every row"):
        TaskMetaMap("kernel").fit(flat_h)
    TaskMetaMap("kernel", inputs=("r_m", "alpha_deg")).fit(flat_h)  # without h as an input it is a map


def test_task_map_fit_refuses_task_parameters_that_span_no_region(task_map):
    _, table = task_map
    same = pd.concat([table.iloc[[3]]] * 10, ignore_index=True)  # enough rows (6), one point
    with pytest.raises(ValidationError, match=r"^data: input column d_m has the same value [\d.]+ in every row"):
        TaskMap(_Line(), "linear").fit(same)
    # every row on one line of (d_m, e_m): each column varies, the rows span no area
    line = table.assign(e_m=0.5 * table["d_m"] + 0.5)
    with pytest.raises(ValidationError, match=r"^lined.csv: the rows' inputs \(d_m, e_m\) all lie in one line: they "
                                              r"span no region of the 2 inputs, .*\(at least 3\)$"):
        TaskMap(_Line(), "linear").fit(line, source="lined.csv")
    # a library member's map names the member
    lib = dm.core.TaskLibrary({"a": _Line(), "b": _Line()}, estimator="linear")
    with pytest.raises(ValidationError, match="^member 'b': input column d_m has the same value"):
        lib.fit({"a": table, "b": same})


@pytest.mark.parametrize("r_m, words", [
    (0.0, "r_m must be > 0 m (a landing radius from the base axis): got 0 m"),
    (-1.5, "r_m must be > 0 m (a landing radius from the base axis): got -1.5 m"),
    ([1.0, -2.0, 0.0], "r_m must be > 0 m (a landing radius from the base axis): 2 of 3 targets are not, the first -2 m"),
])
def test_a_landing_radius_not_above_zero_is_refused_with_its_value_and_unit(r_m, words):
    # it said only "r_m must be > 0", the value and unit missing (the app shows it as typed)
    train, meta = dm.simulate_dataset("factorial", "ballistic", q=3)
    adapter = dm.Adapter(dm.TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    with pytest.raises(ValidationError) as info:
        if np.ndim(r_m):
            adapter.plan_many(np.asarray(r_m), 0.1, 0.9)
        else:
            adapter.plan(r_m, 0.1, 0.9)
    assert str(info.value) == words
