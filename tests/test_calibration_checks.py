"""A calibration file's reprojection_rms_px is checked on load, and a file of any size is not read whole."""

from __future__ import annotations

import json

import pytest

from dmpmanifold.tasks.throw.vision import Calibration, CalibrationFileError
from dmpmanifold.tasks.throw.vision.calibration import MAX_CALIBRATION_BYTES


def _with_rms(saved_calibration, tmp_path, value):
    text = saved_calibration.read_text()
    record = json.loads(text)
    record["reprojection_rms_px"] = "@"
    path = tmp_path / "edited.json"
    # written by hand: json.dumps cannot write NaN as a bare token or an integer past the floats
    path.write_text(json.dumps(record).replace('"@"', value))
    return path


@pytest.mark.parametrize("value", ["-1.0", "NaN", "Infinity", "true", '"0.3"', "1" + "0" * 400])
def test_a_reprojection_rms_that_is_no_distance_is_refused(saved_calibration, tmp_path, value):
    # was replaced by the recomputed value without a look
    path = _with_rms(saved_calibration, tmp_path, value)
    with pytest.raises(CalibrationFileError, match=r"is malformed: reprojection_rms_px must be a finite distance "
                                                   r">= 0 px, got ") as err:
        Calibration.load(path)
    assert str(path) in str(err.value)


def test_an_absurd_reprojection_rms_is_refused_as_disagreeing(saved_calibration, tmp_path):
    path = _with_rms(saved_calibration, tmp_path, "1e9")
    with pytest.raises(CalibrationFileError, match=r"is malformed: homography and points disagree: the homography "
                                                   r"maps the points with a reprojection rms of [0-9.e+-]+ px, the "
                                                   r"file records reprojection_rms_px 1e\+09 px \(one was edited\)"):
        Calibration.load(path)


def test_the_saved_rms_and_a_file_without_it_load(saved_calibration, tmp_path):
    cal = Calibration.load(saved_calibration)
    assert cal.reprojection_rms_px == json.loads(saved_calibration.read_text())["reprojection_rms_px"] > 0.1
    record = json.loads(saved_calibration.read_text())
    del record["reprojection_rms_px"]
    (tmp_path / "old.json").write_text(json.dumps(record))
    assert Calibration.load(tmp_path / "old.json").reprojection_rms_px == cal.reprojection_rms_px
    assert saved_calibration.stat().st_size < MAX_CALIBRATION_BYTES / 100


def test_a_file_larger_than_any_calibration_is_refused_before_reading(tmp_path):
    path = tmp_path / "video.json"
    with path.open("wb") as fh:  # sparse: no 10 MiB written to the disk
        fh.truncate(MAX_CALIBRATION_BYTES + 1)
    with pytest.raises(CalibrationFileError, match=r"^calibration file '.*video\.json' is 10\.0 MiB, more than any "
                                                   r"calibration \(limit 10 MiB; one of a hundred marks is about "
                                                   r"15 kB\): is it the right file\?$"):
        Calibration.load(path)
