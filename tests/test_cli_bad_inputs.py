"""Every bad input gets one clear line and exit 2 (130/143 for an interrupt), never a traceback,
and nothing is written: the classes of issue 11, parametrised over the commands they apply to."""

import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dmpmanifold.tasks.throw.dataset as ds
from conftest import _FullFile, at_a_terminal, copy_fitted_throw_folder, dmpmanifold_command
from dmpmanifold import persistence
from dmpmanifold.cli import main
from dmpmanifold.data.tables import validate_table, write_table
from dmpmanifold.tasks.throw.columns import PARAMETER_COLUMNS, POSITIVE_COLUMNS
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.map import TaskMetaMap
from dmpmanifold.study.cache import StepCache

ADAPT = ["adapt", "--model", "model", "--r-m", "1.05", "--alpha-deg", "3", "--h-m", "0.9"]


@pytest.fixture(scope="module")
def files(fitted_throw_folder, tmp_path_factory):
    """Inputs shared by the cases: a training set, a model, calibration marks, bad tables."""
    d = copy_fitted_throw_folder(fitted_throw_folder, tmp_path_factory.mktemp("inputs"))
    (d / "marks.csv").write_text(
        "u_px,v_px,x_m,y_m\n100,100,0.8,-0.4\n500,100,1.6,-0.4\n500,400,1.6,0.4\n100,400,0.8,0.4\n300,250,1.2,0.0\n"
    )
    df = pd.read_csv(d / "train.csv", comment="#")
    bad = {
        "negative_R": df.assign(R_m=-df["R_m"]),
        "zero_h": df.assign(h_m=0.0),
        "negative_r": df.assign(r_m=np.where(np.arange(len(df)) == 7, -1.0, df["r_m"])),
        "mm_in_R": df.assign(R_m=1000 * df["R_m"]),
        "bool_h": df.assign(h_m=True),
    }
    for name, table in bad.items():
        write_table(table, d / f"{name}.csv", {"flight": "ballistic"})
    text = (d / "train.csv").read_text().split("\n", 1)[1]
    (d / "meta_list.csv").write_text("# dmpmanifold-dataset [1,2,3]\n" + text)
    return d


@pytest.fixture
def cwd(files, tmp_path, monkeypatch):
    """A fresh working folder holding links to the shared inputs; returns it."""
    for name in os.listdir(files):
        (tmp_path / name).symlink_to(files / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*"))


def refused(argv, folder, capsys, status=2, match=None, quiet=False):
    """Run ``argv``; assert exit ``status``, one stderr line (matching), nothing written, and
    (``quiet``) nothing on stdout: refused before any work that reports."""
    before = _tree(folder)
    rc = main(argv)
    captured = capsys.readouterr()
    err = captured.err.strip()
    if quiet:
        assert captured.out == "", captured.out
    assert rc == status, err
    assert "\n" not in err and "Traceback" not in err and err.startswith("dmpmanifold "), err
    if match:
        assert match in err, err
    assert _tree(folder) == before, "something was written"
    return err


# ----------------------------------------------------------------------------- output paths
# (command, output flag, extension of a good file name)
OUTPUTS = [
    (["dataset", "--design", "factorial", "--q", "3", "--out"], ".csv"),
    (["fit", "--method", "linear", "--data", "train.csv", "--out"], ""),
    (["analyze", "--data", "train.csv", "--out"], ""),
    (ADAPT + ["--trajectory"], ".csv"),
    (ADAPT + ["--joint-trajectory"], ".yaml"),
    (ADAPT + ["--plot"], ".png"),
    (["detect-landing", "--calibrate", "marks.csv", "--out"], ".json"),
    (["reproduce", "--quick", "--out"], ""),
]
_ids = ["dataset", "fit", "analyze", "adapt-trajectory", "adapt-joint", "adapt-plot", "calibrate", "reproduce"]


@pytest.mark.parametrize("argv,ext", OUTPUTS, ids=_ids)
def test_parent_is_a_file(cwd, capsys, argv, ext):
    refused(argv + [f"train.csv/x{ext}"], cwd, capsys, match="is a file, not a folder")


@pytest.mark.parametrize("argv,ext", OUTPUTS, ids=_ids)
def test_path_is_a_folder_or_a_foreign_file(cwd, capsys, argv, ext):
    (cwd / "adir").mkdir()
    (cwd / "adir" / "mine.txt").write_text("mine")
    (cwd / "notes.txt").write_text("mine")
    if ext:  # a file output: a folder is refused, and so is "."
        refused(argv + ["adir"], cwd, capsys)
        refused(argv + ["."], cwd, capsys)
    else:  # a folder output: an existing file is refused
        refused(argv + ["notes.txt"], cwd, capsys)
    if argv[0] == "fit":  # and a folder of the user's own files is never replaced
        refused(argv + ["adir"], cwd, capsys, match="not a dmpmanifold model folder")
    if argv[0] in ("analyze", "reproduce"):  # nor written into
        kind = "an analysis folder" if argv[0] == "analyze" else "a report folder"
        refused(argv + ["adir"], cwd, capsys, match=f"--out adir is not {kind}")
        refused(argv + ["."], cwd, capsys, match=f"--out . is not {kind}")
    assert (cwd / "notes.txt").read_text() == "mine" and (cwd / "adir" / "mine.txt").read_text() == "mine"


def test_fit_never_writes_over_its_training_data(cwd, capsys):
    (cwd / "train_copy.csv").write_bytes((cwd / "train.csv").read_bytes())
    refused(["fit", "--data", "train_copy.csv", "--out", "train_copy.csv"], cwd, capsys, match="is the training data")
    refused(["fit", "--data", "./train_copy.csv", "--out", str(cwd / "train_copy.csv")], cwd, capsys)


def test_adapt_checks_every_output_before_writing_any(cwd, capsys):
    refused(ADAPT + ["--trajectory", "T.csv", "--plot", "P.xyz"], cwd, capsys, match="--plot P.xyz")
    refused(ADAPT + ["--trajectory", "T.csv", "--joint-trajectory", "j.txt"], cwd, capsys, match=".json or .yaml")
    refused(ADAPT + ["--trajectory", "T.csv", "--plot", "T.csv"], cwd, capsys, match="same file")


# file outputs that go through dmpmanifold.persistence (the plot is written by matplotlib)
DISK = [o for o, i in zip(OUTPUTS, _ids) if i not in ("adapt-plot", "reproduce")]
_disk_ids = [i for i in _ids if i not in ("adapt-plot", "reproduce")]


@pytest.mark.parametrize("argv,ext", DISK, ids=_disk_ids)
def test_full_disk(cwd, capsys, full_disk, argv, ext):
    refused(argv + [f"out{ext}"], cwd, capsys, match="No space left on device")
    refused(argv + [f"new/sub/out{ext}"], cwd, capsys, match="No space left on device")  # no folders left either


@pytest.mark.parametrize("argv,ext", DISK, ids=_disk_ids)
def test_read_only_file_system(cwd, capsys, read_only_fs, argv, ext):
    refused(argv + [f"out{ext}"], cwd, capsys, match="Read-only file system")


def test_full_disk_keeps_an_existing_model_and_analysis(cwd, capsys, monkeypatch):
    assert main(["fit", "--method", "linear", "--data", "train.csv", "--out", "m"]) == 0
    assert main(["analyze", "--data", "train.csv", "--out", "an"]) == 0
    capsys.readouterr()
    real = persistence.os.fdopen
    monkeypatch.setattr(persistence.os, "fdopen", lambda fd, *a, **k: _FullFile(real(fd, *a, **k)))
    refused(["fit", "--method", "knn", "--data", "train.csv", "--out", "m"], cwd, capsys, match="No space")
    refused(["analyze", "--data", "train.csv", "--out", "an", "--seed", "3"], cwd, capsys, match="No space")
    monkeypatch.undo()
    assert TaskMetaMap.load(cwd / "m").method == "linear"


# ----------------------------------------------------------------------------- interrupts


def test_ctrl_c_during_dataset_is_one_line_and_writes_nothing(cwd, capsys, monkeypatch):
    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(ds, "simulate_dataset", interrupted)
    refused(["dataset", "--member", "single", "--design", "uniform", "--n", "50", "--seed", "0", "--out", "u.csv"],
            cwd, capsys, status=130, match="interrupted")


def _children(pid):
    out = set()
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                fields = Path(f"/proc/{name}/stat").read_bytes().rsplit(b")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[1]) == pid:
                out.add(int(name))
    return out


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_bytes().rsplit(b")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != b"Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
                         ids=["SIGINT", "SIGTERM"])
def test_interrupted_reproduce_exits_cleanly_and_leaves_no_workers(tmp_path, sig, status, word):
    proc = subprocess.Popen(
        dmpmanifold_command() + ["reproduce", "--quick", "--out", "r", "--jobs", "2", "--no-progress"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=at_a_terminal,
    )
    try:
        deadline = time.monotonic() + 120
        workers = set()
        while time.monotonic() < deadline and proc.poll() is None:
            workers = _children(proc.pid)
            if len(workers) >= 3:  # the resource tracker and two loky workers
                break
            time.sleep(0.2)
        assert len(workers) >= 3, "the study never started its workers"
        time.sleep(1.0)
        workers |= _children(proc.pid)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    assert err.strip() == f"dmpmanifold reproduce: {word}", err
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.2)
    assert not [p for p in workers if _alive(p)], "worker processes outlived the command"


# ----------------------------------------------------------------------------- cache and config


@settings(max_examples=40, deadline=None)
@given(junk=st.one_of(
    st.binary(max_size=64),
    st.recursive(st.none() | st.booleans() | st.integers() | st.text(max_size=5),
                 lambda s: st.lists(s, max_size=3) | st.dictionaries(st.text(max_size=5), s, max_size=3),
                 max_leaves=8).map(lambda v: json.dumps(v).encode()),
))
def test_a_damaged_cache_file_is_a_miss(tmp_path_factory, junk):
    cache = StepCache(tmp_path_factory.mktemp("cache"))
    cache.put("sizes", "k1", {"answer": 42})
    assert cache.get("sizes", "k1") == {"answer": 42}
    cache.path("sizes", "k1").write_bytes(junk)
    assert cache.get("sizes", "k1") is None
    cache.put("sizes", "k1", {"answer": 43})  # recomputed and stored again
    assert cache.get("sizes", "k1") == {"answer": 43} and cache.hits == 2


BAD_CONFIGS = {
    "[sizes]\nq = 5\n": "sizes.q",
    '[sizes]\nq = ["a"]\n': "sizes.q",
    "[sizes]\nq = [1, 3]\n": "sizes.q",
    # a value twice (the strike's study refused it; the throw's ran its units twice or merged them)
    "[sizes]\nq = [3, 3]\n": "sizes.q names a value twice",
    "[kernels]\nk = [2, 2]\n": "kernels.k names a value twice",
    "[dnn]\nneurons = [10, 10]\n": "dnn.neurons names a value twice",
    "test_n = -5\n": "test_n",
    'flights = ["ballistic", "moon"]\n': "flights",
    "seed = 1.5\n": "seed",
    "[dnn]\nlearning_rates = [0.01, -1]\n": "dnn.learning_rates",
    "[kernels]\nk = []\n": "kernels.k",
    '[table1]\nrobot_flight = "x"\n': "table1.robot_flight",
    "[sizes]\nn_kernels = { ballistic = 0 }\n": "sizes.n_kernels",
    "[quick]\nsizes_q = 5\n": "[quick]",
    "[complexity]\nn = 5\n": "complexity.n",
    "[kernels]\nwidth = 3\n": "unknown setting(s) ['kernels.width']",
    "seed = [\n": "not valid TOML",
}


@pytest.mark.parametrize("text,setting", list(BAD_CONFIGS.items()), ids=list(BAD_CONFIGS.values()))
def test_bad_study_config_is_refused_before_any_work(cwd, capsys, text, setting):
    (cwd / "study.toml").write_text(text)
    err = refused(["reproduce", "--config", "study.toml", "--out", "r"], cwd, capsys, match=setting)
    assert "study.toml" in err
    (cwd / "study.toml").write_bytes(b"\xff\xfe\x00junk")
    refused(["reproduce", "--config", "study.toml", "--out", "r"], cwd, capsys, match="study.toml")


# ----------------------------------------------------------------------------- sizes, jobs, noise


def _png_declaring(width, height):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")


SIZE_CASES = {
    "dataset-q": (["dataset", "--design", "factorial", "--q", "100000", "--out", "x.csv"], "limit of 1,000,000"),
    "dataset-n": (["dataset", "--design", "uniform", "--n", "1000000000000", "--seed", "0", "--out", "x.csv"], "limit"),
    "ranges-q": (["ranges", "--q", "1000"], "2 .. 51"),
    "dilate": (["detect-landing", "big.png", "--dilate-px", "100000"], "--dilate-px"),
    "big-png": (["detect-landing", "big.png"], "50000 x 50000"),
    "jobs-dataset": (["dataset", "--design", "factorial", "--q", "3", "--out", "x.csv", "--jobs", "-100"], "--jobs"),
    "jobs-zero": (["dataset", "--design", "factorial", "--q", "3", "--out", "x.csv", "--jobs", "0"], "--jobs"),
    "jobs-huge": (["dataset", "--design", "factorial", "--q", "3", "--out", "x.csv", "--jobs", "100000"], "--jobs"),
    "jobs-reproduce": (["reproduce", "--quick", "--out", "r", "--jobs", "-100"], "--jobs"),
    "sizes-empty": (["reproduce", "--quick", "--out", "r", "--sizes", ""], "--sizes"),
    "kernels-empty": (["reproduce", "--quick", "--out", "r", "--kernels", ","], "--kernels"),
    "flight-empty": (["reproduce", "--quick", "--out", "r", "--flight", ""], "--flight"),
    "sizes-one": (["reproduce", "--quick", "--out", "r", "--sizes", "1,3"], "sizes.q"),
    "color-by": (["analyze", "--data", "train.csv", "--out", "an", "--color-by", "zzz"], "zzz"),
    "stride": (ADAPT + ["--trajectory", "t.csv", "--stride", "0"], "--stride"),
}


@pytest.mark.parametrize("argv,match", list(SIZE_CASES.values()), ids=list(SIZE_CASES))
def test_sizes_jobs_and_noise_are_refused_up_front(cwd, capsys, argv, match):
    (cwd / "big.png").write_bytes(_png_declaring(50000, 50000))
    refused(argv, cwd, capsys, match=match)


# ----------------------------------------------------------------------------- tables and models

TABLES = {
    "negative_R": "R_m must be > 0",
    "zero_h": "h_m must be > 0",
    "negative_r": "r_m must be > 0 (a length), got -1 at data row 8 (the 8th after the header)",
    "mm_in_R": "implausible in m",
    "bool_h": "boolean",
    "meta_list": "must be a JSON object",
}


@pytest.mark.parametrize("name,match", list(TABLES.items()), ids=list(TABLES))
@pytest.mark.parametrize("command", ["fit", "evaluate", "analyze", "reproduce-robot-test"])
def test_tables_that_cannot_mean_what_they_say(cwd, capsys, name, match, command):
    data = f"{name}.csv"
    argv = {
        "fit": ["fit", "--data", data, "--out", "m"],
        "evaluate": ["evaluate", "--model", "model", "--data", data],
        "analyze": ["analyze", "--data", data, "--out", "an"],
        "reproduce-robot-test": ["reproduce", "--quick", "--out", "r", "--robot-test", data],
    }[command]
    refused(argv, cwd, capsys, match=match)


def test_crafted_model_files_are_one_line(cwd, capsys):
    shutil.copytree(cwd / "model", cwd / "bad", symlinks=False)
    (cwd / "bad" / "arrays.npz").write_bytes(b"")
    rec = json.loads((cwd / "bad" / "model.json").read_text())
    rec["sha256"] = persistence._digest(persistence._canonical(rec["meta"]), b"")
    (cwd / "bad" / "model.json").write_text(json.dumps(rec))
    for argv in (["adapt", "--model", "bad", "--r-m", "1.05", "--alpha-deg", "3", "--h-m", "0.9"],
                 ["evaluate", "--model", "bad", "--data", "train.csv"]):
        refused(argv, cwd, capsys, match="cannot be read as numpy arrays")
    (cwd / "bad" / "model.json").write_text("[" * 100_000 + "]" * 100_000)
    refused(["evaluate", "--model", "bad", "--data", "train.csv"], cwd, capsys, match="model.json")


_finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(col=st.sampled_from(POSITIVE_COLUMNS), row=st.integers(0, 4), value=_finite)
def test_validate_table_refuses_every_non_positive_length(col, row, value):
    table = pd.DataFrame({"R_m": [0.6] * 5, "beta_deg": [0.0] * 5, "h_m": [0.9] * 5, "r_m": [1.0] * 5, "alpha_deg": [1.0] * 5})
    table.loc[row, col] = value
    if 0 < value <= 50:
        validate_table(table, PARAMETER_COLUMNS, positive=POSITIVE_COLUMNS)
    else:
        with pytest.raises(ValidationError, match=col):
            validate_table(table, PARAMETER_COLUMNS, positive=POSITIVE_COLUMNS)


# ----------------------------------------------------------------------------- command line itself

def test_no_command_is_a_usage_error_with_the_help(capsys):
    assert main([]) == 2  # as `dmpmanifold nope`: a usage error, not 1
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("usage: dmpmanifold") and "evaluate" in err
    assert err.rstrip().splitlines()[-1] == "dmpmanifold: error: a command is required (see dmpmanifold --help)"
    assert main(["nope"]) == 2


def test_a_closed_stdout_pipe_ends_quietly_with_141():
    # the reader is gone before the command writes (`... | head -1` at its worst)
    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run([*dmpmanifold_command(), "simulate", "--R-m", "0.6", "--beta-deg", "10", "--h-m", "0.9",
                            "--json"], stdout=w, stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(w)
    assert p.returncode == 141, p.stderr  # 128 + SIGPIPE, the shell's convention
    assert p.stderr == ""  # no "Broken pipe" error line, no "Exception ignored" from the final flush


def test_a_broken_pipe_in_process_is_not_an_error_line(capsys, monkeypatch):
    class Closed:
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", Closed())
    assert main(["simulate", "--R-m", "0.6", "--beta-deg", "10", "--h-m", "0.9", "--json"]) == 141
    monkeypatch.undo()
    assert capsys.readouterr().err == ""


# ----------------------------------------------------------------------------- numbers as typed
# a value is refused in the unit and by the flag the user typed, not by the radians the command
# converted it to (alpha_rad, beta_rad)
@pytest.mark.parametrize("argv, match", [
    (["adapt", "--model", "model", "--r-m", "1.1", "--alpha-deg", "inf", "--h-m", "0.9"],
     "--alpha-deg must be a finite number, got inf"),
    (["adapt", "--model", "model", "--r-m", "1.1", "--alpha-deg", "nan", "--h-m", "0.9"],
     "--alpha-deg must be a finite number, got nan"),
    (["adapt", "--model", "model", "--r-m", "1.1", "--alpha-deg", "3", "--h-m", "inf"],
     "--h-m must be a finite number, got inf"),
    (["adapt", "--model", "model", "--r-m", "nan", "--alpha-deg", "3", "--h-m", "0.9"],
     "--r-m must be a finite number, got nan"),
    (["simulate", "--R-m", "0.6", "--beta-deg", "inf", "--h-m", "0.9"], "--beta-deg must be a finite number, got inf"),
    (["simulate", "--flight", "cell", "--R-m", "0.6", "--beta-deg", "inf", "--h-m", "0.9"],
     "--beta-deg must be a finite number, got inf"),
    (["simulate", "--flight", "cell", "--trials", "2", "--R-m", "0.6", "--beta-deg", "nan", "--h-m", "0.9"],
     "--beta-deg must be a finite number, got nan"),
    (["simulate", "--member", "far_c0", "--R-m", "inf", "--beta-deg", "0", "--h-m", "0.6"],
     "--R-m must be a finite number, got inf"),
], ids=["alpha-inf", "alpha-nan", "h-inf", "r-nan", "beta-inf", "cell-beta-inf", "trials-beta-nan", "member-R-inf"])
def test_a_number_that_is_not_finite_is_refused_by_its_flag(cwd, capsys, argv, match):
    err = refused(argv, cwd, capsys, match=match)
    assert "_rad" not in err, err


@pytest.mark.parametrize("alpha", ["1e301", "1e308", "1.7976931348623157e308", "-1e308"])
def test_a_huge_azimuth_in_degrees_is_refused_as_out_of_range_in_degrees(cwd, capsys, alpha):
    # 1e308 deg is 1.7e306 rad: it used to be refused as "alpha_rad has |value| above 1e+300"
    err = refused(["adapt", "--model", "model", "--r-m", "1.1", f"--alpha-deg={alpha}", "--h-m", "0.9"], cwd, capsys,
                  match="refused: outside the training range: alpha_deg ")
    assert "_rad" not in err and "overflow" not in err, err


# ----------------------------------------------------------------------------- simulate's seed

SIMULATE = ["simulate", "--R-m", "0.6", "--beta-deg", "0", "--h-m", "0.8"]


@pytest.mark.parametrize("extra", [["--flight", "cell"], ["--flight", "cell", "--trials", "2"]],
                         ids=["cell", "cell-trials"])
def test_simulate_refuses_a_negative_seed_naming_the_flag(cwd, capsys, extra):
    refused(SIMULATE + extra + ["--seed", "-1"], cwd, capsys,
            match="--seed must be a non-negative integer, got -1")


@pytest.mark.parametrize("flight", ["ballistic", "attenuated", "drag", "attenuated_drag", "mujoco"])
@pytest.mark.parametrize("trials", [[], ["--trials", "2"]], ids=["one", "trials"])
def test_simulate_refuses_a_seed_for_a_flight_that_draws_no_noise(cwd, capsys, flight, trials):
    # it was accepted and, with --trials, recorded as the throws' "seed" though no throw drew from it
    for seed in ("0", "5", "-1"):
        err = refused(SIMULATE + ["--flight", flight, *trials, "--seed", seed], cwd, capsys)
        assert err == (f"dmpmanifold simulate: error: --flight {flight} draws no noise, so it does not use --seed: "
                       "only --flight cell draws throw-to-throw noise"), err


def test_simulate_refuses_a_seed_for_a_member(cwd, capsys):
    err = refused(["simulate", "--member", "far_c0", "--R-m", "0.6", "--beta-deg", "0", "--h-m", "0.6", "--seed", "4"],
                  cwd, capsys)
    assert err == ("dmpmanifold simulate: error: --member far_c0 draws no noise, so it does not use --seed: a member "
                   "throws with an analytic flight model, the same throw every time"), err


def test_simulate_without_seed_records_seed_0_as_before(cwd, capsys):
    assert main(SIMULATE + ["--trials", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["seed"] == 0 and out["flight"] == "ballistic" and len(out["trials"]) == 2
    assert main(SIMULATE + ["--trials", "1"]) == 0
    assert "executor: ballistic, seed 0;" in capsys.readouterr().out
    assert main(["simulate", "--help"]) == 0
    text = "".join(capsys.readouterr().out.split())  # argparse wraps at spaces and hyphens alike
    assert "--seedN--flightcell:seedofthecell'sthrow-to-throwvariation" in text
    assert "refusedfortheotherflightsand--member,whichdrawnonoise" in text


def test_simulate_refuses_trials_for_a_member(cwd, capsys):
    err = refused(["simulate", "--member", "far_c0", "--R-m", "0.6", "--beta-deg", "0", "--h-m", "0.6",
                   "--trials", "3"], cwd, capsys, match="--trials does not apply to --member")
    assert "the same throw every time" in err


MEMBERS_LISTED = "near_r72, near_r36, near_l36, near_l72, far_r57, far_r28p5, far_c0, far_l28p5, far_l57"


def test_simulate_refuses_member_all_saying_why(cwd, capsys):
    # it was "too many values to unpack (expected 1)"
    err = refused(["simulate", "--member", "all", "--R-m", "0.6", "--beta-deg", "10", "--h-m", "0.9"], cwd, capsys)
    assert err == ("dmpmanifold simulate: error: --member all does not apply to simulate: it throws one endpoint with "
                   "one typical throw; name one member (e.g. far_c0) or single (the paper's single typical throw, the "
                   "default); dmpmanifold ranges reports every member"), err


@pytest.mark.parametrize("command, accepted", [
    (["simulate", "--R-m", "0.6", "--beta-deg", "10", "--h-m", "0.9"], "single"),
    (["dataset", "--design", "factorial", "--q", "2", "--out", "x.csv"], "all, single"),
])
def test_an_unknown_member_lists_what_the_command_takes(cwd, capsys, command, accepted):
    err = refused([*command, "--member", "bogus"], cwd, capsys)
    assert err == (f"dmpmanifold {command[0]}: error: --member: unknown throw member 'bogus'; members: "
                   f"{MEMBERS_LISTED} (or {accepted})"), err


def test_simulate_member_single_is_the_single_throw(cwd, capsys):
    # the value dataset --member takes for the paper's single throw, refused by simulate before
    for extra in ([], ["--trials", "2"], ["--flight", "drag"]):
        assert main(SIMULATE + ["--json", *extra]) == 0
        plain = json.loads(capsys.readouterr().out)
        assert main(SIMULATE + ["--json", "--member", "single", *extra]) == 0
        assert json.loads(capsys.readouterr().out) == plain
        assert "member" not in plain and plain["flight"] == (extra[1] if extra[:1] == ["--flight"] else "ballistic")


# ----------------------------------------------------------------------------- dataset's --cell-seed

@pytest.mark.parametrize("args, flight", [
    ([], "ballistic"),
    (["--flight", "mujoco"], "mujoco"),
    (["--flight", "drag", "--member", "far_c0"], "drag"),
    (["--library"], "ballistic"),
])
def test_dataset_refuses_cell_seed_for_a_flight_without_noise(cwd, capsys, args, flight):
    # as an unused design argument: recorded, it would claim a noise no throw drew
    err = refused(["dataset", "--design", "factorial", "--q", "2", "--cell-seed", "1", *args, "--out", "x.csv"],
                  cwd, capsys)
    assert err == (f"dmpmanifold dataset: error: --flight {flight} does not use --cell-seed: only --flight cell "
                   "draws throw-to-throw noise"), err


def test_dataset_refuses_a_negative_cell_seed_before_any_throw(cwd, capsys):
    refused(["dataset", "--flight", "cell", "--design", "robot", "--cell-seed", "-1", "--out", "x.csv"], cwd, capsys,
            match="dmpmanifold dataset: error: --cell-seed must be a non-negative integer, got -1")


def test_dataset_help_says_jobs_and_cell_seed_serve_the_cell(capsys):
    assert main(["dataset", "--help"]) == 0
    text = "".join(capsys.readouterr().out.split())  # argparse wraps at spaces and hyphens alike
    assert "workerprocessesfor--flightmujocoorcell" in text
    assert "--cell-seedN--flightcell:seedofthecell'sthrow-to-throwvariation" in text


def test_simulate_seed_reaches_the_cell_without_trials(cwd, capsys):
    def landing(*extra):
        assert main(SIMULATE + ["--flight", "cell", "--json", *extra]) == 0
        rec = json.loads(capsys.readouterr().out)
        return rec["trials"][0]["landing"]["r_m"] if "trials" in rec else rec["landing"]["r_m"]

    default, seed0, seed5 = landing(), landing("--seed", "0"), landing("--seed", "5")
    assert default == seed0  # the default seed is 0: its numbers are kept
    assert seed5 != seed0  # the seed reaches the cell's throw-to-throw variation
    # the single throw is trial 0 of --trials with the same seed (throw i draws from [seed, i])
    assert landing("--seed", "5", "--trials", "1") == seed5
    assert landing("--seed", "0", "--trials", "1") == seed0


# ----------------------------------------------------------------------------- evaluate's --model

def test_evaluate_names_a_missing_model_as_missing(cwd, capsys):
    refused(["evaluate", "--model", "nonexist", "--data", "train.csv"], cwd, capsys,
            match="--model nonexist does not exist")
    refused(["evaluate", "--model", "train.csv", "--data", "train.csv"], cwd, capsys,
            match="--model train.csv is not a folder")


def test_evaluate_refuses_library_data_for_a_single_throw_map(cwd, capsys):
    # no member is the paper's single typical throw: the single map scored on a member's rows gave
    # numbers (R off by 0.2 m) that meant nothing, without a word
    assert main(["dataset", "--member", "far_c0", "--design", "factorial", "--q", "2", "--out", "lib.csv"]) == 0
    assert main(["fit", "--task", "throw", "--data", "train.csv", "--out", "task_model"]) == 0
    capsys.readouterr()
    for model in ("model", "task_model"):  # the throw's own map and its map as a core task
        err = refused(["evaluate", "--model", model, "--data", "lib.csv"], cwd, capsys)
        assert err == (f"dmpmanifold evaluate: error: --data lib.csv is library data (column 'member' names members "
                       f"far_c0) and --model {model} is not a library member's map: each member is a typical motion "
                       "of its own, and its rows test its own map only; evaluate --model LIBRARY/members/NAME on these "
                       f"data (scored on the rows of member NAME), or {model} on single-throw data (dmpmanifold "
                       "dataset --member single)"), err


# ----------------------------------------------------------------------------- fit's training rows

def test_fit_refuses_training_rows_that_span_no_region(cwd, capsys):
    # 10 copies of one throw: the map "fitted" and missed R by half a metre on real targets
    lines = (cwd / "train.csv").read_text().splitlines()
    (cwd / "same.csv").write_text("\n".join(lines[:2] + [lines[7]] * 10) + "\n")
    r_m = pd.read_csv(cwd / "same.csv", comment="#")["r_m"].iloc[0]
    tail = (f"input column r_m has the same value {r_m:g} in every row: the inputs span no region, so the map would "
            "support no target (its support is the hull of the training inputs); use training data that vary r_m")
    for argv, source in ((["fit", "--data", "same.csv", "--out", "m"], "table"),
                         (["fit", "--method", "linear", "--data", "same.csv", "--out", "m"], "table"),
                         (["fit", "--task", "throw", "--data", "same.csv", "--out", "m"], "same.csv")):
        err = refused(argv, cwd, capsys)
        assert err.endswith(f"dmpmanifold fit: error: {source}: {tail}"), err


# ----------------------------------------------------------------------------- dataset's design arguments

@pytest.mark.parametrize("member", ["single", "far_c0", "all"])
@pytest.mark.parametrize("args, unused", [
    (["--design", "factorial", "--q", "2", "--seed", "7"], "--design factorial does not use --seed: it takes --q"),
    (["--design", "factorial", "--q", "2", "--n", "5"], "--design factorial does not use --n: it takes --q"),
    (["--design", "uniform", "--n", "5", "--seed", "1", "--q", "3"], "--design uniform does not use --q: it takes --n, --seed"),
], ids=["factorial-seed", "factorial-n", "uniform-q"])
def test_dataset_refuses_an_argument_the_design_does_not_use(cwd, capsys, member, args, unused):
    # the library's designs (--member) as the single throw's: a seed the factorial ignores would be
    # taken for the draw of the data
    err = refused(["dataset", "--member", member, *args, "--out", "x.csv"], cwd, capsys)
    assert err == f"dmpmanifold dataset: error: {unused}", err


@pytest.mark.parametrize("command, extra, match", [
    # fit: NumPy's "Seed must be between 0 and 2**32 - 1" came after the analysis, naming no flag
    ("fit", ["--seed", "-1"], "--seed must be a non-negative integer, got -1"),
    ("fit", ["--seed", str(2**32)], f"--seed must be at most 2**32 - 1 = {2**32 - 1}, got {2**32}"),
    ("fit", ["--task", "throw", "--seed", "-1"], "--seed must be a non-negative integer, got -1"),
    # analyze: "random_state must be an integer >= 0", and scikit-learn's LLE message for 2**32
    ("analyze", ["--seed", "-1"], "--seed must be a non-negative integer, got -1"),
    ("analyze", ["--seed", str(2**32)], f"--seed must be at most 2**32 - 1 = {2**32 - 1}, got {2**32}"),
])
def test_fit_and_analyze_check_their_seed_before_any_work(cwd, capsys, command, extra, match):
    # refused before any work (fit printed its "candidate input groups" line first)
    refused([command, "--data", "train.csv", "--out", "m", *extra], cwd, capsys, match=match, quiet=True)


def test_fit_with_analysis_groups_refuses_when_the_analysis_cannot_run(cwd, capsys):
    """`--input-groups analysis` asks for the PCA grouping: it used to fall back to Eq. 9 with a
    line on stdout and save that map as if asked for (auto still falls back)."""
    head = (cwd / "train.csv").read_text().splitlines()
    (cwd / "eight.csv").write_text("\n".join(head[:2 + 8]) + "\n")  # the magic line, the header, 8 rows
    refused(["fit", "--data", "eight.csv", "--out", "m", "--input-groups", "analysis"], cwd, capsys,
            match="--input-groups analysis: the PCA grouping of the training data is unavailable (too few rows: 8")
    assert main(["fit", "--data", "eight.csv", "--out", "m"]) == 0  # auto: Eq. 9, said on stdout
    assert "analysis grouping unavailable" in capsys.readouterr().out


def test_a_map_without_the_whole_endpoint_fits_with_a_note_and_evaluate_says_what_it_cannot(cwd, capsys):
    """``fit --outputs R_m`` (beta_deg neither input nor output) ended in a traceback,
    ``KeyError: 'beta_deg'``, from the default map's re-thrown selection; ``evaluate`` of such a
    map (fitted with --method linear) the same."""
    assert main(["fit", "--data", "train.csv", "--inputs", "r_m,h_m", "--outputs", "R_m", "--out", "partial"]) == 0
    out = capsys.readouterr().out
    assert "fitted kernel map r_m,h_m -> R_m on 125 rows; wrote partial" in out
    assert "note: the map gives no beta_deg (neither input nor output), so it plans no throw" in out
    assert main(["fit", "--data", "train.csv", "--outputs", "R_m", "--method", "linear", "--out", "partial2"]) == 0
    capsys.readouterr()
    refused(["evaluate", "--model", "partial2", "--data", "train.csv"], cwd, capsys,
            match="partial2: the map gives no beta_deg (neither input nor output), so its plans cannot be re-thrown; "
                  "pass --no-rethrow for its meta errors")
    assert main(["evaluate", "--model", "partial2", "--data", "train.csv", "--no-rethrow", "--json"]) == 0
    assert set(json.loads(capsys.readouterr().out)["meta_errors"]) == {"R_m"}
    model = TaskMetaMap.load(cwd / "partial2")
    assert model.endpoint_missing == ("beta_deg",)
    with pytest.raises(ValidationError, match=r"the map gives no beta_deg \(neither input nor output\): it predicts "
                                              r"R_m only, not a throw's endpoint \(R_m, beta_deg, h_m\)"):
        model.predict_meta([1.0], [0.1], [0.9])
