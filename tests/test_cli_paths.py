"""Every CLI command that writes takes a relative output path, run from the working folder
(the way a user types it), and what it writes is readable by others under umask 022."""

import json
import os
import stat

import numpy as np
import pytest

from conftest import copy_fitted_throw_folder
from dmpmanifold.cli import main
from dmpmanifold.data.tables import read_table
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.tasks.throw.vision.calibration import Calibration


@pytest.fixture(scope="module")
def work(fitted_throw_folder, tmp_path_factory):
    """A working folder with a 125-throw factorial set and a kernel map fitted on it."""
    return copy_fitted_throw_folder(fitted_throw_folder, tmp_path_factory.mktemp("work"))


@pytest.fixture
def in_work(work, monkeypatch):
    monkeypatch.chdir(work)
    old = os.umask(0o022)
    yield work
    os.umask(old)


def _mode(p):
    return stat.S_IMODE(p.stat().st_mode)


def test_dataset_relative_out_csv_and_parquet(in_work):
    assert main(["dataset", "--member", "single", "--design", "uniform", "--n", "20", "--seed", "1", "--out", "sets/u.parquet"]) == 0
    df, meta = read_table(in_work / "sets" / "u.parquet")
    assert len(df) == 20 and meta["design"] == "uniform"
    assert main(["dataset", "--design", "robot", "--out", "robot.csv"]) == 0
    assert len(read_table(in_work / "robot.csv")[0]) == 45
    assert _mode(in_work / "robot.csv") == 0o644 and _mode(in_work / "sets" / "u.parquet") == 0o644


def test_fit_relative_out_replaces_only_its_own_model(in_work):
    assert main(["fit", "--method", "linear", "--data", "train.csv", "--out", "maps/lin"]) == 0
    m = TaskMetaMap.load(in_work / "maps" / "lin")
    assert m.method == "linear" and _mode(in_work / "maps" / "lin") == 0o755
    assert _mode(in_work / "maps" / "lin" / "model.json") == 0o644
    assert main(["fit", "--method", "knn", "--data", "train.csv", "--out", "maps/lin"]) == 0  # a model: replaced
    assert TaskMetaMap.load(in_work / "maps" / "lin").method == "knn"


def test_analyze_relative_out(in_work, capsys):
    assert main(["analyze", "--data", "train.csv", "--out", "an/ballistic"]) == 0
    out = in_work / "an" / "ballistic"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["columns"] == ["R_m", "beta_deg", "h_m", "r_m", "alpha_deg"]
    assert {"fig4_explained_variance.png", "fig5_loadings.png", "fig6_embeddings.png", "embedding.csv"} <= set(os.listdir(out))
    assert "R_m, beta_deg, h_m, r_m, alpha_deg" in capsys.readouterr().err  # which columns it used
    assert _mode(out) == 0o755 and _mode(out / "summary.json") == 0o644
    assert not [n for n in os.listdir(in_work / "an") if n.startswith(".")]  # no temporary left


def test_adapt_relative_outputs(in_work):
    args = ["adapt", "--model", "model", "--r-m", "1.05", "--alpha-deg", "3", "--h-m", "0.9", "--json"]
    assert main(args + ["--trajectory", "out/t.csv", "--joint-trajectory", "out/j.yaml", "--plot", "out/p.png"]) == 0
    out = in_work / "out"
    assert sorted(os.listdir(out)) == ["j.yaml", "p.png", "t.csv"]
    assert (out / "t.csv").read_text().startswith("t_s,x_m,y_m,z_m")
    assert (out / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert all(_mode(out / n) == 0o644 for n in os.listdir(out))


def test_detect_landing_calibrate_relative_out(in_work):
    (in_work / "marks.csv").write_text(
        "u_px,v_px,x_m,y_m\n100,100,0.8,-0.4\n500,100,1.6,-0.4\n500,400,1.6,0.4\n100,400,0.8,0.4\n300,250,1.2,0.0\n"
    )
    assert main(["detect-landing", "--calibrate", "marks.csv", "--out", "cal/cal.json"]) == 0
    cal = Calibration.load(in_work / "cal" / "cal.json")
    assert np.ravel(cal.pixel_to_floor([[500, 400]])) == pytest.approx([1.6, 0.4], abs=1e-6)
    assert _mode(in_work / "cal" / "cal.json") == 0o644


def test_simulate_writes_nothing(in_work, capsys):
    before = set(os.listdir(in_work))
    assert main(["simulate", "--R-m", "0.6", "--beta-deg", "10", "--h-m", "0.9", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["landing"]["r_m"] > 0.6
    assert set(os.listdir(in_work)) == before
