"""save_bundle refuses NaN or infinity in its meta record with a ValidationError naming the entry.

It raised json's plain ValueError ("Out of range float values are not JSON compliant"), which
named neither the entry nor the model, and which callers catching ValidationError let through.
"""

import math

import numpy as np
import pytest

from dmpmanifold import persistence as P
from dmpmanifold.errors import ValidationError


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_a_nonfinite_meta_entry_is_refused_naming_its_path(tmp_path, bad):
    meta = {"name": "m", "task": {"box": [0.5, bad], "n": 3}}
    with pytest.raises(ValidationError) as info:
        P.save_bundle(tmp_path / "model", "DMP", 1, meta, {"w": np.zeros(2)})
    msg = str(info.value)
    assert msg.startswith("meta['task']['box'][1] must be a finite number (JSON has no NaN or infinity), got ")
    assert repr(float(bad)) in msg and "\n" not in msg
    assert not (tmp_path / "model").exists()
    assert list(tmp_path.iterdir()) == []  # no temporary folder left either


def test_an_existing_model_is_left_as_it_was(tmp_path):
    target = tmp_path / "model"
    P.save_bundle(target, "DMP", 1, {"x": 1.0}, {"w": np.ones(2)})
    before = {p.name: p.read_bytes() for p in target.iterdir()}
    with pytest.raises(ValidationError, match=r"^meta\['x'\] must be a finite number"):
        P.save_bundle(target, "DMP", 1, {"x": math.nan}, {"w": np.ones(2)})
    assert {p.name: p.read_bytes() for p in target.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]


def test_a_finite_record_still_saves(tmp_path):
    P.save_bundle(tmp_path / "model", "DMP", 1, {"task": {"box": [0.5, 1e308, -0.0]}}, {"w": np.zeros(1)})
    assert (tmp_path / "model").is_dir()


def test_a_circular_record_keeps_jsons_own_error(tmp_path):
    meta = {"a": [1.0]}
    meta["a"].append(meta)
    with pytest.raises(ValueError, match="Circular reference"):
        P.save_bundle(tmp_path / "model", "DMP", 1, meta, {})
    assert list(tmp_path.iterdir()) == []
