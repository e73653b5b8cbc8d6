"""The scripts behind the README's design numbers run, and measure what they claim to."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dmpmanifold import simulate_throws
from dmpmanifold.tasks.throw.designs import factorial
from dmpmanifold.tasks.throw.throw import ThrowConfig

ROOT = Path(__file__).resolve().parent.parent


def _load(rel: str):
    spec = importlib.util.spec_from_file_location(Path(rel).stem, ROOT / rel)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def search():
    return _load("tools/design/search_typical_throw.py")


def test_search_scores_the_shipped_throw_like_the_task_does(search):
    """The search scores candidates on the Bezier path, without a DMP; that shortcut must give
    the landings the real task (DMP fit, TDMP motion, release) gives."""
    scorer = search.Scorer()
    x = search.params_of(ThrowConfig())
    d = scorer.details(x)
    R, beta, h = factorial(3)
    r = simulate_throws(R, beta, h).r
    assert d["spread_m"] == pytest.approx(r.max() - r.min(), abs=2e-4)
    assert d["beyond_min_m"] == pytest.approx(np.min(r - R), abs=2e-4)
    # the shipped design meets every constraint: the objective is the spread alone
    assert scorer(x) == pytest.approx(-d["spread_m"], abs=1e-12)
    assert d["speed_ratio"] < search.SPEED_RESERVE and d["n_ik_failed"] == 0
    assert search.config_of(x) == ThrowConfig()


def test_search_penalises_a_throw_the_arm_cannot_follow(search):
    scorer = search.Scorer()
    x = search.params_of(ThrowConfig())
    fast = x.copy()
    fast[6:] = [2.0, 30.0]  # the swing squeezed into the first quarter of the motion: far too fast
    d = scorer.details(fast)
    assert d["speed_ratio"] > 1.0
    assert scorer(fast) > -d["spread_m"] + 1.0


def test_check_arm_box_prints_the_measured_margins():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "check_arm_box.py"), "--q", "2"],
                         capture_output=True, text=True, check=True, timeout=120).stdout
    assert "within reach, joint limits and speeds: 8 of 8" in out
    assert "fastest: U at 90.6 %, throw R 0.70 m" in out
    assert "r - R >= 3.4 cm (at R 0.70 m, beta +0 deg, h 0.40 m)" in out
    assert "changes the speed factor by 14.8 %" in out


@pytest.mark.parametrize("popsize,maxiter", [(3, 3), (15, 2)])
def test_search_budget_counts_the_evaluations_differential_evolution_makes(search, popsize, maxiter):
    """The printed budget was popsize * 8 * (maxiter + 1): 176 for --quick, which then made 208
    (scipy's Sobol start rounds the population up to a power of two)."""
    from scipy.optimize import differential_evolution

    calls = []

    def rough(x):  # never converges in a few generations: every generation runs in full
        calls.append(1)
        return float(np.sum(np.sin(37.0 * np.asarray(x))))

    differential_evolution(rough, search.BOUNDS, seed=0, popsize=popsize, maxiter=maxiter, tol=1e-6,
                           polish=False, init="sobol", updating="immediate")
    assert search.evaluation_budget(popsize, maxiter, 0) == len(calls)
    assert search.evaluation_budget(3, 3, 80) == 208
    assert search.evaluation_budget(15, 100, 2000) == 14928
