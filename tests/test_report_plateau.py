"""The kernel plateau the task report prints: a count the run saw the error level off at,
never the largest count tested while the error was still falling to it."""

from __future__ import annotations

from dmpmanifold.study.task_report import _plateau_text
from dmpmanifold.study.task_study import task_findings
from toy_tasks import WarpedReach


def _kernels(errors: dict[int, tuple[float, float]]) -> dict:
    """Kernel-step records of WarpedReach (x_m, y_m: lengths, so mean relative errors)."""
    return {str(k): {"kernels": k**2, "n_train": 9,
                     "task_errors": {"x_m": {"mean_relative_error": ex, "mae": ex},
                                     "y_m": {"mean_relative_error": ey, "mae": ey}}}
            for k, (ex, ey) in errors.items()}


def test_a_task_error_still_falling_at_the_most_kernels_is_no_plateau():
    # the quick strike study: d_m 5.01 %, 1.64 %, 1.04 % at 4, 9, 16 kernels, printed as
    # "Plateau ...: d_m: 16 kernels (k = 4)" though the error fell 37 % to that last count
    kernels = _kernels({2: (0.0501, 0.020), 3: (0.0164, 0.0102), 4: (0.0104, 0.0100)})
    sizes = {"kernel": {"3": {}}, "dnn": {"3": {}}}  # one size: the size findings are not checked
    f = task_findings({"kernels": kernels, "sizes": sizes}, WarpedReach())
    ours = f["kernel_plateau"]["ours"]
    assert ours["x_m"] == {"k_per_axis": 4, "kernels": 16, "reached": False}
    assert ours["y_m"] == {"k_per_axis": 3, "kernels": 9, "reached": True}  # 1.02 % is within 10 % of 1.00 %
    text = _plateau_text(f)
    assert "x_m: 16 kernels" not in text
    assert ("x_m: not reached, the error still fell by more than 10 % to the most kernels tested, 16 (k = 4)"
            in text)
    assert "y_m: 9 kernels (k = 3)" in text
