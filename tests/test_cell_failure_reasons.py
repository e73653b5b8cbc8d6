"""A throw with no outcome says why: ThrowResult.reason, the data set's counts by reason, simulate's text and JSON.

The robot cell's camera does not find the ball of a low throw (h = 0.4 m, seed 1: it lands near
the base, r ~0.42-0.52 m); ``dataset`` said only "9 failed throw(s) dropped" and ``simulate``
printed NaN for every field, the release included, with no reason.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dmpmanifold.cli import main
from dmpmanifold.data.tables import read_table
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw import executors
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.executors import FlightExecutor, MujocoThrowCell, executor_for
from dmpmanifold.tasks.throw import results as throw_results
from dmpmanifold.tasks.throw.results import ThrowResult
from dmpmanifold.tasks.throw.simulate import simulate_throws

# the QA pass's throw: released, landed, and not found by the camera
MISSED = dict(R_m=0.5, beta_deg=0.0, h_m=0.4, seed=1)
NO_BALL = "NoBallError: no ball found: 2 red blob(s) of implausible size or shape"


class CameraMissesLowThrows(FlightExecutor):
    """Ballistic throws, but a throw below h = 0.6 m is lost as the cell's camera loses it (fast stand-in)."""

    def __init__(self) -> None:
        super().__init__("ballistic")
        self.name = "lossy"

    def throw_batch(self, R, beta, h, *, task, enforce_box=True, seed=None):
        res = super().throw_batch(R, beta, h, task=task, enforce_box=enforce_box, seed=seed)
        lost = h < 0.6
        r, alpha = res.r.copy(), res.alpha.copy()
        r[lost] = alpha[lost] = np.nan
        why = tuple(f"{NO_BALL}: area {i} px" if x else "" for i, x in enumerate(lost))
        return ThrowResult(**{**res.__dict__, "r": r, "alpha": alpha, "flight": self.name, "reason": why})


@pytest.fixture(scope="module")
def missed():
    """The robot cell's throw the camera does not find (one MuJoCo throw, rendered)."""
    return simulate_throws([MISSED["R_m"]], [math.radians(MISSED["beta_deg"])], [MISSED["h_m"]], flight="cell",
                           seed=MISSED["seed"])


def test_throw_result_without_a_reason_is_what_it_was_and_a_bad_one_is_refused():
    res = simulate_throws([0.6, 0.55], [0.0, 0.1], [0.9, 0.5])
    assert res.reason == ("", "") and res.failures() == []
    with pytest.raises(ValidationError, match=r"ThrowResult reason must be 2 string\(s\), one per throw"):
        ThrowResult(**{**res.__dict__, "reason": ("why",)})
    with pytest.raises(ValidationError, match="ThrowResult reason must be 2 string"):
        ThrowResult(**{**res.__dict__, "reason": "ab"})  # a string is no sequence of reasons


def test_reasons_group_into_short_classes_in_the_order_they_came():
    assert throw_results.reason_class(f"{NO_BALL}: area 15 px") == "the camera found no ball"
    assert throw_results.reason_class("EngineError: the ball did not leave the cup") == "the ball did not leave the cup"
    assert throw_results.reason_class("the arm cannot follow the throw to R = 0.9 m: joint 2 limit") == \
        "the arm cannot follow the throw"
    assert throw_results.reason_class("") == throw_results.NO_REASON
    assert throw_results.reason_class("GripperFault: jaw open") == "GripperFault"  # a user executor's own words
    counts = throw_results.failure_counts([(3, "EngineError: the ball did not leave the cup"), (5, f"{NO_BALL}: a"),
                             (8, f"{NO_BALL}: b")])
    assert list(counts) == ["the ball did not leave the cup", "the camera found no ball"]
    assert counts["the camera found no ball"] == (2, 5, f"{NO_BALL}: a")


def test_the_cell_says_why_a_ball_the_camera_missed_has_no_landing(missed):
    assert not missed.ok[0]
    assert missed.reason[0].startswith(NO_BALL)
    assert np.isnan(missed.r[0]) and np.isnan(missed.alpha[0])


def test_the_cell_keeps_the_release_of_a_ball_the_camera_missed(missed):
    # released (the cell saw the ball leave the cup): the release state is the cell's own
    assert np.isfinite(missed.release_time[0]) and 2.0 < missed.release_time[0] < 5.0
    assert np.all(np.isfinite(missed.release_position[0])) and np.all(np.isfinite(missed.release_velocity[0]))
    # the landing is the camera's: none
    assert np.isnan(missed.r[0]) and np.isnan(missed.alpha[0]) and np.isnan(missed.flight_time[0])
    assert np.all(np.isnan(missed.landing_position[0]))
    # and a data set still drops it
    assert len(missed.to_frame().dropna()) == 0


def test_the_engine_says_why_a_throw_was_not_simulated():
    res = MujocoThrowCell(on_unreachable="nan").throws([0.6, 1.6], [0.0, 0.0], [0.9, 0.9], enforce_box=False)
    assert res.reason[0] == ""
    assert not res.ok[1] and "the arm cannot follow" in res.reason[1]


def test_dataset_counts_its_dropped_throws_by_reason(tmp_path):
    df, meta = simulate_dataset("factorial", q=3, executor=CameraMissesLowThrows())
    n_low = 9  # h = 0.4 m, one of the three levels of the 3^3 grid
    assert meta["n_failed"] == n_low and meta["n"] == 27 - n_low
    assert meta["failed_reasons"] == {"the camera found no ball": n_low}
    first = df.attrs["failures"]["the camera found no ball"]
    assert first["count"] == n_low and first["first_h_m"] == pytest.approx(0.4)
    assert first["first_reason"] == f"{NO_BALL}: area {first['first_throw']} px"
    # a complete data set records what it always did: no reasons
    _, complete = simulate_dataset("factorial", q=3)
    assert "failed_reasons" not in complete and "n_failed" not in complete


def test_cli_dataset_prints_and_records_why_throws_were_dropped(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(executors, "executor_for", lambda flight, **kw: CameraMissesLowThrows())
    out_csv = tmp_path / "lossy.csv"
    assert main(["dataset", "--design", "factorial", "--q", "3", "--member", "single", "--out", str(out_csv)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "9 failed throw(s) dropped: 9 the camera found no ball) to" in lines[0]
    assert lines[1].startswith("  the camera found no ball: 9 throw(s); the first, throw ")
    assert f"h = 0.400 m): {NO_BALL}: area " in lines[1]
    _, meta = read_table(out_csv)
    assert meta["n_failed"] == 9 and meta["failed_reasons"] == {"the camera found no ball": 9}


def test_cli_simulate_json_gives_the_reason_and_the_release_of_a_missed_throw(capsys):
    args = ["simulate", "--flight", "cell", "--R-m", str(MISSED["R_m"]), "--beta-deg", str(MISSED["beta_deg"]),
            "--h-m", str(MISSED["h_m"]), "--seed", str(MISSED["seed"])]
    assert main([*args, "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["reason"].startswith(NO_BALL)
    assert rec["landing"]["r_m"] is None
    assert rec["release"]["time_s"] is not None and rec["release"]["speed_mps"] > 0  # the ball was released


def test_cli_simulate_text_says_why_there_is_no_landing(monkeypatch, capsys):
    monkeypatch.setattr(executors, "executor_for", lambda flight, **kw: CameraMissesLowThrows())
    assert main(["simulate", "--R-m", "0.6", "--beta-deg", "0", "--h-m", "0.5"]) == 0
    out = capsys.readouterr().out
    assert f"landing:      none, the camera found no ball ({NO_BALL}: area 0 px)" in out
    assert "nan" not in out.splitlines()[2]  # the release of this throw is known
    # a throw that landed prints as it always did, and its JSON reason is null
    monkeypatch.setattr(executors, "executor_for", executor_for)
    assert main(["simulate", "--R-m", "0.6", "--beta-deg", "0", "--h-m", "0.9", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["reason"] is None
