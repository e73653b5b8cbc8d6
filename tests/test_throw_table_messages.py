"""The throw's data-table messages: the hints a task file's data get, and the file they name."""

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.data.tables import header_hints, read_table
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.columns import PARAMETER_COLUMNS, POSITIVE_COLUMNS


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
