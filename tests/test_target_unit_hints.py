"""A target refused outside the learned range says which unit would put it inside: r_m 1000
(mm), --target phi_deg=0.4 (radians), plan(alpha_rad=20) (degrees). The refusal used to name
only the range, leaving the user to guess the slip."""

import re
from pathlib import Path

import numpy as np
import pytest

from dmpmanifold.core.adapter import TaskAdapter
from dmpmanifold.core.file_task import FileTask
from dmpmanifold.core.spaces import target_slip_hint
from dmpmanifold.core.task_map import TaskMap
from dmpmanifold.data.tables import read_table
from dmpmanifold.errors import OutOfManifoldError
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap

REACH2D = Path(__file__).resolve().parents[1] / "examples" / "reach2d"


@pytest.mark.parametrize("name, value, low, high, radians_asked, words", [
    ("r_m", 1000.0, 0.6, 1.6, False, "; is r_m in mm? 1000 mm is 1 m, inside the range"),
    ("r_m", 105.0, 0.6, 1.6, False, "; is r_m in cm? 105 cm is 1.05 m, inside the range"),
    ("phi_deg", 0.4, 16.4, 39.7, False, "; is phi_deg in radians? 0.4 rad is 22.92 deg, inside the range"),
    ("tau_s", 800.0, 0.5, 1.1, False, "; is tau_s in ms? 800 ms is 0.8 s, inside the range"),
    ("alpha_deg", float(np.rad2deg(20.0)), -26.4, 26.4, True,
     "; were degrees given for alpha_rad? alpha_rad = 20 is 1146 deg; 20 deg is inside the range"),
    ("alpha_deg", float(np.rad2deg(20.0)), -26.4, 26.4, False, ""),  # an API in degrees: no such slip
    ("r_m", 5.0, 0.6, 1.6, False, ""),                                # in no unit inside
    ("phi_deg", 2000.0, 16.4, 39.7, False, ""),
])
def test_the_hint_names_the_unit_that_puts_the_value_inside(name, value, low, high, radians_asked, words):
    assert target_slip_hint(name, value, low, high, radians_asked=radians_asked) == words


@pytest.fixture(scope="module")
def throw_adapter():
    table, _ = simulate_dataset("factorial", "ballistic", q=3)
    return Adapter(TaskMetaMap("linear").fit(table))


def test_a_throw_target_in_mm_or_degrees_is_refused_with_the_unit(throw_adapter):
    with pytest.raises(OutOfManifoldError, match=re.escape(
            "r_m 1000 outside [0.6164, 1.6] (beyond the extrapolation limit of 10 training spans); "
            "is r_m in mm? 1000 mm is 1 m, inside the range; nearest")):
        throw_adapter.plan(1000.0, 0.05, h_m=0.9)
    with pytest.raises(OutOfManifoldError, match=re.escape(
            "were degrees given for alpha_rad? alpha_rad = 20 is 1146 deg; 20 deg is inside the range; nearest")):
        throw_adapter.plan(1.0, 20.0, h_m=0.9)


def test_a_file_task_target_in_radians_is_refused_with_the_unit():
    task = FileTask.from_toml(REACH2D / "task.toml")
    measured, _ = read_table(REACH2D / "measured.csv")
    adapter = TaskAdapter(TaskMap(task, "linear").fit(measured))
    with pytest.raises(OutOfManifoldError) as info:
        adapter.plan(d_m=1.3, phi_deg=0.4)
    assert re.search(r"phi_deg = 0\.4 is outside the learned range \[[0-9.]+, [0-9.]+\]; is phi_deg in radians\? "
                     r"0\.4 rad is 22\.92 deg, inside the range; nearest supported target", str(info.value))


@pytest.mark.parametrize("R, beta, h, box, words", [
    (0.6, 10.0, 0.9, True, "beta_deg = 572.958 deg (throw 0) is outside the meta-parameter box [-45, 45] deg; "
                           "were degrees given for beta_rad? beta_rad = 10 is 573 deg; 10 deg is inside the box"),
    (600.0, 0.1, 0.9, True, "R_m = 600 m (throw 0) is outside the meta-parameter box [0.5, 0.7] m; "
                            "is R_m in mm? 600 mm is 0.6 m, inside the box"),
    (0.6, 0.1, 90.0, True, "h_m = 90 m (throw 0) is outside the meta-parameter box [0.4, 1.4] m; "
                           "is h_m in cm? 90 cm is 0.9 m, inside the box"),
    (0.6, 0.1, 2.0, True, "h_m = 2 m (throw 0) is outside the meta-parameter box [0.4, 1.4] m"),
    # outside the box the one message named no value ("R_m and h_m must be > 0 and |beta| < 90 deg")
    (0.6, 10.0, 0.9, False, "beta_deg = 572.958 deg (throw 0) must be within (-90, 90) deg; were degrees given "
                            "for beta_rad? beta_rad = 10 is 573 deg; 10 deg is inside the range"),
    (0.6, 0.1, -1.0, False, "h_m = -1 m (throw 0) must be > 0"),
])
def test_simulate_throws_says_which_value_and_which_unit(R, beta, h, box, words):
    from dmpmanifold.errors import OutOfRangeError
    from dmpmanifold.tasks.throw.simulate import simulate_throws

    with pytest.raises(OutOfRangeError) as info:
        simulate_throws([R], [beta], [h], enforce_box=box)
    assert str(info.value) == words
