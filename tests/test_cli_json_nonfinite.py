"""``--json`` output of a value without an outcome is ``null``: the robot cell's throws at
h 0.4 m never land (NaN), and ``simulate --flight cell ... --json`` stopped with "Out of range
float values are not JSON compliant: nan", printing nothing, where the text output printed the
rows with nan."""

from __future__ import annotations

import json

import numpy as np

from dmpmanifold.cli import main
from dmpmanifold.cli._common import print_json


def test_print_json_writes_nan_and_infinity_as_null(capsys):
    print_json({"r_m": float("nan"), "v": np.array([np.inf, 1.5, -np.inf]), "n": np.int64(3)})
    assert json.loads(capsys.readouterr().out) == {"r_m": None, "v": [None, 1.5, None], "n": 3}


def test_a_cell_throw_that_does_not_land_is_null_in_the_json(capsys):
    argv = ["simulate", "--flight", "cell", "--R-m", "0.5", "--beta-deg", "0", "--h-m", "0.4", "--seed", "1",
            "--trials", "1"]
    assert main(argv) == 0
    assert "nan" in capsys.readouterr().out  # the text rows: this throw has no landing
    assert main(argv + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trials"][0]["landing"]["r_m"] is None
    # the camera missed a ball that was released and landed: the release is the cell's, the reason says so
    assert out["trials"][0]["release"]["time_s"] > 0 and out["trials"][0]["reason"].startswith("NoBallError: ")
    assert out["plan"]["landing"]["r_m"] > 0.5  # the plan's own landing is a number
