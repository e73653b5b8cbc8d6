"""Registered tasks by name on the command line (``--task strike``, ``--task throw``): the real
console script, run from a temporary working folder with relative paths -- analyze, fit, adapt,
evaluate -- and an unknown name -> one line naming the known tasks, exit 2.

The commands of one phase are independent, so they run at the same time (each start-up of the
console script costs ~1.7 s)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from dmpmanifold.data.tables import write_table
from dmpmanifold.tasks.strike import simulate_strike_dataset
from dmpmanifold.tasks.throw import simulate_throw_task_dataset

SCRIPT = Path(sys.executable).parent / "dmpmanifold"

# Stated tolerances of the unrefined plans and the re-simulated test errors, measured: the strike
# plan for d 1.2 m, phi 5 deg lands 0.16 % / 0.015 deg off (9^2 factorial), the throw plan for
# r 1.1 m, alpha 5 deg 0.51 % / 0.40 deg off (5^3 factorial); the throw map's re-simulated test
# error is 1.36 % in r and 0.43 deg in alpha on 30 uniform throws.
STRIKE_PLAN = {"d_m": 0.005, "phi_deg": 0.1}
THROW_PLAN = {"r_m": 0.015, "alpha_deg": 0.6}
THROW_TEST_R_REL = 0.02
THROW_TEST_ALPHA_DEG = 0.6


def _run_all(cwd: Path, commands: dict[str, list[str]]) -> dict[str, subprocess.CompletedProcess]:
    """Run the console script once per command, all at once, from ``cwd``; results by key."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    procs = {k: subprocess.Popen([str(SCRIPT), *argv], cwd=cwd, env=env, text=True,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for k, argv in commands.items()}
    out = {}
    for k, p in procs.items():
        stdout, stderr = p.communicate(timeout=120)
        out[k] = subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr)
    return out


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """The data sets, then every command of the two phases; ``(folder, results by key)``."""
    assert SCRIPT.is_file(), f"console script {SCRIPT} not installed (pip install -e .)"
    cwd = tmp_path_factory.mktemp("task_name")
    write_table(simulate_strike_dataset("factorial", q=9), cwd / "strike.csv")
    write_table(simulate_strike_dataset("uniform", n=30, seed=1), cwd / "strike_test.csv")
    write_table(simulate_throw_task_dataset("factorial", q=5), cwd / "throw.csv")
    write_table(simulate_throw_task_dataset("uniform", n=30, seed=1), cwd / "throw_test.csv")
    results = _run_all(cwd, {
        "analyze_strike": ["analyze", "--task", "strike", "--data", "strike.csv", "--out", "an_strike"],
        "fit_strike": ["fit", "--task", "strike", "--data", "strike.csv", "--method", "kernel", "--out", "model_strike"],
        "analyze_throw": ["analyze", "--task", "throw", "--data", "throw.csv", "--out", "an_throw"],
        "fit_throw": ["fit", "--task", "throw", "--data", "throw.csv", "--method", "kernel", "--out", "model_throw"],
        "fit_unknown": ["fit", "--task", "pour", "--data", "strike.csv", "--out", "model_pour"],
        "analyze_unknown": ["analyze", "--task", "pour", "--data", "strike.csv", "--out", "an_pour"],
    })
    results.update(_run_all(cwd, {
        "adapt_strike": ["adapt", "--model", "model_strike", "--target", "d_m=1.2", "--target", "phi_deg=5", "--json"],
        "evaluate_strike": ["evaluate", "--model", "model_strike", "--data", "strike_test.csv", "--json"],
        "adapt_throw": ["adapt", "--model", "model_throw", "--target", "r_m=1.1", "--target", "alpha_deg=5", "--json"],
        "adapt_throw_far": ["adapt", "--model", "model_throw", "--target", "r_m=3", "--target", "alpha_deg=5", "--json"],
        "evaluate_throw": ["evaluate", "--model", "model_throw", "--data", "throw_test.csv", "--json"],
    }))
    return cwd, results


def _ok(results, key):
    r = results[key]
    assert r.returncode == 0, f"{key}: exit {r.returncode}\n{r.stderr[-2000:]}"
    return r


@pytest.mark.parametrize("name, columns", [
    ("strike", ["tau_s", "psi_deg", "d_m", "phi_deg"]),
    ("throw", ["R_m", "beta_deg", "h_m", "r_m", "alpha_deg"]),
])
def test_analyze_by_name(work, name, columns):
    cwd, results = work
    _ok(results, f"analyze_{name}")
    summary = json.loads((cwd / f"an_{name}" / "summary.json").read_text())
    assert summary["columns"] == columns


@pytest.mark.parametrize("name, inputs, outputs", [
    ("strike", ["d_m", "phi_deg"], ["tau_s", "psi_deg"]),
    ("throw", ["r_m", "alpha_deg"], ["R_m", "beta_deg", "h_m"]),
])
def test_fit_by_name_records_the_registered_task(work, name, inputs, outputs):
    cwd, results = work
    r = _ok(results, f"fit_{name}")
    assert f"task '{name}' {','.join(inputs)} -> {','.join(outputs)}" in r.stdout
    record = json.loads((cwd / f"model_{name}" / "model.json").read_text())
    assert record["kind"] == "TaskMap"
    assert record["meta"]["task"]["source"] == "registered" and record["meta"]["task"]["name"] == name
    assert record["meta"]["info"]["task"] == name and "task_file" not in record["meta"]["info"]


@pytest.mark.parametrize("name, target, tol, meta", [
    ("strike", {"d_m": 1.2, "phi_deg": 5.0}, STRIKE_PLAN, ("tau_s", "psi_deg")),
    ("throw", {"r_m": 1.1, "alpha_deg": 5.0}, THROW_PLAN, ("R_m", "beta_deg", "h_m")),
])
def test_adapt_a_model_fitted_by_name(work, name, target, tol, meta):
    _, results = work
    plan = json.loads(_ok(results, f"adapt_{name}").stdout)
    assert plan["target"] == target and tuple(plan["meta"]) == meta
    assert plan["feasible"] is True and plan["reason"] in ("", "inside the meta box the task checked ahead of time")
    for key, value in target.items():
        off = abs(plan["predicted"][key] - value)
        assert off < (tol[key] * value if key.endswith("_m") else tol[key]), (key, plan["predicted"])


def test_adapt_refuses_outside_the_support_with_the_nearest(work):
    _, results = work
    r = results["adapt_throw_far"]
    assert r.returncode == 2
    refusal = json.loads(r.stdout)
    assert refusal["refused"] is True and refusal["error"] == "OutOfManifoldError"
    assert set(refusal["nearest_supported"]) == {"r_m", "alpha_deg"} and refusal["nearest_supported"]["r_m"] < 1.61


def test_evaluate_a_model_fitted_by_name(work):
    _, results = work
    strike = json.loads(_ok(results, "evaluate_strike").stdout)
    assert strike["task"] == "strike" and strike["n"] == 30 and set(strike["task_errors"]) == {"d_m", "phi_deg"}
    throw = json.loads(_ok(results, "evaluate_throw").stdout)
    assert throw["task"] == "throw" and throw["n"] == 30
    assert set(throw["meta_errors"]) == {"R_m", "beta_deg", "h_m"}
    assert throw["task_errors"]["r_m"]["mean_relative_error"] < THROW_TEST_R_REL
    assert throw["task_errors"]["alpha_deg"]["mae"] < THROW_TEST_ALPHA_DEG


@pytest.mark.parametrize("command", ["fit", "analyze"])
def test_unknown_task_name_is_one_line_exit_2(work, command):
    cwd, results = work
    r = results[f"{command}_unknown"]
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"dmpmanifold {command}: error: --task 'pour' is neither a task file")
    assert "known tasks:" in lines[0] and "strike" in lines[0] and "throw" in lines[0]
    assert not (cwd / ("model_pour" if command == "fit" else "an_pour")).exists()
