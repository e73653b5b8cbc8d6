"""A data error names the bad row as a user opening the file counts it: data rows from 1, the
first after the header (comment lines, such as the metadata line above the header, are no
rows), said once in the words.

The readers named the 0-based position: "column d_m has a missing or non-numeric value at
row 3" was the fourth data row, which a user reads as the third. Each test writes a CSV with a
comment line above the header and a bad cell in a known row, and checks the message against
the row the file shows, for each reader: the data set, a task's measured table, a typical
trajectory and the analysis.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from conftest import example_work_folder
from dmpmanifold.analysis.manifold import analyze, read_data
from dmpmanifold.cli import main
from dmpmanifold.core.file_task import read_typical_csv
from dmpmanifold.data.tables import read_table
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.columns import PARAMETER_COLUMNS, POSITIVE_COLUMNS
from dmpmanifold.tasks.throw.dataset import simulate_dataset

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "reach2d"
BAD = "oops"


def _spoil(path: Path, column: str, data_row_number: int, comment: str = "# measured by hand") -> None:
    """Write ``BAD`` into ``column`` of the ``data_row_number``-th row after the header (from
    1), with a comment line above the header."""
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[data_row_number].split(",")
    cells[header.index(column)] = BAD
    lines[data_row_number] = ",".join(cells)
    path.write_text("\n".join([comment, *lines]) + "\n")


def _row_as_the_user_counts(path: Path) -> int:
    """The bad cell's row in the file as read by eye: lines after the header, comments skipped."""
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    return next(i for i, ln in enumerate(lines[1:], start=1) if BAD in ln.split(","))


def _named_row(message: str) -> int:
    m = re.search(r"data row (\d+) \(the (\d+)(?:st|nd|rd|th) after the header\)", message)
    assert m, message
    assert m.group(1) == m.group(2), message
    assert not re.search(r"\bat row \d", message), message  # said once: no second, 0-based number
    return int(m.group(1))


@pytest.mark.parametrize("n", [1, 4, 7])
def test_the_data_set_reader_names_the_row_a_user_counts(tmp_path, n):
    train, _ = simulate_dataset("factorial", "ballistic", q=3)
    path = tmp_path / "throws.csv"
    train.to_csv(path, index=False)
    _spoil(path, "r_m", n, comment='# dmpmanifold-dataset {"flight": "ballistic"}')
    with pytest.raises(ValidationError, match="column r_m has a missing or non-numeric value") as info:
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    assert _named_row(str(info.value)) == _row_as_the_user_counts(path) == n  # the bug: n - 1


def test_a_parquet_data_set_names_its_row_from_1(tmp_path):
    train, _ = simulate_dataset("factorial", "ballistic", q=3)
    train.loc[4, "h_m"] = np.nan  # the 5th row
    path = tmp_path / "throws.parquet"
    train.to_parquet(path)
    with pytest.raises(ValidationError) as info:
        read_table(path, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    assert "column h_m has a missing or non-numeric value at data row 5 (the 5th after the header)" in str(info.value)


@pytest.mark.parametrize("n", [1, 4])
def test_a_task_table_names_the_row_a_user_counts(tmp_path, monkeypatch, capsys, n):
    work = example_work_folder(EXAMPLE, tmp_path, monkeypatch)
    _spoil(work / "measured.csv", "d_m", n)
    assert main(["fit", "--task", "task.toml", "--data", "measured.csv", "--out", "model"]) == 2
    err = capsys.readouterr().err.strip()
    assert "column d_m has a missing, non-numeric or infinite value" in err, err
    assert _named_row(err) == _row_as_the_user_counts(work / "measured.csv") == n


@pytest.mark.parametrize("n", [1, 3, 12])
def test_a_typical_trajectory_names_the_row_a_user_counts(tmp_path, n):
    path = tmp_path / "typical.csv"
    path.write_text("t_s,x_m,y_m\n" + "".join(f"{0.1 * i:g},{0.2 + 0.01 * i:g},0.1\n" for i in range(20)))
    _spoil(path, "x_m", n)
    with pytest.raises(ValidationError, match="column x_m has a missing or non-numeric value") as info:
        read_typical_csv(path)
    assert _named_row(str(info.value)) == _row_as_the_user_counts(path) == n


def test_a_typical_trajectory_names_the_row_where_time_stops_increasing(tmp_path):
    path = tmp_path / "typical.csv"
    path.write_text("# a comment\nt_s,x_m,y_m\n0,0,0\n0.1,0.1,0\n0.2,0.2,0\n0.15,0.3,0\n0.4,0.4,0\n")
    with pytest.raises(ValidationError, match="must increase strictly") as info:
        read_typical_csv(path)
    assert _named_row(str(info.value)) == 4  # 0.15 after 0.2: the 4th line after the header


@pytest.mark.parametrize("n", [2, 9])
def test_the_analysis_names_the_row_a_user_counts(tmp_path, n):
    train, _ = simulate_dataset("factorial", "ballistic", q=3)
    path = tmp_path / "throws.csv"
    train.to_csv(path, index=False)
    _spoil(path, "beta_deg", n)
    with pytest.raises(ValidationError, match="column beta_deg has a missing or non-numeric value") as info:
        read_data(path, list(PARAMETER_COLUMNS))
    assert _named_row(str(info.value)) == _row_as_the_user_counts(path) == n
    # an in-memory table: its rows from 1 too
    table = train.assign(r_m=train.r_m.astype(object).where(train.index != n - 1, "abc"))
    with pytest.raises(ValidationError, match="r_m is not numeric") as info:
        analyze(table, columns=list(PARAMETER_COLUMNS))
    assert _named_row(str(info.value)) == n


def test_data_row_words():
    from dmpmanifold.data.tables import data_row

    assert data_row(0) == "data row 1 (the 1st after the header)"
    assert [data_row(i).split("(the ")[1] for i in (1, 2, 3, 10, 11, 12, 20, 21, 111)] == [
        "2nd after the header)", "3rd after the header)", "4th after the header)", "11th after the header)",
        "12th after the header)", "13th after the header)", "21st after the header)", "22nd after the header)",
        "112th after the header)"]
