"""Data tables handed over by someone else: what an editor or another tool does to a file
dmpmanifold wrote must not change what is read from it."""

from __future__ import annotations

import json

import pandas as pd

from dmpmanifold.cli import main
from dmpmanifold.data.tables import read_table, write_table


def test_a_byte_order_mark_keeps_the_dataset_metadata(tmp_path):
    """Excel and Notepad save UTF-8 with a byte-order mark before the metadata line; the line
    was then not recognised and the metadata (the flight model) silently dropped."""
    df = pd.DataFrame({"r_m": [1.0, 1.2], "alpha_deg": [0.0, 5.0]})
    plain = write_table(df, tmp_path / "plain.csv", {"flight": "attenuated", "design": "factorial"})
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    table, meta = read_table(bom, required=["r_m", "alpha_deg"])
    assert meta == read_table(plain)[1] == {"flight": "attenuated", "design": "factorial"}
    pd.testing.assert_frame_equal(table, read_table(plain)[0])


def test_fit_on_a_data_set_saved_with_a_byte_order_mark_keeps_its_flight(tmp_path, capsys):
    data = tmp_path / "att.csv"
    assert main(["dataset", "--member", "single", "--flight", "attenuated", "--design", "factorial", "--q", "3",
                 "--out", str(data)]) == 0
    bom = tmp_path / "att_bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + data.read_bytes())
    assert main(["fit", "--data", str(bom), "--method", "linear", "--out", str(tmp_path / "model")]) == 0
    capsys.readouterr()
    record = json.loads((tmp_path / "model" / "model.json").read_text())
    assert record["meta"]["training_info"]["data_metadata"]["flight"] == "attenuated"
