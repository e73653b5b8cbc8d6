"""Data tables handed over by someone else: what an editor or another tool does to a file
dmpmanifold wrote must not change what is read from it."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from dmpmanifold import Adapter
from dmpmanifold.cli import main
from dmpmanifold.data.tables import CSV_MAGIC, read_table, write_table
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.map import TaskMetaMap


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


@pytest.mark.parametrize("flight", ["atenuated", 5])
def test_a_data_set_naming_an_unknown_flight_is_not_adapted_as_ballistic(tmp_path, capsys, flight):
    """The flight the metadata line names is the one adapt checks throws with; an unknown one
    (a typo, another tool's name) was taken for 'none' and the map planned with the ballistic
    check, saying nothing. evaluate already refused such a file."""
    data = tmp_path / "att.csv"
    assert main(["dataset", "--member", "single", "--flight", "attenuated", "--design", "factorial", "--q", "3",
                 "--out", str(data)]) == 0
    first, rest = data.read_text().split("\n", 1)
    meta = json.loads(first[len(CSV_MAGIC):])
    edited = tmp_path / "edited.csv"
    edited.write_text(CSV_MAGIC + json.dumps({**meta, "flight": flight}) + "\n" + rest)
    model = tmp_path / "model"
    assert main(["fit", "--data", str(edited), "--method", "linear", "--out", str(model)]) == 0
    capsys.readouterr()
    with pytest.raises(ValidationError, match=rf"the map's training data name the flight model {flight!r}, which is "
                                              r"not one of ballistic, attenuated, .*; refit on data naming a known "
                                              r"one, or pass flight="):
        Adapter(TaskMetaMap.load(model))
    assert Adapter(TaskMetaMap.load(model), flight="attenuated").flight == "attenuated"
    assert main(["adapt", "--model", str(model), "--r-m", "1.0", "--alpha-deg", "3", "--h-m", "0.9"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and str(model) in err and "Traceback" not in err and err.count("\n") == 1
