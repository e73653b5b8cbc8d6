"""Table I's model-against-robot comparison: what explains a map from simulation that misses.

The attenuated model (Eq. 6) speeds every release up by (1 + exp(.))(1 + cos beta) >= 1.7 over
the box; a robot that throws as the DMP's profile prescribes (the ballistic model, or MuJoCo's
HP6) is then thrown farther by the model than by itself, and the map plans shorter throws.
"""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.evaluation import beyond_bounds
from dmpmanifold.tasks.throw.study import report
from dmpmanifold.tasks.throw.study.steps import model_vs_robot


@pytest.fixture(scope="module")
def ballistic_robot_test():
    # a stand-in robot that is exactly the ballistic model, on the study's 12 robot test targets
    df, _ = simulate_dataset("robot_test", "ballistic", seed=12)
    return df


def test_a_model_against_itself_gives_ratios_of_one(ballistic_robot_test):
    vs = model_vs_robot(ballistic_robot_test, "ballistic")
    assert len(vs["release_speed_ratio"]) == len(vs["r_ratio"]) == 12
    np.testing.assert_allclose(vs["release_speed_ratio"], 1.0, rtol=1e-12)
    np.testing.assert_allclose(vs["r_ratio"], 1.0, rtol=1e-12)


def test_the_attenuated_model_throws_faster_and_farther_than_a_ballistic_robot(ballistic_robot_test):
    vs = model_vs_robot(ballistic_robot_test, "attenuated")
    speed, radius = np.array(vs["release_speed_ratio"]), np.array(vs["r_ratio"])
    # Eq. 6's factor: (1 + exp(-(R_max - R) / c_w)) (1 + cos beta) > 1 + cos 10 deg at the test betas
    assert np.all(speed > 1 + np.cos(np.deg2rad(10.0)) - 1e-9)
    assert np.all(radius > 1.0)


def test_a_test_file_without_release_speeds_or_with_endpoints_outside_the_box(ballistic_robot_test):
    measured = ballistic_robot_test.drop(columns=["release_speed_mps"]).copy()
    measured.loc[0, "R_m"] = 0.45  # a measured endpoint outside the meta box: not thrown by a model
    vs = model_vs_robot(measured, "ballistic")
    assert vs["release_speed_ratio"] is None
    assert vs["r_ratio"][0] is None
    np.testing.assert_allclose(vs["r_ratio"][1:], 1.0, rtol=1e-12)


def test_beyond_bounds_ignores_round_off_and_nan():
    lo, hi = 0.5, 0.7
    v = np.array([np.nextafter(0.5, 0), 0.49, 0.7000001, np.nan, 0.6])
    below, above = beyond_bounds(v, lo, hi)
    assert below.tolist() == [False, True, False, False, False]
    assert above.tolist() == [False, False, True, False, False]


def _table1(vs_attenuated, plans_attenuated, n_outside):
    base = {"summary": {"n_outside_box": 0}, "n_test": 12}
    return {
        "robot": dict(base),
        "ballistic": {**base, "vs_robot": {"release_speed_ratio": [1.0, 1.0015], "r_ratio": [0.9995, 1.0]}},
        "attenuated": {"summary": {"n_outside_box": n_outside}, "n_test": 12, "vs_robot": vs_attenuated,
                       "plans": plans_attenuated},
    }


def test_the_report_says_how_each_model_throws_beside_the_robot_and_where_plans_leave_the_box():
    plans = {"R_m": [0.242, 0.3] + [0.6] * 9 + [0.7000001], "beta_deg": [0.0] * 12, "h_m": [0.9] * 12}
    text = report._model_vs_robot_text(
        _table1({"release_speed_ratio": [1.99, 3.16], "r_ratio": [1.18, 2.42]}, plans, 3), 12)
    assert "the ballistic model releases the ball within 0.15 % of the robot's speed and lands it within " \
           "0.05 % of the robot's radius" in text
    assert "the attenuated model releases the ball at 1.99–3.16× the robot's speed and lands it at " \
           "1.18–2.42× the robot's radius" in text
    assert "R below the box's 0.5 m in 2 of 12 plans (lowest 0.242 m)" in text
    # a plan a hair above the bound gets the digits that show it is above
    assert "R above the box's 0.7 m in 1 of 12 plans (highest 0.7000001 m)" in text
    assert "beta" not in text.split("The plans outside the box")[1]


def test_no_comparison_no_paragraph():
    # a cached record of an older run, or sources that are no flight models: nothing to say
    assert report._model_vs_robot_text({"robot": {"summary": {"n_outside_box": 0}, "n_test": 12}}, 12) is None


def test_a_measured_test_set_without_speeds_reports_the_radius_only():
    vs = {"release_speed_ratio": None, "r_ratio": [1.2, 1.5]}
    text = report._model_vs_robot_text(_table1(vs, {}, 0), 12)
    assert "the attenuated model lands the ball at 1.20–1.50× the robot's radius" in text
    assert "releases the ball at" not in text.split("the attenuated model")[1]
