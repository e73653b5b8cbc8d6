"""A data column in another unit than its name says (radians in ``beta_deg``, mm in ``d_m``).

Radians in a ``_deg`` column lie inside the declared range as written, so nothing refused
them: a throw map was fitted with every angle 57 times too small (exit 0, no word). Now a
:class:`~dmpmanifold.errors.UnitSlipWarning` names the column and the likely unit; values
outside their bounds are refused as before, with the same hint. Legitimate data sets (the
throw's designs, the strike's, reach2d's measured throws, a small angle range) say nothing.
"""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.core.file_task import FileTask
from dmpmanifold.core.spaces import ParameterSpace, unit_slip
from dmpmanifold.core.task import get_task
from dmpmanifold.core.task_map import task_table_rows
from dmpmanifold.data.tables import read_table, write_table
from dmpmanifold.errors import UnitSlipWarning, ValidationError
from dmpmanifold.tasks.strike import simulate_strike_dataset
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap

REACH2D = Path(__file__).resolve().parents[1] / "examples" / "reach2d"
SRC = Path(__file__).resolve().parents[1] / "src"


@pytest.mark.parametrize("name, values, low, high, unit", [
    ("beta_deg", np.radians([-45.0, 0.0, 45.0]), -45.0, 45.0, "radians"),
    ("phi_deg", np.radians([10.0, 45.0]), 10.0, 45.0, "radians"),
    ("psi_rad", [-30.0, 30.0], -0.6, 0.6, "degrees"),
    ("d_m", [900.0, 1800.0], 0.9, 1.8, "mm"),
    ("h_m", [40.0, 140.0], 0.4, 1.4, "cm"),
    ("tau_s", [500.0, 1100.0], 0.5, 1.1, "ms"),
])
def test_a_column_in_another_unit_is_named(name, values, low, high, unit):
    found = unit_slip(name, values, low, high)
    assert found is not None and found[0] == unit


@pytest.mark.parametrize("name, values, low, high", [
    ("alpha_deg", [-5.0, 5.0], -26.7, 26.7),      # a small azimuth range, in degrees
    ("alpha_deg", [0.0, 0.1], -26.7, 26.7),       # x57.3 fills only 11 % of the range
    ("beta_deg", [-60.0, 60.0], -45.0, 45.0),     # outside the box, but as written
    ("beta_deg", [-1.2, 1.2], -45.0, 45.0),       # x57.3 is +-69 deg: beyond the box, not radians
    ("d_m", [0.9, 1.8], 0.9, 1.8),
    ("release_speed_mps", [3.0, 5.0], 0.0, 10.0),  # no slip known for a speed
    ("x_nd", [0.001, 0.002], 0.0, 1.0),
])
def test_values_in_their_unit_are_not_a_slip(name, values, low, high):
    assert unit_slip(name, values, low, high) is None


def _quiet(make):
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitSlipWarning)
        return make()


@pytest.mark.parametrize("design, kw", [("factorial", {"q": 3}), ("uniform", {"n": 30, "seed": 0}),
                                        ("robot", {}), ("robot_test", {"seed": 0})])
def test_the_throws_own_designs_fit_without_a_warning(design, kw):
    table, _ = simulate_dataset(design, "ballistic", **kw)
    _quiet(lambda: TaskMetaMap("linear").fit(table))
    task = get_task("throw")
    inside = task.task_space.contains(table) & task.meta_space.contains(table)
    _quiet(lambda: task_table_rows(task, table[inside]))


def test_strike_data_and_reach2d_measured_throws_give_no_warning():
    strike = get_task("strike")
    _quiet(lambda: task_table_rows(strike, simulate_strike_dataset("factorial", q=4)))
    reach = FileTask.from_toml(REACH2D / "task.toml")
    measured, _ = read_table(REACH2D / "measured.csv")
    _quiet(lambda: task_table_rows(reach, measured))


def test_throw_data_with_angles_in_radians_warn_naming_the_column():
    table, _ = simulate_dataset("factorial", "ballistic", q=3)
    table["alpha_deg"] = np.radians(table["alpha_deg"])
    table["beta_deg"] = np.radians(table["beta_deg"])
    with pytest.warns(UnitSlipWarning) as record:
        TaskMetaMap("linear").fit(table)
    text = str(record[0].message)
    assert "column beta_deg spans only -0.7854 .. 0.7854 of its range [-45, 45]" in text
    assert "is beta_deg in radians? In degrees its values would span -45 .. 45" in text


def test_strike_data_in_radians_warn_and_in_bounds_as_written():
    table = simulate_strike_dataset("factorial", q=4)
    table["psi_deg"] = np.radians(table["psi_deg"])
    with pytest.warns(UnitSlipWarning, match=r"is psi_deg in radians\? In degrees its values would span -30 \.\. 30"):
        task_table_rows(get_task("strike"), table)


def test_a_refusal_outside_the_bounds_names_the_likely_unit():
    space = ParameterSpace({"d_m": [0.9, 1.8], "phi_deg": [10.0, 45.0]})
    mm = pd.DataFrame({"d_m": [900.0, 1800.0], "phi_deg": [10.0, 45.0]})
    with pytest.raises(ValidationError) as info:
        space.check(mm, "data.csv", bounds=True)
    assert str(info.value) == ("data.csv: column d_m = 900 at data row 1 (the 1st after the header) is outside its "
                               "bounds [0.9, 1.8]; is d_m in mm? In m its values would span 0.9 .. 1.8, inside them")
    rad = pd.DataFrame({"d_m": [0.9, 1.8], "phi_deg": np.radians([10.0, 45.0])})
    with pytest.raises(ValidationError, match=r"is phi_deg in radians\? In degrees its values would span 10 \.\. 45, "
                                              r"inside them$"):
        space.check(rad, "data.csv", bounds=True)


def test_the_cli_prints_the_warning_once_as_one_line(tmp_path):
    table, meta = simulate_dataset("factorial", "ballistic", q=3)
    table["beta_deg"] = np.radians(table["beta_deg"])
    table["alpha_deg"] = np.radians(table["alpha_deg"])
    write_table(table, tmp_path / "rad.csv", meta)
    run = subprocess.run([sys.executable, "-m", "dmpmanifold", "fit", "--method", "linear", "--data", "rad.csv",
                          "--out", "m"], cwd=tmp_path, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(SRC)})
    assert run.returncode == 0, run.stderr
    lines = [ln for ln in run.stderr.splitlines() if "beta_deg" in ln]
    assert lines == ["dmpmanifold fit: warning: rad.csv: column beta_deg spans only -0.7854 .. 0.7854 of its range "
                     "[-45, 45]; is beta_deg in radians? In degrees its values would span -45 .. 45. If so, convert "
                     "the column; if the values are right, ignore this"]


def test_throw_data_with_only_the_azimuth_in_radians_warn():
    # an azimuth from atan2 left in radians beside endpoints in degrees: the endpoint box
    # check never reads alpha_deg
    table, _ = simulate_dataset("factorial", "ballistic", q=3)
    table["alpha_deg"] = np.radians(table["alpha_deg"])
    with pytest.warns(UnitSlipWarning) as record:
        TaskMetaMap("linear").fit(table)
    assert [str(w.message) for w in record] == [
        "table: column alpha_deg spans only -0.4613 .. 0.4613 of the paper's landing region [-72, 72]; is alpha_deg "
        "in radians? In degrees its values would span -26.43 .. 26.43. If so, convert the column; if the values are "
        "right, ignore this"]


@pytest.mark.parametrize("flight", ["ballistic", "attenuated"])
def test_throw_data_of_each_flight_in_degrees_fit_without_a_warning(flight):
    table, _ = simulate_dataset("uniform", flight, n=40, seed=1)
    _quiet(lambda: TaskMetaMap("linear").fit(table))


def test_a_test_table_in_radians_warns_where_it_scored_better_than_its_own_data():
    from dmpmanifold.tasks.throw.evaluation import map_meta_errors

    train, _ = simulate_dataset("factorial", "ballistic", q=3)
    model = TaskMetaMap("linear").fit(train)
    test, _ = simulate_dataset("uniform", "ballistic", n=30, seed=3)
    _quiet(lambda: map_meta_errors(model, test))
    test["alpha_deg"] = np.radians(test["alpha_deg"])
    test["beta_deg"] = np.radians(test["beta_deg"])
    with pytest.warns(UnitSlipWarning) as record:
        map_meta_errors(model, test)
    texts = [str(w.message) for w in record]
    assert len(texts) == 2
    assert "column alpha_deg spans only" in texts[0] and "is alpha_deg in radians?" in texts[0]
    assert "column beta_deg spans only" in texts[1] and "of the meta box [-45, 45]; is beta_deg in radians?" in texts[1]


def _task_copy(tmp_path, scale_positions):
    import shutil

    shutil.copytree(REACH2D, tmp_path / "r")
    typical = pd.read_csv(tmp_path / "r" / "typical.csv")
    typical[["x_m", "y_m"]] *= scale_positions
    typical.to_csv(tmp_path / "r" / "typical.csv", index=False)
    return tmp_path / "r" / "task.toml"


def test_a_typical_trajectory_in_mm_beside_goal_bounds_in_m_warns(tmp_path):
    # it planned a reach from (200, 100) m to a goal near (1, 0.5) m, without a word
    with pytest.warns(UnitSlipWarning) as record:
        FileTask.from_toml(_task_copy(tmp_path, 1000.0))
    texts = [str(w.message) for w in record]
    assert texts[0].endswith("typical.csv: its goal x_m = 1000 lies far outside the bounds [0.8, 1.2] of goal_x_m; "
                             "is x_m in mm? 1000 mm is 1 m, near those bounds. If so, convert the typical "
                             "trajectory's columns")
    assert len(texts) == 2 and "its goal y_m = 500" in texts[1]


@pytest.mark.parametrize("example", ["reach2d", "pour3d"])
def test_the_shipped_task_files_load_without_a_warning(example):
    _quiet(lambda: FileTask.from_toml(REACH2D.parent / example / "task.toml"))
