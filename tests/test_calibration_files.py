"""Detect-landing calibration files handed over by someone else: a file save could not have
written is refused naming the file and the problem, never used to map a landing."""

from __future__ import annotations

import json

import pytest

from dmpmanifold.cli import main
from dmpmanifold.tasks.throw.vision import Calibration, CalibrationFileError, PinholeCamera


def _edited(saved_calibration, tmp_path, edit):
    record = json.loads(saved_calibration.read_text())
    edit(record)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(record))
    return path


def test_the_saved_file_loads_as_it_was(saved_calibration):
    cal = Calibration.load(saved_calibration)
    assert cal.floor_rms_m == json.loads(saved_calibration.read_text())["floor_rms_m"] > 1e-4


@pytest.mark.parametrize("what, edit", [
    ("homography", lambda r: r["homography"][0].__setitem__(0, 5.0)),  # landings 1707 m out
    ("a mark", lambda r: r["points"][0].__setitem__("x_m", 1000 * r["points"][0]["x_m"])),  # typed in mm
])
def test_a_homography_that_does_not_map_its_points_is_refused(saved_calibration, tmp_path, what, edit):
    path = _edited(saved_calibration, tmp_path, edit)
    with pytest.raises(CalibrationFileError, match=r"is malformed: homography and points disagree: the homography "
                                                   r"maps the points with a floor rms of [0-9.e+-]+ m, the file "
                                                   r"records floor_rms_m [0-9.e+-]+ m \(one was edited\)") as err:
        Calibration.load(path)
    assert str(path) in str(err.value)


def test_detect_landing_refuses_an_edited_calibration(saved_calibration, tmp_path, capsys):
    import cv2

    from dmpmanifold.tasks.throw.vision import render_synthetic

    image = tmp_path / "ball.png"
    cv2.imwrite(str(image), render_synthetic((1.1, 0.2), PinholeCamera.overhead()).image)
    assert main(["detect-landing", str(image), "--calibration", str(saved_calibration), "--json"]) == 0
    assert abs(json.loads(capsys.readouterr().out)["landing"]["r_m"] - 1.118) < 0.01
    path = _edited(saved_calibration, tmp_path, lambda r: r["homography"][0].__setitem__(0, 5.0))
    assert main(["detect-landing", str(image), "--calibration", str(path), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "homography and points disagree" in err and err.count("\n") == 1



def test_deeply_nested_json_is_refused_not_a_traceback(tmp_path, capsys):
    import cv2

    from dmpmanifold.tasks.throw.vision import render_synthetic

    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(CalibrationFileError, match="is nested too deeply to be a calibration record") as err:
        Calibration.load(path)
    assert str(path) in str(err.value)
    image = tmp_path / "ball.png"
    cv2.imwrite(str(image), render_synthetic((1.1, 0.2), PinholeCamera.overhead()).image)
    assert main(["detect-landing", str(image), "--calibration", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "nested too deeply" in err and "Traceback" not in err and err.count("\n") == 1


def test_a_folder_or_device_given_as_calibration_is_named_as_such(tmp_path):
    (tmp_path / "cal").mkdir()
    with pytest.raises(CalibrationFileError, match=r"'.*cal' is a folder, not a calibration file"):
        Calibration.load(tmp_path / "cal")
    with pytest.raises(CalibrationFileError, match=r"calibration file '/dev/null' is not a regular file"):
        Calibration.load("/dev/null")
    with pytest.raises(CalibrationFileError, match=r"'.*missing.json' does not exist"):
        Calibration.load(tmp_path / "missing.json")
