"""A data-set CSV written by write_table reads back bit for bit, its text cells as written.

The writer's "%.17g" wrote -0.0 as "-0" and a whole 3.0 as "3": a float column of whole numbers
read back as int64 (or, named with a unit, as float64 with -0.0 turned into +0.0). And pandas
read the text "NA", "nan" or an empty cell as missing, so a member named "NA" came back as NaN.
"""

import numpy as np
import pandas as pd

from dmpmanifold.data.tables import read_table, write_table


def _bits(values):
    return np.asarray(values, dtype=np.float64).view(np.int64).tolist()


def test_negative_zero_and_whole_floats_read_back_bit_for_bit(tmp_path):
    df = pd.DataFrame({"psi_deg": [-0.0, -15.0, 30.0], "count": [-0.0, 2.0, 1e16]})
    write_table(df, tmp_path / "t.csv")
    got, _ = read_table(tmp_path / "t.csv", ["psi_deg"])
    for col in df.columns:
        assert got[col].dtype == np.float64, col  # "count" has no unit: it read back as int64
        assert _bits(got[col]) == _bits(df[col]), (col, got[col].tolist())
    assert np.signbit(got["psi_deg"].iloc[0])


def test_each_float_is_written_as_its_shortest_exact_repr(tmp_path):
    values = [0.1, 1 / 3, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 3.0]
    write_table(pd.DataFrame({"x": values}), tmp_path / "t.csv")
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert lines[2:] == [repr(v) for v in values]
    got, _ = read_table(tmp_path / "t.csv")  # no unit: no plausibility limit on 1.8e308
    assert _bits(got["x"]) == _bits(values)


def test_a_float32_column_reads_back_as_its_float64_value(tmp_path):
    x = np.array([0.1, 1 / 3], dtype=np.float32)
    write_table(pd.DataFrame({"x_m": x}), tmp_path / "t.csv")
    got, _ = read_table(tmp_path / "t.csv", ["x_m"])
    assert _bits(got["x_m"]) == _bits(x.astype(np.float64))


def test_text_cells_pandas_takes_for_missing_come_back_as_written(tmp_path):
    names = ["NA", "nan", "", "None", "alice"]
    df = pd.DataFrame({"member": names, "d_m": [1.0, 2.0, 3.0, 4.0, 5.0], "tag": ["NA"] * 5})
    write_table(df, tmp_path / "t.csv")
    got, _ = read_table(tmp_path / "t.csv", ["d_m"])
    assert got["member"].tolist() == names
    assert got["tag"].tolist() == ["NA"] * 5  # all cells "NA": text, not a column of nothing


def test_a_missing_number_is_still_nan_and_refused_where_required(tmp_path):
    (tmp_path / "t.csv").write_text("d_m,e_m,n,empty\n1.5,nan,NA,\n2.5,NA,3,\n")
    got, _ = read_table(tmp_path / "t.csv", ["d_m"])
    assert got["e_m"].isna().all() and got["e_m"].dtype == np.float64
    assert got["n"].isna().tolist() == [True, False] and got["n"].iloc[1] == 3
    assert got["empty"].isna().all()
    try:
        read_table(tmp_path / "t.csv", ["d_m", "e_m"])
    except Exception as exc:
        assert "column e_m has a missing or non-numeric value at data row 1" in str(exc)
    else:
        raise AssertionError("a NaN in a required column was accepted")
