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

import numpy as np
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


# ---------------------------------------------------------------- bench_online_dmp.py --goal-change


def test_goal_change_tables(readme):
    """docs/online_dmp.md's goal-change table and the README's sentence, from the script's output."""
    import contextlib
    import io

    bench = _script("benchmarks/bench_online_dmp.py")
    from dmpmanifold.dmp import DMP, minimum_jerk_arc

    t, y = minimum_jerk_arc(duration=bench["TAU"], dt=bench["DT"])
    dmp = DMP(3, bench["N_BASIS"], bench["K"], bench["D"], tau=bench["TAU"]).fit(t, y)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        bench["goal_change"](dmp)
    printed = {float(m[0]): m[1:] for m in re.findall(
        r"^([\d.]+) s \| ([\d.]+) m/s\^2 \| ([\d.]+) \| ([\d.]+) \(([\d.]+)\)$", out.getvalue(), re.M)}
    assert sorted(printed) == [1.0, 2.0, 4.0]

    doc = _text("docs/online_dmp.md")
    for at_s, (added, bound, step, predicted) in printed.items():
        assert f"| {at_s:g} s | {added} m/s² | {bound} | {step} ({predicted}) |" in doc, at_s
    delta = float(np.linalg.norm(bench["DELTA_M"]))
    assert f"|Δ| = {delta:.3f} m" in doc
    added, bound, step, _ = printed[2.0]
    assert (f"the added acceleration stays under a derived bound ({added} m/s² measured for a {delta:.3f} m jump, "
            f"bound {bound} m/s²; unfiltered, {float(step):.2f} m/s² in one cycle") in readme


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


# ---------------------------------------------------------------- dmpmanifold analyze (README, Section 5.1)


def _same_at_printed_precision(printed: str, value: float) -> bool:
    """``printed`` is ``value`` rounded to the decimals the doc shows."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return f"{value:.{decimals}f}" == printed


@pytest.fixture(scope="module")
def manifold_analyses() -> dict:
    """``dmpmanifold dataset --member single --flight MODEL --design uniform --n 1000 --seed 0``, analysed."""
    from dmpmanifold.analysis.manifold import analyze
    from dmpmanifold.tasks.throw.columns import MAP_INPUTS, MAP_OUTPUTS, PARAMETER_COLUMNS
    from dmpmanifold.tasks.throw.dataset import simulate_dataset

    out = {}
    for model in ("ballistic", "attenuated", "drag"):
        table, _ = simulate_dataset("uniform", model, n=1000, seed=0)
        out[model] = analyze(table, columns=list(PARAMETER_COLUMNS), outputs=list(MAP_OUTPUTS), inputs=list(MAP_INPUTS))
    return out


def test_pca_table_in_readme(readme, manifold_analyses):
    short = {"R_m": "R", "beta_deg": "beta", "h_m": "h", "r_m": "r", "alpha_deg": "alpha"}
    for model, res in manifold_analyses.items():
        row = _find(rf"\| {model} \| ([\d., ]+) \| (\d) \| (\d) \| ([^|]+) \|", readme, f"{model} PCA row")
        cumulative = [s.strip() for s in row.group(1).split(",")]
        assert len(cumulative) == len(res.cumulative_variance_ratio) == 5
        for printed, value in zip(cumulative, 100 * res.cumulative_variance_ratio):
            assert _same_at_printed_precision(printed, value), (model, printed, value)
        assert (int(row.group(2)), int(row.group(3))) == (res.n_components_95, res.n_components_99), model
        equations = "; ".join(f"{short[out]} ← {', '.join(short[i] for i in ins)}" for out, ins in res.equations.items()
                              if out in ("R_m", "beta_deg"))
        assert row.group(4).strip() == equations, model
    lle = {m: f"{manifold_analyses[m].lle_dispersion.mean_uniformity:.2f}" for m in ("attenuated", "ballistic")}
    assert f"(mean uniformity {lle['attenuated']} vs {lle['ballistic']})" in readme


# ---------------------------------------------------------------- check_strike_box.py, bench_strike.py --physics


def test_strike_constants_sensitivity_in_strike_doc():
    from dmpmanifold.tasks.strike import StrikeTask

    cases = _script("benchmarks/check_strike_box.py")["proposed_box"](StrikeTask())
    doc = _text("docs/strike_task.md")
    for p in cases:  # the script's own lines, quoted in the doc's code block
        assert (f"mu_k {p['mu_k']:g}, e {p['restitution']:g}: longest slide {p['slide_m'][1]:.3f} m; "
                f"{p['n_off_table']} of {p['n']} strikes leave the table") in doc, p
    default, stiff, slippery = cases
    assert (f"the longest slide is {default['slide_m'][1]:.2f} m with the defaults. It becomes "
            f"{stiff['slide_m'][1]:.2f} m at (mu_k {stiff['mu_k']:g}, e {stiff['restitution']:g}) and "
            f"{slippery['slide_m'][1]:.2f} m at (mu_k {slippery['mu_k']:g}, e {slippery['restitution']:g}), where "
            f"{slippery['n_off_table']} of {slippery['n']} grid strikes leave the table") in doc


def test_strike_air_drag_table_in_strike_doc():
    """The table under 'printed by `python benchmarks/bench_strike.py --physics` (its "air drag" line)'."""
    rows = _script("benchmarks/bench_strike.py")["physics"](repeats=1)["drag"]["rows"]
    doc = _text("docs/strike_task.md")
    assert len(rows) == 3
    for row in rows:
        assert f"| {row['speed_mps']:g} m/s | {100 * row['shortened']:.2f} % |" in doc, row


# ---------------------------------------------------------------- bench_engine.py (its 'air' column)


def test_drag_shortening_in_readme(readme):
    """'drag shortens the range by ≤ X mm (< Y %)': drag minus ballistic over bench_engine.py's seven endpoints."""
    from dmpmanifold import simulate_throws
    from dmpmanifold.tasks.throw.throw import default_task

    endpoints = np.array(_script("benchmarks/bench_engine.py")["ENDPOINTS"])  # (R [m], beta [deg], h [m])
    R, beta, h = endpoints[:, 0], np.radians(endpoints[:, 1]), endpoints[:, 2]
    ball = simulate_throws(R, beta, h, flight="ballistic", task=default_task())
    drag = simulate_throws(R, beta, h, flight="drag", task=default_task())
    shortened = ball.r - drag.r
    assert np.all(shortened >= 0)
    m = _find(r"drag shortens the range by ≤ ([\d.]+) mm \(< ([\d.]+) %\)", readme, "drag sentence")
    assert m.group(1) == f"{shortened.max() * 1e3:.2f}"
    assert (shortened / ball.r).max() < float(m.group(2)) / 100


# ---------------------------------------------------------------- bench_adapter.py (its closed-loop lines)


def test_adapter_closed_loop_row_in_readme(readme):
    """The README's bench_adapter.py row 'closed loop, 125-tuple factorial ballistic set ...' and 'with refine=3'."""
    import dmpmanifold as dm

    train, meta = dm.simulate_dataset("factorial", "ballistic", q=5)
    test, _ = dm.simulate_dataset("uniform", "ballistic", n=125, seed=1)
    adapter = dm.Adapter(dm.TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    r, a, h = test.r_m.to_numpy(), np.deg2rad(test.alpha_deg.to_numpy()), test.h_m.to_numpy()
    batch = adapter.plan_many(r, a, h, on_refusal="flag")
    ok = ~batch.refused
    again = dm.simulate_throws(batch.R_m[ok], batch.beta_rad[ok], batch.h_m[ok], flight="ballistic")
    e_r = np.abs(again.r - r[ok]) / r[ok]
    e_a = np.rad2deg(np.abs(again.alpha - a[ok]))
    assert (f"| {int(ok.sum())} planned, {int((~ok).sum())} refused (outside the map's support); over the {int(ok.sum())}: "
            f"r {100 * e_r.mean():.3f} % mean ({100 * e_r.max():.2f} % max), alpha {e_a.mean():.3f}° mean "
            f"({e_a.max():.2f}° max); goal 0.2 % / 0.1°: met |") in readme
    refined = adapter.plan_many(r[ok], a[ok], h[ok], refine=3)
    again = dm.simulate_throws(refined.R_m, refined.beta_rad, refined.h_m, flight="ballistic")
    m = _find(r"\| with `refine=3` \| r ([\de.-]+) % / alpha ([\de.-]+)° max \(round-off\) \|", readme, "refine=3 row")
    # round-off: the doc's one digit is the run's order of magnitude, not a digit the BLAS kernel keeps
    for printed, value in ((m.group(1), 100 * np.max(np.abs(again.r - r[ok]) / r[ok])),
                           (m.group(2), np.rad2deg(np.max(np.abs(again.alpha - a[ok]))))):
        assert value < 1e-12 and float(printed) / 10 < max(value, 1e-16) < float(printed) * 10, (printed, value)


# ---------------------------------------------------------------- bench_online_dmp.py --fixed-goal, --first-use


def _round_off_matches(printed: str, value: float) -> bool:
    """A round-off figure: the doc's is the run's order of magnitude (its digits move with the BLAS kernel)."""
    return value < 1e-11 and float(printed) / 10 < max(value, 1e-17) < float(printed) * 10


def test_fixed_goal_table_in_online_doc():
    """docs/online_dmp.md's fixed-goal table and its '(at most ... m/s and ... m/s²)' line, from ``--fixed-goal``."""
    import contextlib
    import io

    bench = _script("benchmarks/bench_online_dmp.py")
    from dmpmanifold.dmp import DMP, minimum_jerk_arc

    t, y = minimum_jerk_arc(duration=bench["TAU"], dt=bench["DT"])
    dmp = DMP(3, bench["N_BASIS"], bench["K"], bench["D"], tau=bench["TAU"]).fit(t, y)
    with contextlib.redirect_stdout(io.StringIO()):
        rows = {(r["integrator"], r["dt_s"]): r for r in bench["fixed_goal"](dmp)}
    doc = _text("docs/online_dmp.md")
    _find(r"`python benchmarks/bench_online_dmp.py --fixed-goal` prints these", doc, "fixed-goal command")
    for (integrator, dt), row in rows.items():
        ms = f"{dt * 1e3:g} ms"
        if integrator == "euler":  # first order: its digits are the method's, not round-off
            assert f'| `"euler"` | {ms} | {row["vs_1khz_m"]:.2e} m |' in doc, row
            continue
        for label, key in (("against `DMP.rollout` at the same dt", "same_dt_m"), ("against the 1 kHz operator", "vs_1khz_m")):
            if key == "vs_1khz_m" and dt == 0.001:
                continue  # the same row as the same-dt one
            printed = _find(rf'\| `"exact"`, {re.escape(label)} \| {ms} \| ([\d.e+-]+) m \|', doc, f"{label} {ms}").group(1)
            assert _round_off_matches(printed, row[key]), (label, ms, printed, row[key])
    m = _find(r"at most ([\d.e-]+) m/s and ([\d.e-]+) m/s² over the three dt", doc, "velocity/acceleration line")
    exact = [r for r in rows.values() if r["integrator"] == "exact"]
    for printed, value in ((m.group(1), max(r["velocity_mps"] for r in exact)),
                           (m.group(2), max(r["acceleration_mps2"] for r in exact))):
        assert _round_off_matches(printed, value), (printed, value)


def test_first_use_example_distances_in_online_doc():
    import contextlib
    import io

    bench = _script("benchmarks/bench_online_dmp.py")
    with contextlib.redirect_stdout(io.StringIO()):
        d = bench["first_use"]()
    doc = (ROOT / "docs/online_dmp.md").read_text(encoding="utf-8")
    sphere = bench["FIRST_USE_SPHERE"]
    assert (f"avoid = sphere_avoidance(centres={sphere['centres']}, radii={sphere['radii']}, "
            f"clearance={sphere['clearance']})") in doc  # the script's sphere is the example's
    assert (f"# a 6 cm sphere the free path grazes ({d['free_m'] * 1e3:.1f} mm): the coupled path keeps 2 cm "
            f"({d['coupled_m'] * 1e3:.1f} mm measured;\n# python benchmarks/bench_online_dmp.py --first-use prints both)") in doc


# ---------------------------------------------------------------- check_throw_library.py --refused


def test_library_refused_targets_in_library_doc():
    """docs/throw_library.md's '23 are refused', '15 of the 23 are wide lobs' and '`--refine 3`: 5 of the 23, 10 steps: 9'."""
    from dmpmanifold.core.library import LibraryAdapter
    from dmpmanifold.tasks.throw.members import throw_library

    check = _script("benchmarks/check_throw_library.py")
    margin = LibraryAdapter(throw_library("ballistic", q=7), rule="margin")
    audit = check["tolerance_audit"](margin, refine=1)
    b = check["refused_breakdown"](margin, audit["refused_targets"])
    assert b["n_refused"] == audit["refused"] == len(audit["refused_targets"])
    doc = _text("docs/throw_library.md")
    assert (f"Outcome tolerance over {audit['n']} supported targets" in doc
            and f"with refine 1 the first candidate's plan misses for {audit['missed']} " in doc
            and f"{audit['moved']} of them another member plans within the tolerance, {audit['refused']} are refused" in doc)
    assert b["other"] == 0  # the doc says every refused target is a wide lob or at the data's edges
    assert (f"{b['wide_lobs']} of the {b['n_refused']} are wide lobs (|alpha| > {check['WIDE_LOB_DEG']:g} deg), the rest at "
            f"the edges of the data (r < {check['DATA_EDGE_R_M'][0]:g} m or r > {check['DATA_EDGE_R_M'][1]:g} m)") in doc
    planned = b["planned_with_refine"]
    assert (f"(`--refine 3`: {planned[3]} of the {b['n_refused']}, 10 steps: {planned[10]}); the default stays one step. "
            "`python benchmarks/check_throw_library.py --refused` prints these counts") in doc
