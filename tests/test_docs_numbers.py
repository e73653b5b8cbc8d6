"""Numbers quoted in the README and docs/*.md, recomputed by the scripts that print them.

The project's rule: every number in the README or a doc is re-made by a script in the
repository. These tests take the cheap, deterministic ones (no timing, no training, a few
seconds each), compute them with the same functions the named scripts call, and assert the
doc's text holds them as printed, so a change to the code that moves one of them fails here
instead of leaving the doc stale. Each test parses the doc's own text (the table row or the
sentence), so a doc edit that drops or rewords a number fails here too.
"""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest

from dmpmanifold.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]


def _text(rel: str) -> str:
    """A doc's text with every run of white space one blank (sentences wrap across lines)."""
    return re.sub(r"\s+", " ", (ROOT / rel).read_text(encoding="utf-8"))


def _script(rel: str) -> dict:
    """The functions of a script in benchmarks/ (its ``main`` does not run)."""
    return runpy.run_path(str(ROOT / rel), run_name="docs_numbers")


def _find(pattern: str, text: str, what: str) -> re.Match:
    m = re.search(pattern, text)
    assert m is not None, f"{what}: the doc no longer has the text the test reads ({pattern!r})"
    return m


@pytest.fixture(scope="module")
def readme() -> str:
    return _text("README.md")


@pytest.fixture(scope="module")
def throw_ranges() -> dict:
    from dmpmanifold.tasks.throw.ranges import task_ranges

    return task_ranges(q=11, flights=("ballistic", "attenuated", "drag"))


# ---------------------------------------------------------------- check_arm_box.py


def test_typical_release_in_readme(readme):
    typ = _script("benchmarks/check_arm_box.py")["typical_release"]()
    assert typ["outward"]
    sentence = (f"{typ['time_s']:.2f} s into the 5 s motion, {typ['radius_m']:.2f} m from the base axis, "
                f"moving outward at {typ['elevation_deg']:.0f}° elevation ({typ['speed_mps']:.2f} m/s; "
                "`benchmarks/check_arm_box.py` prints these)")
    assert sentence in readme


def test_eq6_sensitivity_in_readme(readme):
    eq6 = _script("benchmarks/check_arm_box.py")["eq6_sensitivity"]()
    assert f"a 1 % error in R ({1e3 * eq6['dR_m']:.0f} mm) changes the speed by {100 * eq6['speed_change']:.1f} %" in readme


def test_landing_ranges_table_in_readme(readme, throw_ranges):
    """The README's table 'model | release speed | landing r | landing alpha' (11³ grid)."""
    for model in ("ballistic", "attenuated", "drag"):
        row = _find(rf"\| {model}, ours[^|]*\| ([\d.]+) – ([\d.]+) \| ([\d.]+) – ([\d.]+) \| ±([\d.]+) \|",
                    readme, f"{model} row")
        rec = throw_ranges[model]
        assert rec["alpha_deg"][0] == pytest.approx(-rec["alpha_deg"][1], abs=1e-9)
        computed = (f"{rec['speed_mps'][0]:.2f}", f"{rec['speed_mps'][1]:.2f}", f"{rec['r_m'][0]:.2f}",
                    f"{rec['r_m'][1]:.2f}", f"{rec['alpha_deg'][1]:.1f}")
        assert row.groups() == computed, model


def test_landing_beyond_endpoint_in_readme(readme, throw_ranges):
    b, a = throw_ranges["ballistic"], throw_ranges["attenuated"]
    c = b["closest_landing"]
    assert (c["R_m"], c["beta_deg"], c["h_m"]) == pytest.approx((0.7, 0.0, 0.4), abs=1e-9)
    assert (f"every ball lands beyond its endpoint, by at least {100 * b['beyond_endpoint_m'][0]:.1f} cm "
            f"(at R 0.7 m, beta 0, h 0.4 m; attenuated: {100 * a['beyond_endpoint_m'][0]:.1f} cm), "
            f"{b['r_m'][0]:.2f}–{b['r_m'][1]:.2f} m from the base") in readme


def test_ranges_command_the_readme_names_prints_the_spread(readme, throw_ranges, capsys):
    """'`dmpmanifold ranges ...` prints the same spread': the command it names does."""
    flags = _find(r"`dmpmanifold ranges([^`]*)` prints the same spread", readme, "ranges command").group(1).split()
    assert cli_main(["ranges", *flags]) == 0
    out = capsys.readouterr().out
    for model in ("ballistic", "attenuated", "drag"):
        lo, hi = throw_ranges[model]["r_m"]
        assert re.search(rf"^{model}\s+r_m\s+{lo:.3f} \.\. {hi:.3f}", out, re.M), (model, out)


# ---------------------------------------------------------------- plot_obstacle_avoidance.py --table


def test_sphere_clearance_table(readme):
    plot = _script("benchmarks/plot_obstacle_avoidance.py")
    rows = plot["clearance_table"](plot["straight_reach"]())
    doc = _text("docs/online_dmp.md")
    names = {0.0: "on the path", 0.015: "15 mm above the path", -0.03: "30 mm below the path"}
    for row in rows:
        assert row["coupled_min_m"] >= 0.02  # the clearance asked for
        assert (f"| {names[row['offset_m']]} | {row['coupled_min_m'] * 1e3:.1f} mm | "
                f"{row['free_min_m'] * 1e3:.1f} mm |") in doc, row
    coupled = [r["coupled_min_m"] * 1e3 for r in rows]
    depth = [-r["free_min_m"] * 1e3 for r in rows]
    assert (f"keeps a 20 mm clearance ({min(coupled):.0f}–{max(coupled):.0f} mm measured) where the uncoupled "
            f"path goes {min(depth):.0f}–{max(depth):.0f} mm into the sphere") in readme
