"""A refused target's "nearest supported target", typed back exactly as printed, plans.

The suggestion is a training target, so it lies on the support's edge; printed to 6
significant digits it read back just outside (the strike: d_m=1.06977, phi_deg=8.04299 was
refused with itself as the suggestion, 1.83122 lay above the range's 1.831216). Each test
refuses a grid of targets, parses the suggestion from the message as printed and plans it.
"""

from __future__ import annotations

import ast
import json
import re

import numpy as np
import pytest

from dmpmanifold.cli import main
from dmpmanifold.core.adapter import TaskAdapter
from dmpmanifold.core.library import LibraryAdapter, TaskLibrary
from dmpmanifold.core.task import OutcomeTolerance
from dmpmanifold.core.task_map import TaskMap
from dmpmanifold.errors import RefusedTargetError
from dmpmanifold.tasks.strike import StrikeTask, simulate_strike_dataset

# the strike's task space is d_m in about [0.99, 1.83], phi_deg in about [-17, 17]; the grid
# reaches well outside both, and its inner points fall between the hull's edge and the range's
GRID = [(d, p) for d in np.linspace(0.0, 3.0, 16) for p in np.linspace(-60.0, 60.0, 16)]


class TolerantStrike(StrikeTask):
    """The strike with an outcome tolerance: a suggestion must also plan within it."""

    name = "strike_tolerant_test"
    outcome_tolerance = OutcomeTolerance(absolute={"phi_deg": 1.0}, relative={"d_m": 0.02})


def _printed_suggestion(message: str) -> dict[str, float]:
    """``name=value, ...`` after "nearest supported target: ", each value read as a user would type it."""
    text = message.split("nearest supported target: ", 1)[1]
    pairs = re.findall(r"(\w+)=([-+0-9.eE]+)", text.split(" (member ")[0])
    assert pairs, message
    return {k: float(v) for k, v in pairs}


@pytest.fixture(scope="module")
def strike_map() -> TaskMap:
    return TaskMap(StrikeTask(), "kernel").fit(simulate_strike_dataset("factorial", q=8))


@pytest.fixture(scope="module")
def tolerant_map() -> TaskMap:
    task = TolerantStrike()
    return TaskMap(task, "kernel").fit(simulate_strike_dataset("factorial", q=8, task=task))


@pytest.mark.parametrize("refine", [0, 1])
@pytest.mark.parametrize("which", ["strike_map", "tolerant_map"])
def test_the_printed_suggestion_of_a_task_model_plans(which, refine, request):
    adapter = TaskAdapter(request.getfixturevalue(which))
    refused, rounded = 0, 0
    for d, p in GRID:
        try:
            adapter.plan(d_m=d, phi_deg=p, refine=refine)
        except RefusedTargetError as exc:
            refused += 1
            typed = _printed_suggestion(str(exc))
            plan = adapter.plan(typed, refine=refine)  # the bug: refused again
            assert plan.target == typed
            assert typed == exc.nearest  # the attribute is the printed target, to the bit
            # the digits are the fewest that plan: mostly 6 or 7, never a long tail by default
            rounded += all(len(f"{v!r}".replace("-", "").replace(".", "").lstrip("0")) <= 8 for v in typed.values())
    assert refused > 100
    assert rounded > 0.9 * refused


def test_the_reported_strike_target_is_suggested_a_target_that_plans(strike_map):
    adapter = TaskAdapter(strike_map)
    # the QA report's sequence: each suggestion refused in turn
    target = {"d_m": 1.0, "phi_deg": 16.0}
    with pytest.raises(RefusedTargetError) as info:
        adapter.plan(target)
    typed = _printed_suggestion(str(info.value))
    assert adapter.plan(typed).target == typed
    with pytest.raises(RefusedTargetError) as info:
        adapter.plan(d_m=3.0, phi_deg=2.4)  # beyond the range's top: the suggestion sits on it
    typed = _printed_suggestion(str(info.value))
    assert typed["d_m"] <= float(adapter.support.high[0])
    assert adapter.plan(typed).target == typed


def test_the_cli_suggestion_types_back_into_a_plan(strike_map, tmp_path, capsys):
    model = str(strike_map.save(tmp_path / "strike_model"))
    for d, p in [(1.0, 16.0), (3.0, 2.4), (1.0, -16.0), (0.5, 0.0), (1.2, 40.0)]:
        args = ["adapt", "--model", model, "--target", f"d_m={d!r}", "--target", f"phi_deg={p!r}"]
        assert main(args) == 2
        err = capsys.readouterr().err
        typed = err.split("nearest supported target: ", 1)[1].strip().split(", ")
        assert main(["adapt", "--model", model, *sum((["--target", t] for t in typed), [])]) == 0, typed
        capsys.readouterr()
        # the JSON refusal names the same target, as numbers that plan
        assert main([*args, "--json"]) == 2
        rec = json.loads(capsys.readouterr().out)
        assert rec["nearest_supported"] == _printed_suggestion(rec["message"])
        assert main(["adapt", "--model", model, "--json",
                     *sum((["--target", f"{k}={v!r}"] for k, v in rec["nearest_supported"].items()), [])]) == 0
        capsys.readouterr()


def test_the_printed_suggestion_of_a_library_plans():
    tasks = {"factorial": StrikeTask(), "uniform": StrikeTask()}
    data = {"factorial": simulate_strike_dataset("factorial", q=8),
            "uniform": simulate_strike_dataset("uniform", n=60, seed=1)}
    lib = LibraryAdapter(TaskLibrary(tasks).fit(data))
    refused = 0
    for d, p in GRID:
        try:
            lib.plan(d_m=d, phi_deg=p)
        except RefusedTargetError as exc:
            refused += 1
            typed = _printed_suggestion(str(exc))
            assert lib.plan(typed).plan.target == typed
            assert typed == exc.nearest
    assert refused > 100


@pytest.fixture(scope="module")
def throw_adapter():
    from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
    from dmpmanifold.tasks.throw.dataset import simulate_dataset
    from dmpmanifold.tasks.throw.map import TaskMetaMap

    train, meta = simulate_dataset("factorial", "ballistic", q=5)
    return Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))


@pytest.mark.parametrize("refine", [0, 2])
def test_the_printed_suggestion_of_the_throw_plans(throw_adapter, refine):
    """The throw's adapter prints its suggestion as a dict of exact floats; typed back (alpha in
    degrees, as ``adapt --alpha-deg`` takes it) it plans, also far outside the data."""
    refused = 0
    for r in np.linspace(0.2, 3.0, 8):
        for a in np.linspace(-80.0, 80.0, 7):
            for h in (0.3, 0.9, 1.6):
                try:
                    throw_adapter.plan(r, np.deg2rad(a), h, refine=refine)
                except RefusedTargetError as exc:
                    refused += 1
                    text = str(exc).split("nearest supported target: ", 1)[1]
                    typed = ast.literal_eval(text[: text.index("}") + 1])
                    assert typed == exc.nearest
                    throw_adapter.plan(float(repr(typed["r_m"])), np.deg2rad(float(repr(typed["alpha_deg"]))),
                                       float(repr(typed["h_m"])), refine=refine)  # must not raise
    assert refused > 80
