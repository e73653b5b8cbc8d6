"""How the study reports print p values, sphericity and the run time.

The throw study's checks rebuild the statistics and the report from the session's quick
report's ``results.json`` (the ``quick_report`` fixture of conftest.py), so no study runs here
beyond that shared one; the task report's from a tiny toy-task study (seconds).
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pandas as pd
import pytest

from dmpmanifold.study.render import render_markdown
from dmpmanifold.study.statistics import format_p, format_anova
from dmpmanifold.tasks.throw.study.config import StudyConfig
from dmpmanifold.tasks.throw.study.findings import study_statistics
from dmpmanifold.tasks.throw.study.report import build_blocks


@pytest.fixture(scope="module")
def quick_results(quick_report):
    return json.loads((quick_report / "results.json").read_text())


def _line(p: float, **extra) -> str:
    table = pd.DataFrame({"Source": ["x"], "DF": [2], "DF_error": [312], "F": [2.93], "p-unc": [p],
                          **{k: [v] for k, v in extra.items()}})
    return format_anova(table)[0]


# --------------------------------------------------------------------------------------
# p values: never rounded across 0.05
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("p, text", [
    (0.05473203456402003, "p = 0.0547"),  # the quick run's size * method row: was "p = 0.05"
    (0.0496, "p = 0.0496"),
    (0.049996, "p = 0.049996"),  # 3 digits would print 0.0500
    (0.050004, "p = 0.0500"),  # 0.0500 is not below 0.05, and neither is this p
    (0.05, "p = 0.0500"),
    (0.0099, "p = 0.00990"),
    (0.001, "p = 0.00100"),
    (0.000999, "p = 0.000999"),
    (0.0001, "p = 0.000100"),
    (9.99e-5, "p < 0.0001"),  # the paper's finest threshold
    (3.7e-6, "p < 0.0001"),
    (0.77156, "p = 0.772"),
    (1.0, "p = 1.00"),
])
def test_p_is_printed_to_three_digits_and_never_across_005(p, text):
    line = _line(p)
    assert line == f"F(2, 312) = 2.93, {text}"
    printed = line.split("p = ")[-1]
    if "<" not in line:
        assert (float(printed) < 0.05) == (p < 0.05)


def test_quick_report_prints_the_borderline_p_it_computed(quick_results, quick_report):
    # results.json's text fields are rebuilt from its numbers with this code, then the report
    st = study_statistics(quick_results, StudyConfig.from_toml().with_quick())
    for key, rec in st.items():
        for row, line in zip(rec["table"], rec["text"], strict=True):
            p = row["p-unc"]
            first = re.search(r"p (=|<) ([0-9.]+)", line)
            assert first, line
            if first.group(1) == "<":
                assert p < 0.0001 and first.group(2) == "0.0001", (key, line)
            else:
                printed = first.group(2)
                assert float(printed) == pytest.approx(p, rel=5e-3), (key, line)
                assert (float(printed) < 0.05) == (p < 0.05), (key, line)
    # the borderline line itself (p = 0.0547, not "0.05"): test_quick_report_mixed_anovas_...
    results = dict(quick_results, statistics=st)
    md = render_markdown(build_blocks(results, StudyConfig.from_toml().with_quick(), quick_report))
    for rec in st.values():
        for line in rec["text"]:
            assert f"- {line}" in md
    assert not re.search(r"p = 0\.05(?![0-9])", md)


# --------------------------------------------------------------------------------------
# Mauchly's test rejects sphericity: the Greenhouse-Geisser p beside the uncorrected one
# --------------------------------------------------------------------------------------


def _check_sphericity_line(row: dict, line: str) -> bool:
    """The line of an ANOVA row gives the Greenhouse-Geisser p after the uncorrected test where
    its Mauchly's test rejects sphericity, and says nothing of either otherwise; True if rejected."""
    if row["sphericity"] is not False:
        assert "Mauchly" not in line and "Greenhouse" not in line
        return False
    uncorrected, beside = line.split("; Mauchly's test rejects sphericity ")
    assert uncorrected.endswith(format_p(row["p-unc"]))
    assert beside == (f"(W = {row['W-spher']:.3g}, {format_p(row['p-spher'])}): "
                      f"Greenhouse–Geisser eps = {row['eps']:.2f}, {format_p(row['p-GG-corr'])}")
    return True


def test_quick_report_gives_the_gg_p_where_mauchly_rejects_sphericity(quick_results, quick_report):
    cfg = StudyConfig.from_toml().with_quick()
    st = study_statistics(quick_results, cfg)
    rejected = 0
    for key in ("rm_r_se", "rm_alpha_ae_deg"):
        (row,), (line,) = st[key]["table"], st[key]["text"]
        assert 0 <= row["W-spher"] <= 1
        rejected += _check_sphericity_line(row, line)
    # the quick run's Table I r error: Mauchly p 6e-8, eps 0.51 (the case reported)
    assert rejected >= 1
    md = render_markdown(build_blocks(dict(quick_results, statistics=st), cfg, quick_report))
    assert "where it rejects sphericity the line says so and gives the Greenhouse–Geisser epsilon" in md
    assert "F tests and p values are uncorrected for sphericity" in md
    assert "The mixed ANOVAs have no Mauchly's test" not in md


def test_quick_report_mixed_anovas_give_the_gg_p_where_mauchly_rejects(quick_results):
    # that the report prints every one of these lines: test_quick_report_prints_the_borderline_p_it_computed
    cfg = StudyConfig.from_toml().with_quick()
    st = study_statistics(quick_results, cfg)
    rejected = 0
    for key in ("mixed_r_se", "mixed_alpha_ae_deg"):
        for row, line in zip(st[key]["table"], st[key]["text"], strict=True):
            if row["Stratum"] == "between":
                assert row["sphericity"] is None and "Mauchly" not in line
                continue
            assert 0 <= row["W-spher"] <= 1 and 0 <= row["p-spher"] <= 1
            rejected += _check_sphericity_line(row, line)
    assert rejected >= 1
    # the borderline case, to its digits: the network errors (float32) may differ on another
    # machine's kernels, so elsewhere it is said to be skipped rather than silently passed
    row = next(r for r in st["mixed_r_se"]["table"] if r["Source"] == "size * method")
    if not 0.05 < row["p-unc"] < 0.055:
        pytest.skip(f"this machine's quick run gives size * method p = {row['p-unc']:.4g}, not the borderline "
                    "0.0547 the exact line below is written for")
    assert ("size * method: F(2, 312) = 2.93, p = 0.0547; Mauchly's test rejects sphericity "
            "(W = 0.844, p < 0.0001): Greenhouse–Geisser eps = 0.86, p = 0.0626") in st["mixed_r_se"]["text"]


def test_pingouin_two_way_table_gets_the_gg_p_where_mauchly_rejects():
    # the task study prints pingouin's own two-way table (names with underscores)
    table = pd.DataFrame({
        "Source": ["method", "size", "method * size"], "ddof1": [1, 2, 2], "ddof2": [39, 78, 78],
        "F": [8.78, 26.1, 1.2], "p_unc": [0.00518, 2.1e-9, 0.31], "p_GG_corr": [0.00518, 4.8e-8, 0.30],
        "eps": [1.0, 0.8126, 0.93], "sphericity": [True, False, True], "W_spher": [math.nan, 0.769, 0.9],
        "p_spher": [1.0, 0.00688, 0.4]})
    assert format_anova(table, label=True) == [
        "method: F(1, 39) = 8.78, p = 0.00518",
        "size: F(2, 78) = 26.1, p < 0.0001; Mauchly's test rejects sphericity (W = 0.769, p = 0.00688): "
        "Greenhouse–Geisser eps = 0.81, p < 0.0001",
        "method * size: F(2, 78) = 1.20, p = 0.310",
    ]
    # corrected lines are already the Greenhouse-Geisser test: nothing beside them
    assert format_anova(table, corrected=True)[1] == "F(1.63, 63.38) = 26.1, p < 0.0001"


def test_task_report_says_where_the_gg_p_is_given(tmp_path, monkeypatch):
    import dmpmanifold.study.task_report as task_report
    from test_task_study_probe import TINY, _paragraphs, _run

    monkeypatch.setattr(task_report, "write_task_report", lambda *a, **k: {})
    res = _run(TINY, tmp_path / "r")
    text = " ".join(_paragraphs(res, TINY))
    assert ("where a Mauchly's test (the repeated-measures ANOVA's, and the mixed ANOVA's of the size on the "
            "covariance pooled within the methods) rejects sphericity, the line says so") in text
    assert "The mixed ANOVA has no Mauchly's test" not in text


def test_task_study_mixed_anova_with_two_sizes_is_spherical_and_says_nothing_new(tmp_path, monkeypatch):
    # TINY has two sizes: sphericity holds without a test, and the lines are the uncorrected ones
    import dmpmanifold.study.task_report as task_report
    from test_task_study_probe import TINY, _run

    monkeypatch.setattr(task_report, "write_task_report", lambda *a, **k: {})
    res = _run(TINY, tmp_path / "r")
    checked = 0
    for rec in res["statistics"].values():
        mixed = rec.get("mixed_method_between")
        if mixed is None:
            continue
        for row, line in zip(mixed["table"], mixed["text"], strict=True):
            within = row["Stratum"] == "within"
            assert row["sphericity"] is (True if within else None)
            assert row["W-spher"] is None and row["p-spher"] is None and row["eps"] == (1.0 if within else None)
            assert "Mauchly" not in line and "Greenhouse" not in line and "(" not in line.split("=", 1)[1]
            checked += within
    assert checked


# --------------------------------------------------------------------------------------
# an impossible Mauchly's test (pingouin < 0.7 gave W = 3795.5): null, with the reason
# --------------------------------------------------------------------------------------


def _with_mauchly(monkeypatch, **columns):
    """pingouin.rm_anova as the statistics module calls it, its Mauchly columns replaced."""
    import dmpmanifold.study.statistics as statistics

    real = statistics.pg.rm_anova

    def patched(*args, **kwargs):
        table = real(*args, **kwargs)
        for name, value in columns.items():
            table.loc[0, name] = value
        return table

    monkeypatch.setattr(statistics.pg, "rm_anova", patched)


def _three_sources(spherical: bool = False) -> pd.DataFrame:
    rng = np.random.default_rng(3)
    # spherical: a pattern whose Mauchly W pingouin 0.7 gives as 1 + 3.6e-15
    noise = (0.01 * ((np.arange(12) * np.arange(2, 5)[:, None]) % 3) if spherical
             else rng.normal(0.0, [[0.01], [0.05], [0.2]], (3, 12)))
    rows = [{"source": s, "point": i, "err": 0.1 * (i % 5) + k * 0.03 + noise[k, i]}
            for k, s in enumerate(("robot", "ballistic", "attenuated")) for i in range(12)]
    return pd.DataFrame(rows)


@pytest.mark.parametrize("columns, reason", [
    ({"W-spher": 3795.5}, "pingouin gave Mauchly W = 3795.5, outside [0, 1]"),
    ({"W-spher": -0.2}, "pingouin gave Mauchly W = -0.2, outside [0, 1]"),
    ({"W-spher": float("inf")}, "pingouin gave a non-finite Mauchly W (inf)"),
    ({"W-spher": float("nan")}, "pingouin gave a non-finite Mauchly W (nan)"),
    ({"p-spher": 1.7}, "pingouin gave Mauchly p = 1.7, outside [0, 1]"),
])
def test_impossible_mauchly_w_is_recorded_null_with_a_reason(monkeypatch, columns, reason):
    from dmpmanifold.study.statistics import anova_records, rm_anova

    _with_mauchly(monkeypatch, sphericity=False, **columns)
    table = rm_anova(_three_sources(), dv="err", within="source", subject="point")
    (rec,) = anova_records(table)
    assert rec["W-spher"] is None and rec["p-spher"] is None and rec["sphericity"] is None
    assert rec["spher-note"] == reason
    json.dumps(rec, allow_nan=False)
    (line,) = format_anova(table)
    assert "rejects" not in line and "holds" not in line
    assert line.endswith(f" (no sphericity verdict: {reason}; "
                         f"Greenhouse–Geisser eps = {rec['eps']:.2f}, "
                         f"{format_p(float(table['p-GG-corr'].iloc[0]))})")
    # the same from the records as results.json holds them
    assert format_anova(pd.DataFrame([rec])) == [line]


def test_a_possible_mauchly_w_is_kept(monkeypatch):
    from dmpmanifold.study.statistics import rm_anova

    row = rm_anova(_three_sources(), dv="err", within="source", subject="point").iloc[0]
    assert 0 < row["W-spher"] < 1 and row["sphericity"] in (True, False) and "spher-note" not in row.index
    # pingouin's W for spherical data is 1 + 3.6e-15: rounding, not an impossible test
    row = rm_anova(_three_sources(spherical=True), dv="err", within="source", subject="point").iloc[0]
    assert row["W-spher"] == pytest.approx(1.0, abs=1e-12) and bool(row["sphericity"])
    _with_mauchly(monkeypatch, **{"W-spher": 1.0, "p-spher": 0.0})  # the ends of the range
    row = rm_anova(_three_sources(), dv="err", within="source", subject="point").iloc[0]
    assert row["W-spher"] == 1.0 and row["p-spher"] == 0.0 and "spher-note" not in row.index


def test_pingouin_table_with_impossible_w_prints_no_verdict():
    # format_anova takes pingouin's own tables too: its verdict beside W = 3795.5 is not printed
    table = pd.DataFrame({"Source": ["size"], "ddof1": [2], "ddof2": [78], "F": [26.1], "p_unc": [2.1e-9],
                          "p_GG_corr": [4.8e-8], "eps": [0.81], "sphericity": [False], "W_spher": [3795.5],
                          "p_spher": [0.0]})
    assert format_anova(table) == ["F(2, 78) = 26.1, p < 0.0001 (no sphericity verdict: pingouin gave "
                                   "Mauchly W = 3795.5, outside [0, 1]; Greenhouse–Geisser eps = 0.81, p < 0.0001)"]


def test_throw_report_prints_no_verdict_from_an_impossible_w(monkeypatch, quick_results, quick_report):
    _with_mauchly(monkeypatch, sphericity=False, **{"W-spher": 3795.5})
    cfg = StudyConfig.from_toml().with_quick()
    st = study_statistics(quick_results, cfg)
    for key in ("rm_r_se", "rm_alpha_ae_deg"):
        (rec,) = st[key]["table"]
        assert rec["W-spher"] is None and rec["sphericity"] is None
        (line,) = st[key]["text"]
        assert "rejects sphericity" not in line and "Mauchly W = 3795.5, outside [0, 1]" in line
    md = render_markdown(build_blocks(dict(quick_results, statistics=st), cfg, quick_report))
    assert "no sphericity verdict: pingouin gave Mauchly W = 3795.5, outside [0, 1]" in md
    for key in ("rm_r_se", "rm_alpha_ae_deg"):  # the mixed ANOVAs' own tests may reject, rightly
        assert f"- {st[key]['text'][0]}" in md


# --------------------------------------------------------------------------------------
# the run time: the steps' time, labelled as such
# --------------------------------------------------------------------------------------


def test_throw_report_labels_its_time_as_the_steps_time(quick_results, quick_report):
    # timings_s.total sums the steps (a quick run: 40 s of a 49.5 s command, 4 s of 11.9 s when
    # resumed from its cache); "total 40 s" read as the command's time
    md = render_markdown(build_blocks(quick_results, StudyConfig.from_toml().with_quick(), quick_report))
    first = md.split("\n\n")[1]
    t, c = quick_results["timings_s"]["total"], quick_results["cache"]
    assert (f"; the study's steps took {t:.0f} s in this run (start-up and writing the report not counted; "
            f"cache: {c['hits']} unit{'' if c['hits'] == 1 else 's'} reused, {c['misses']} computed).") in first
    assert "total" not in first


def test_task_report_labels_its_time_as_the_steps_time(tmp_path, monkeypatch):
    import dmpmanifold.study.task_report as task_report
    from test_task_study_probe import TINY, _paragraphs, _run

    monkeypatch.setattr(task_report, "write_task_report", lambda *a, **k: {})
    res = _run(TINY, tmp_path / "r")
    first = _paragraphs(res, TINY)[0]
    t, c = res["timings_s"]["total"], res["cache"]
    assert (f"; the study's steps took {t:.1f} s in this run (start-up and writing the report not counted; "
            f"cache: {c['hits']} unit{'' if c['hits'] == 1 else 's'} reused, {c['misses']} computed).") in first
    assert "total" not in first
