"""The throw's data-table messages: the hints a task file's data get, and the file they name."""

import warnings

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.cli import main
from dmpmanifold.core import get_task
from dmpmanifold.data.tables import header_hints, read_table
from dmpmanifold.errors import UnitSlipWarning, ValidationError
from dmpmanifold.tasks.throw.columns import PARAMETER_COLUMNS, POSITIVE_COLUMNS
from dmpmanifold.tasks.throw.evaluation import map_meta_errors, task_errors
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.tasks.throw.selection import select_map


def _table(n=27):
    rng = np.random.default_rng(0)
    return pd.DataFrame({
        "R_m": rng.uniform(0.5, 0.7, n), "beta_deg": rng.uniform(-45, 45, n), "h_m": rng.uniform(0.4, 1.4, n),
        "r_m": rng.uniform(0.6, 1.2, n), "alpha_deg": rng.uniform(-60, 60, n),
    })


# ---------------------------------------------------------------- 1. header hints
def test_a_semicolon_separated_throw_file_says_so(tmp_path):
    # was a bare "missing column(s) [...]; found ['R_m;beta_deg;...']"
    path = tmp_path / "d.csv"
    path.write_text(_table().to_csv(index=False, sep=";"))
    with pytest.raises(ValidationError) as info:
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    msg = str(info.value)
    assert msg.startswith(f"{path}: missing column(s) ['R_m', 'beta_deg', 'h_m', 'r_m', 'alpha_deg'] "
                          "(the header is one column: is the file separated by ';'? a data CSV is comma-separated); "
                          "found ['R_m;beta_deg;h_m;r_m;alpha_deg']"), msg


def test_a_throw_column_with_a_trailing_space_says_so(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text(_table().rename(columns={"r_m": "r_m "}).to_csv(index=False))
    with pytest.raises(ValidationError) as info:
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    assert f"{path}: missing column(s) ['r_m'] ('r_m ' has spaces around its name); found [" in str(info.value)


def test_a_misnamed_unit_is_still_named_beside_a_spaced_name(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text(_table().rename(columns={"r_m": " r_m", "beta_deg": "beta_rad"}).to_csv(index=False))
    with pytest.raises(ValidationError) as info:
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    assert ("(' r_m' has spaces around its name; beta_deg expected but found beta_rad: convert it to deg and "
            "rename it)") in str(info.value)


def test_header_hints_is_empty_for_a_plain_miss():
    assert header_hints(["h_m"], ["R_m", "beta_deg"]) == []
    assert header_hints(["h_m"], ["R_m\th_m"]) == ["the header is one column: is the file separated by '\\t'? "
                                                   "a data CSV is comma-separated"]


# ---------------------------------------------------------------- 2. the file, not "table"
@pytest.fixture(scope="module")
def data_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("throws")
    assert main(["dataset", "--design", "factorial", "--q", "3", "--member", "single",
                 "--out", str(folder / "d.csv")]) == 0
    return folder / "d.csv"


def _edited(data_file, tmp_path, name, edit):
    lines = data_file.read_text().splitlines()
    df = pd.read_csv(data_file, comment="#")
    edit(df)
    path = tmp_path / name
    path.write_text(lines[0] + "\n" + df.to_csv(index=False))
    return path


def _stderr_lines(capsys):
    return [line for line in capsys.readouterr().err.splitlines() if line]


@pytest.mark.parametrize("method", ["linear", "kernel"])
def test_a_fit_outside_the_meta_box_names_the_file_and_its_row(data_file, tmp_path, capsys, method):
    # was "table: column h_m = 4 at data row 12 ...": the default (kernel) fit checked a
    # cross-validation fold first, so the row was one of the fold's
    path = _edited(data_file, tmp_path, "h4.csv", lambda df: df.__setitem__("h_m", df["h_m"].where(df.index != 20, 4.0)))
    assert main(["fit", "--data", str(path), "--method", method, "--out", str(tmp_path / "m")]) == 2
    err = _stderr_lines(capsys)
    assert err[-1].startswith(f"dmpmanifold fit: error: {path}: column h_m = 4 at data row 21 (the 21st after the "
                              "header) is outside its bounds [0.4, 1.4]"), err


def test_a_fits_unit_slip_warning_names_the_file_once(data_file, tmp_path, capsys):
    path = _edited(data_file, tmp_path, "rad.csv", lambda df: df.__setitem__("beta_deg", np.deg2rad(df["beta_deg"])))
    assert main(["fit", "--data", str(path), "--out", str(tmp_path / "m")]) == 0
    warned = [line for line in _stderr_lines(capsys) if "warning" in line]
    assert len(warned) == 1 and warned[0].startswith(f"dmpmanifold fit: warning: {path}: column beta_deg spans "
                                                     "only -0.7854 .. 0.7854"), warned


def test_evaluates_unit_slip_warning_names_the_test_file(data_file, tmp_path, capsys):
    assert main(["fit", "--data", str(data_file), "--method", "linear", "--out", str(tmp_path / "m")]) == 0
    path = _edited(data_file, tmp_path, "arad.csv", lambda df: df.__setitem__("alpha_deg", np.deg2rad(df["alpha_deg"])))
    capsys.readouterr()
    assert main(["evaluate", "--model", str(tmp_path / "m"), "--data", str(path)]) == 0
    warned = [line for line in _stderr_lines(capsys) if "warning" in line]
    assert warned and all(line.startswith(f"dmpmanifold evaluate: warning: {path}: column alpha_deg") for line in warned), warned


def test_the_python_api_still_says_table_and_takes_a_source(data_file):
    table = pd.read_csv(data_file, comment="#")
    table.loc[20, "h_m"] = 4.0
    with pytest.raises(ValidationError, match=r"^table: column h_m = 4 at data row 21"):
        TaskMetaMap("linear").fit(table)
    with pytest.raises(ValidationError, match=r"^mine\.csv: column h_m = 4 at data row 21"):
        TaskMetaMap("linear").fit(table, source="mine.csv")
    good = pd.read_csv(data_file, comment="#")
    model = TaskMetaMap("linear").fit(good)
    slipped = good.assign(alpha_deg=np.deg2rad(good["alpha_deg"]))
    with pytest.warns(UnitSlipWarning, match=r"^test\.csv: column alpha_deg"):
        map_meta_errors(model, slipped, "test.csv")
    with pytest.warns(UnitSlipWarning, match=r"^test\.csv: column alpha_deg"):
        task_errors(model, slipped, "ballistic", source="test.csv")


def test_a_semicolon_separated_throw_file_is_not_called_another_tasks_data(data_file, tmp_path, capsys):
    # the separator hint was followed by "the file holds none of the throw map's columns: for
    # another task's data, name the task", which sent the user the wrong way
    path = tmp_path / "semi.csv"
    path.write_text(pd.read_csv(data_file, comment="#").to_csv(index=False, sep=";"))
    assert main(["fit", "--data", str(path), "--method", "linear", "--out", str(tmp_path / "m")]) == 2
    err = _stderr_lines(capsys)[-1]
    assert "is the file separated by ';'?" in err and "another task" not in err, err
    other = tmp_path / "other.csv"  # another task's data keep the pointer to --task
    pd.DataFrame({"goal_x_m": [0.9, 1.0], "d_m": [1.0, 1.2]}).to_csv(other, index=False)
    assert main(["fit", "--data", str(other), "--method", "linear", "--out", str(tmp_path / "m")]) == 2
    assert "for another task's data, name the task" in _stderr_lines(capsys)[-1]


def test_a_library_members_data_with_a_spaced_name_say_so():
    # a library fit checks through Task.check_data, which gave the bare "missing column(s)" only
    table = _table().rename(columns={"r_m": "r_m "})
    with pytest.raises(ValidationError) as info:
        get_task("throw_member", member="far_c0").check_data(table, "lib.csv")
    assert str(info.value).startswith("lib.csv: missing column(s) ['r_m'] that the task 'throw_member' declares")
    assert str(info.value).endswith("('r_m ' has spaces around its name)")


def test_the_default_selection_warns_once_for_a_column_in_radians():
    # select_map checked the whole table before its folds and the final fit checked it again:
    # the Python caller got the same UnitSlipWarning twice
    table = _table(40).assign(beta_deg=lambda d: np.deg2rad(d.beta_deg))
    with pytest.warns(UnitSlipWarning) as caught:
        warnings.simplefilter("always")
        select_map(table, "ballistic", source="t.csv")
    slips = [str(w.message) for w in caught if issubclass(w.category, UnitSlipWarning)]
    assert len(slips) == 1 and slips[0].startswith("t.csv: column beta_deg spans only"), slips
