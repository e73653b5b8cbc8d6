"""A study config with fewer test points than data-set sizes (or kernel counts) stopped with
pingouin's ZeroDivisionError traceback after every unit had run (``test_n = 2`` in a copy of
tasks/strike/study.toml, ``reproduce --task strike --quick --config``): with 2 subjects and 3
repeated levels Mauchly's test divides by zero. The statistics are now skipped, saying why."""

from __future__ import annotations

import numpy as np
import pytest

from dmpmanifold.study.task_study import task_statistics
from dmpmanifold.tasks.strike import StrikeTask


def _results(n_points: int, sizes=(9, 25, 64), kernels=(2, 3, 4)) -> dict:
    rng = np.random.default_rng(0)

    def errs():
        return {"d_m": rng.uniform(0.001, 0.05, n_points).tolist(), "phi_deg": rng.uniform(0.01, 1.0, n_points).tolist()}

    return {"sizes": {m: {str(i): {"n_train": n, "task_point_errors": errs()} for i, n in enumerate(sizes)}
                      for m in ("kernel", "dnn")},
            "kernels": {str(k): {"task_point_errors": errs()} for k in kernels}}


@pytest.fixture(scope="module")
def task():
    return StrikeTask()


def test_two_test_points_and_three_sizes_are_skipped_not_a_traceback(task):
    out = task_statistics(_results(2), task)
    for name in ("d_m", "phi_deg"):
        for key in (f"sizes_{name}", f"kernels_{name}"):
            assert "skipped" in out[key], key
            assert "test points" in out[key]["skipped"] and "test_n" in out[key]["skipped"]
            assert "rm_method_size" not in out[key] and "table" not in out[key]


def test_enough_test_points_are_still_tested(task):
    out = task_statistics(_results(3), task)  # as many points as sizes and kernel counts: computable
    for name in ("d_m", "phi_deg"):
        assert "skipped" not in out[f"sizes_{name}"] and "rm_method_size" in out[f"sizes_{name}"]
        assert "skipped" not in out[f"kernels_{name}"] and out[f"kernels_{name}"]["table"]


def test_two_sizes_with_two_points_still_tested(task):
    out = task_statistics(_results(2, sizes=(9, 25), kernels=(2, 3)), task)
    assert "rm_method_size" in out["sizes_d_m"] and out["kernels_d_m"]["table"]
