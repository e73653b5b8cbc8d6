"""A user's own task from files, probed with odd but plausible content: each test is a bug a new
user met (a traceback, a message that did not name the problem, or bad input accepted)."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import example_work_folder
from dmpmanifold.cli import main
from dmpmanifold.core import FileTask
from dmpmanifold.errors import ValidationError

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "reach2d"
TASK_TOML = (EXAMPLE / "task.toml").read_text()


@pytest.fixture
def work(tmp_path, monkeypatch):
    return example_work_folder(EXAMPLE, tmp_path, monkeypatch)


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def _typical_at(times: np.ndarray, path: Path) -> None:
    """A smooth reach from (0.2, 0.1) to (1.0, 0.5) sampled at ``times`` (written to 3 decimals)."""
    s = (times - times[0]) / (times[-1] - times[0])
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    pd.DataFrame({"t_s": times, "x_m": 0.2 + 0.8 * s, "y_m": 0.1 + 0.4 * s}).to_csv(path, index=False, float_format="%.3f")


# ---------------------------------------------------------------- the DMP must fit the typical
def test_a_typical_sampled_unevenly_is_refused_by_fit_naming_the_file_and_row(work, capsys):
    # 30 Hz times rounded to milliseconds (0.033, 0.067, ...): fit wrote a model, and adapt then
    # failed with "times must be uniformly sampled for method='trajectory' ... or use
    # method='forcing'", naming neither file and suggesting what a task file cannot set
    _typical_at(np.round(np.arange(61) / 30, 3), work / "typical.csv")
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "linear", "--out", "model"]) == 2
    err = _one_line_error(capsys)
    assert err.startswith("dmpmanifold fit: error: task file task.toml: typical trajectory typical.csv: the DMP "
                          "cannot be fitted to it: t_s is not uniformly sampled"), err
    assert "the step from data row 14 (the 14th after the header) to the next (0.433 -> 0.467 s) is 0.034 s" in err and "forcing" not in err, err
    assert not (work / "model").exists()


def test_a_typical_with_fewer_samples_than_basis_functions_is_refused_by_fit(work, capsys):
    (work / "task.toml").write_text(TASK_TOML + "[dmp]\nn_basis = 500\n")
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "linear", "--out", "model"]) == 2
    err = _one_line_error(capsys)
    assert "typical trajectory typical.csv: the DMP cannot be fitted to it: typical_positions has 201 samples, " \
           "fewer than n_basis=500" in err, err
    assert not (work / "model").exists()


def test_a_uniform_typical_from_a_later_start_time_still_loads(work):
    # what the check must not refuse: uniform times written to 3 decimals, starting at 5 s
    _typical_at(5.0 + np.arange(201) / 100, work / "typical.csv")
    assert FileTask.from_toml("task.toml").typical.duration == pytest.approx(2.0)


# ---------------------------------------------------------------- TOML as editors write it
def test_a_task_file_saved_with_a_byte_order_mark_is_read(work):
    # Windows Notepad's "UTF-8": tomllib said "Invalid statement (at line 1, column 1)"
    (work / "task.toml").write_bytes(b"\xef\xbb\xbf" + TASK_TOML.replace("\n", "\r\n").encode())
    assert FileTask.from_toml("task.toml").task_space.names == ("d_m", "phi_deg")


@pytest.mark.parametrize("tail, section", [('ignore_columns = ["trial_nd"]', "task"),
                                           ('description = "a reach"', "task")])
def test_a_top_level_key_written_after_a_section_says_so(work, tail, section):
    # TOML reads it into [task]: the error was "[task] ignore_columns: bounds must be [low, high]"
    (work / "task.toml").write_text(TASK_TOML + tail + "\n")
    key = tail.split(" ")[0]
    with pytest.raises(ValidationError, match=rf"{key} is read as part of \[{section}\] because it comes after "
                                              rf"the \[{section}\] header; write the top-level keys before"):
        FileTask.from_toml("task.toml")


def test_a_required_key_written_inside_a_section_says_so(work):
    text = TASK_TOML.replace('typical = "typical.csv"     # columns t_s, then one per axis: x_m, y_m (and z_m, ... if 3-D)\n', "")
    (work / "task.toml").write_text(text + 'typical = "typical.csv"\n')
    with pytest.raises(ValidationError, match=r"missing key 'typical' \(typical is read as part of \[task\]"):
        FileTask.from_toml("task.toml")


# ---------------------------------------------------------------- evaluate reads its data as fit does
@pytest.fixture
def linear_model(work):
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "linear", "--out", "model"]) == 0
    return work / "model"


@pytest.mark.parametrize("change, match", [
    # millimetres in a metre column: scored silently, the map extrapolating 0.1 m off
    (lambda df: df.assign(d_m=df.d_m.where(df.index != 2, 1300.0)), "column d_m = 1300 at data row 3 (the 3rd after the header) is outside its bounds"),
    (lambda df: df.assign(goal_x_m=df.goal_x_m.where(df.index != 5, 5.0)), "column goal_x_m = 5 at data row 6 (the 6th after the header) is outside"),
    # a column the task does not declare: fit refuses it, evaluate scored the file anyway
    (lambda df: df.assign(phi_rad=np.deg2rad(df.phi_deg)), "column(s) ['phi_rad'] are in neither [meta] nor [task]"),
])
def test_evaluate_refuses_test_data_fit_would_refuse(linear_model, capsys, change, match):
    capsys.readouterr()
    change(pd.read_csv("test.csv")).to_csv("test.csv", index=False)
    assert main(["evaluate", "--model", "model", "--data", "test.csv"]) == 2
    err = _one_line_error(capsys)
    assert err.startswith("dmpmanifold evaluate: error: test.csv: ") and match in err, err


# ---------------------------------------------------------------- a column named 'member' of the user's own
def test_a_file_tasks_own_member_column_is_not_a_throw_library(work, capsys):
    # fit said "--task does not apply to a library fit", evaluate "is library data ... members alice"
    (work / "task.toml").write_text('ignore_columns = ["member"]\n' + TASK_TOML)
    for name in ("measured.csv", "test.csv"):
        pd.read_csv(name).assign(member="alice").to_csv(name, index=False)
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "linear", "--out", "model"]) == 0
    assert main(["evaluate", "--model", "model", "--data", "test.csv"]) == 0
    assert "map on 30 test rows" in capsys.readouterr().out
    # not ignored: refused by the task, naming the column, as any undeclared one
    (work / "task.toml").write_text(TASK_TOML)
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "linear", "--out", "model2"]) == 2
    assert "column(s) ['member'] are in neither [meta] nor [task]" in _one_line_error(capsys)


# ---------------------------------------------------------------- a data header the task does not match
@pytest.mark.parametrize("rewrite, hint", [
    (lambda text: text.replace(",", ";"), "(the header is one column: is the file separated by ';'? a data CSV is "
                                          "comma-separated)"),
    (lambda text: text.replace("phi_deg", "phi_rad", 1), "(phi_rad is phi in another unit: convert it to deg and "
                                                         "name it phi_deg)"),
    (lambda text: text.replace(",d_m", ", d_m", 1), "(' d_m' has spaces around its name)"),
    # a name without a unit was "phi is phi in another unit": it has none
    (lambda text: text.replace("phi_deg", "phi", 1), "(phi carries no unit: if it is in deg, name it phi_deg)"),
])
def test_a_data_header_that_misses_a_parameter_says_why(work, capsys, rewrite, hint):
    # the error listed what was found and left the user to spot the cause
    Path("measured.csv").write_text(rewrite(Path("measured.csv").read_text()))
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "linear", "--out", "model"]) == 2
    err = _one_line_error(capsys)
    assert "measured.csv: missing column(s)" in err and err.endswith(hint), err


def test_a_typo_is_not_called_another_unit(work, capsys):
    Path("measured.csv").write_text(Path("measured.csv").read_text().replace("phi_deg", "phi_dge", 1))
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "linear", "--out", "model"]) == 2
    assert _one_line_error(capsys).endswith("found ['goal_x_m', 'goal_y_m', 'd_m', 'phi_dge']")


# ---------------------------------------------------------------- landmark rules and axis units
def test_a_cylindrical_rule_over_angle_axes_is_refused(tmp_path):
    """The rule checked only that the axes start with x, y, z: over x_deg, y_deg, z_deg axes
    the goal (R cos az, R sin az, h) put a radius in metres into degrees."""
    pour = EXAMPLE.parent / "pour3d"
    typical = pd.read_csv(pour / "typical.csv")[["t_s", "x_m", "y_m", "z_m"]]
    typical.columns = ["t_s", "x_deg", "y_deg", "z_deg"]
    typical.to_csv(tmp_path / "typical.csv", index=False)
    toml = (pour / "task.toml").read_text()
    (tmp_path / "task.toml").write_text(toml)
    with pytest.raises(ValidationError, match=r"'cylindrical' needs typical axes that are lengths \(x_m, y_m, z_m\), "
                                              r"got x_deg, y_deg, z_deg"):
        FileTask.from_toml(tmp_path / "task.toml")
    typical.columns = ["t_s", "x_m", "y_m", "z_m"]  # the same motion in metres loads
    typical.to_csv(tmp_path / "typical.csv", index=False)
    assert FileTask.from_toml(tmp_path / "task.toml").name == "pour3d"


# ---------------------------------------------------------------- a trailing comma on every line
def test_a_trailing_comma_on_every_line_is_read_and_an_unnamed_column_with_values_is_named(work, capsys):
    """A comma at the end of every line (as spreadsheets export) made a column pandas calls
    'Unnamed: 4': fit refused the data with "column(s) ['Unnamed: 4'] are in neither [meta] nor
    [task]" and the typical with "axis name 'Unnamed: 3' must be letters, ...", names the files
    do not hold."""
    for name in ("measured.csv", "typical.csv"):
        lines = (work / name).read_text().splitlines()
        (work / name).write_text("".join(line + ",\n" for line in lines))
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "linear", "--out", "model"]) == 0
    assert "wrote model" in capsys.readouterr().out
    lines = (work / "measured.csv").read_text().splitlines()
    lines[3] += "7"  # a value under the unnamed column: which quantity is it?
    (work / "measured.csv").write_text("\n".join(lines) + "\n")
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--method", "linear", "--out", "model2"]) == 2
    err = _one_line_error(capsys)
    assert err.endswith("measured.csv: column 5 has values but no name in the header; name it (with its unit, "
                        "as the other columns)"), err
    assert "Unnamed" not in err and not (work / "model2").exists()


def test_another_tasks_data_fitted_without_task_points_to_task(work, capsys):
    # the error listed the throw's missing columns beside the file's and said no more
    assert main(["fit", "--data", "measured.csv", "--out", "model"]) == 2
    err = _one_line_error(capsys)
    assert "missing column(s) ['r_m'" in err
    assert err.endswith("the file holds none of the throw map's columns: for another task's data, name the task "
                        "(fit --task task.toml or --task NAME)")
    # throw data with one column misnamed keep the plain message: they are the throw's
    pd.DataFrame({"R_m": [0.6], "beta_deg": [1.0], "h_m": [0.9], "r_m": [1.0], "alpha_rad": [0.1]}).to_csv(
        "throw.csv", index=False)
    assert main(["fit", "--data", "throw.csv", "--out", "model"]) == 2
    assert "--task" not in _one_line_error(capsys)
