"""The study reports' figures and wording as a reviewer reads them: ticks, axis labels,
titles, counts and notation (a QA pass of the quick throw and strike reports)."""

from __future__ import annotations

import json
import re

import pytest


def _summary(scale: float) -> dict:
    return {"summary": {"R_msae": 0.1 * scale, "r_msae": 0.05 * scale, "beta_mae_deg": 2.0 * scale,
                        "alpha_mae_deg": 1.0 * scale}}


def _captured(module, monkeypatch) -> list:
    """The figures ``module`` saves, as matplotlib objects (after they are drawn)."""
    drawn = []
    save = module.save_study_figure
    monkeypatch.setattr(module, "save_study_figure", lambda fig, path: (drawn.append(fig), save(fig, path))[1])
    return drawn


def _visible_labels(axis) -> list[str]:
    lo, hi = sorted(axis.get_view_interval())
    ticks = axis.get_major_ticks() + axis.get_minor_ticks()
    return [t.label1.get_text() for t in ticks if lo <= t.get_loc() <= hi and t.label1.get_text()]


def test_throw_fig8_labels_x_with_the_sizes_trained(tmp_path, monkeypatch):
    # the quick run trains on 2^3, 3^3, 5^3 tuples; the x axis showed 10^1 and 10^2 only
    from dmpmanifold.tasks.throw.study import figures

    sizes = {flight: {m: {str(q): _summary(1 / q) for q in (2, 3, 5)} for m in ("kernel", "dnn", "knn")}
             for flight in ("ballistic", "attenuated")}
    drawn = _captured(figures, monkeypatch)
    figures.plot_sizes(sizes, tmp_path / "fig8.png")
    (fig,) = drawn
    assert len(fig.axes) == 8
    for ax in fig.axes:
        assert _visible_labels(ax.xaxis) == ["8", "27", "125"], ax.get_title()


def _task_results() -> dict:
    """A task study's results as the report reads them: the strike's parameters, errors of
    the quick run's order (d_m 0.4-6 %, tau_s 0.5-7 %: within one or two decades)."""
    def err(rel, mae):
        return {"mean_relative_error": rel, "mae": mae}

    def rec(scale, **more):
        return {"meta_errors": {"tau_s": err(0.07 * scale, 0.05 * scale), "psi_deg": err(None, 9.0 * scale)},
                "task_errors": {"d_m": err(0.06 * scale, 0.01 * scale), "phi_deg": err(None, 3.0 * scale)}, **more}

    return {"task": {"name": "strike", "meta": [["tau_s", 0.5, 1.1], ["psi_deg", -20.0, 20.0]],
                     "meta_kinds": ["time", "angle"], "task": [["d_m", 0.3, 1.0], ["phi_deg", -17.0, 17.0]],
                     "task_kinds": ["length", "angle"]},
            "kernels": {str(k): rec(1 / k ** 2, kernels=k * k) for k in (2, 3, 4)},
            "sizes": {m: {str(q): rec(1 / q ** 2, n_train=q * q) for q in (3, 5, 8)} for m in ("kernel", "dnn")}}


def test_task_report_figures_label_log_y_axes_with_plain_numbers(tmp_path, monkeypatch):
    # the strike report's y axes read 6x10^0, 4x10^-1 (matplotlib's log labels), where the
    # throw's read 6, 0.4
    from dmpmanifold.study import task_report

    drawn = _captured(task_report, monkeypatch)
    task_report.plot_task_kernels(_task_results(), tmp_path / "fig7.png")
    task_report.plot_task_sizes(_task_results(), tmp_path / "fig8.png")
    assert len(drawn) == 2
    for fig in drawn:
        for ax in fig.axes:
            labels = _visible_labels(ax.yaxis)
            assert len(labels) >= 2, (ax.get_title(), ax.get_ylim())
            for text in labels:
                assert re.fullmatch(r"\d+(\.\d+)?", text), (ax.get_title(), text)


def _check_readable(fig) -> None:
    """Every panel has axis labels (the y label with its unit in brackets) and a title; a
    figure with several series in a panel has a legend."""
    several = False
    for ax in fig.axes:
        where = ax.get_title() or repr(ax)
        assert ax.get_xlabel(), where
        assert re.search(r"\[.+\]", ax.get_ylabel()), where
        assert ax.get_title(), ax.get_ylabel()
        several |= len([h for h in ax.get_legend_handles_labels()[1] if not h.startswith("_")]) > 1
    if several:
        assert any(ax.get_legend() is not None for ax in fig.axes)


def _table1() -> dict:
    def rec(n_train, r, alpha):
        return {"n_train": n_train, "n_test": 12, "summary": {"r_msae": r, "r_msae_sd": r / 3,
                                                              "alpha_mae_deg": alpha, "alpha_mae_deg_sd": alpha / 2}}

    return {"robot": rec(45, 0.0129, 0.22), "ballistic": rec(125, 0.0009, 0.0086), "attenuated": rec(64, 0.062, 0.86)}


def test_throw_table1_bars_name_the_sets_and_the_test_they_were_scored_on(tmp_path, monkeypatch):
    # the bars had no x-axis label, bare source names and the title "robot test set"
    from dmpmanifold.tasks.throw.study import figures

    drawn = _captured(figures, monkeypatch)
    figures.plot_table1(_table1(), tmp_path / "table1.png")
    (fig,) = drawn
    _check_readable(fig)
    for ax in fig.axes:
        assert ax.get_xlabel() == "training set (tuples trained on)"
        assert [t.get_text() for t in ax.get_xticklabels()] == ["robot (45)", "ballistic (125)", "attenuated (64)"]
    assert fig.get_suptitle() == "Table I: errors on the robot's 12 test targets (mean, whiskers one SD)"


def test_throw_study_figures_say_what_each_panel_shows(tmp_path, monkeypatch):
    # Fig. 8's four panels per row were all titled only "ballistic" (or "attenuated");
    # Fig. 7 wrote the kernel count as k^3 where the report writes 3³
    from dmpmanifold.tasks.throw.study import figures

    kernels = {flight: {str(k): _summary(1 / k) for k in (2, 3, 4)} for flight in ("ballistic", "attenuated")}
    sizes = {flight: {m: {str(q): _summary(1 / q) for q in (2, 3, 5)} for m in ("kernel", "dnn")}
             for flight in ("ballistic", "attenuated")}
    drawn = _captured(figures, monkeypatch)
    figures.plot_kernels(kernels, tmp_path / "fig7.png")
    figures.plot_sizes(sizes, tmp_path / "fig8.png")
    fig7, fig8 = drawn
    for fig in drawn:
        _check_readable(fig)
    assert {ax.get_xlabel() for ax in fig7.axes} == {"number of kernels (k³)"}
    titles = [ax.get_title() for ax in fig8.axes]
    assert titles == [f"{flight}: {what}" for flight in ("ballistic", "attenuated")
                      for what in ["task (landing, re-thrown)"] * 2 + ["meta (endpoint)"] * 2]


def test_task_study_figures_say_what_each_panel_shows(tmp_path, monkeypatch):
    from dmpmanifold.study import task_report

    drawn = _captured(task_report, monkeypatch)
    task_report.plot_task_kernels(_task_results(), tmp_path / "fig7.png")
    task_report.plot_task_sizes(_task_results(), tmp_path / "fig8.png")
    for fig in drawn:
        _check_readable(fig)


# --------------------------------------------------------------------------------------
# wording: counts and grid notation
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def quick_results(quick_report):
    return json.loads((quick_report / "results.json").read_text())


def _throw_markdown(results, out) -> str:
    from dmpmanifold.study.render import render_markdown
    from dmpmanifold.tasks.throw.study.config import StudyConfig
    from dmpmanifold.tasks.throw.study.report import build_blocks

    return render_markdown(build_blocks(results, StudyConfig.from_toml().with_quick(), out))


def test_counts_take_the_number_of_their_noun():
    from dmpmanifold.study.task_report import cache_text, count_text

    assert [count_text(n, "depth") for n in (0, 1, 4)] == ["0 depths", "1 depth", "4 depths"]
    assert count_text(1, "learning rate") == "1 learning rate"
    assert count_text(2, "axis", "axes") == "2 axes"
    assert cache_text({"cache": {"hits": 1, "misses": 9}}) == "cache: 1 unit reused, 9 computed"


def test_throw_report_counts_and_grids_read_in_one_notation(quick_results, quick_report):
    # the quick report read "grid of 1 depths × 2 widths × 1 learning rates", "1 Gauss-Newton
    # step(s)", "a 11³ grid" and, in the library's paragraph, "a 5^3 factorial"
    md = _throw_markdown(quick_results, quick_report)
    assert "grid of 1 depth × 2 widths × 1 learning rate, at most 150 epochs, searched per size" in md
    assert not re.search(r"\b1 (depths|widths|learning rates|Gauss-Newton steps|units)\b", md)
    assert "(s)" not in md
    assert not re.search(r"\^\d", md)  # one notation for powers: 11³
    assert not re.search(r"\ba (8|11|18)\d*\b", md)  # "a 11³ grid"
    q = quick_results["ranges"]["ballistic"]["q"]
    assert f"On a grid of {q}³ points over the box, measured in this run" in md
    arm = quick_results["arm_check"]
    assert f"on a factorial grid of {arm['q']}³ points over the meta box ({arm['n']} throws," in md
    lib = quick_results["library"]
    assert f"each fitted on a factorial set of {lib['q_train']}³ tuples over its own box" in md
    assert f"({lib['refine']} Gauss-Newton step{'' if lib['refine'] == 1 else 's'} through its forward model)" in md


def test_task_report_network_grid_counts_read_singular_for_one(tmp_path, monkeypatch):
    import dmpmanifold.study.task_report as task_report
    from test_task_study_probe import TINY, _paragraphs, _run

    monkeypatch.setattr(task_report, "write_task_report", lambda *a, **k: {})
    res = _run(TINY, tmp_path / "r")
    text = " ".join(_paragraphs(res, TINY))
    assert (f"Kernel map ({TINY.sizes_n_kernels} kernels per axis) on factorial sets, the network (grid of 1 depth × "
            "1 width × 1 learning rate, at most 5 epochs) on uniform sets") in text
    assert not re.search(r"\b1 (depths|widths|learning rates)\b", text)


def test_library_table_names_its_r_error_the_scaled_error_it_is(quick_results, quick_report):
    # the column "MAE r" printed r_mae_frac, the mean of |r - r_target| / r_target
    # (steps.unit_library), in %: a scaled error (the paper's MSAE), not a mean absolute one
    md = _throw_markdown(quick_results, quick_report)
    assert ("| member | aim [deg] | scored | MSAE r | max scaled r error | MAE alpha | max alpha error | "
            "share of the region |") in md
    assert "MAE r |" not in md
    assert "r errors scaled by the target's r (|Δr|/r, as MSAE, Eq. 8), alpha errors absolute." in md
    for name, m in quick_results["library"]["members"].items():
        if m["n_scored"]:
            row = next(ln for ln in md.splitlines() if ln.startswith(f"| {name} |"))
            assert f"| {100 * m['r_mae_frac']:.3g} % |" in row


# --------------------------------------------------------------------------------------
# Table I's pairwise comparisons
# --------------------------------------------------------------------------------------


def test_table1_section_prints_the_pairwise_tests_results_json_holds(quick_results, quick_report):
    # findings.study_statistics records paired t tests between the training sets (pairwise,
    # Bonferroni) beside the repeated-measures ANOVA; the report printed only the ANOVA
    from dmpmanifold.study.statistics import format_p

    md = _throw_markdown(quick_results, quick_report)
    section = md[md.index("## 4. Training-data source"):md.index("## The library of typical throws")]
    n_test = quick_results["table1"]["robot"]["n_test"]
    assert (f"paired two-sided t tests, each pair's errors at the same {n_test} robot test targets, p corrected "
            "for the 3 pairs of each error (Bonferroni)") in section
    assert ("| error | pair (A − B) | mean A | mean B | t (df) | p uncorrected | p (Bonferroni) | Hedges' g |"
            in section)
    st = quick_results["statistics"]
    n_rows = 0
    for key, name, scale, unit in (("rm_r_se", "scaled r error", 100, " %"), ("rm_alpha_ae_deg", "alpha error", 1, "°")):
        for pw in st[key]["pairwise"]:
            assert pw["p-adjust"] == "bonf" and pw["alternative"] == "two-sided"
            assert pw["dof"] == n_test - 1  # paired: one difference per test target
            cells = [name, f"{pw['A']} − {pw['B']}", f"{scale * pw['mean(A)']:.3g}{unit}",
                     f"{scale * pw['mean(B)']:.3g}{unit}", f"t({pw['dof']:g}) = {pw['T']:.2f}",
                     format_p(pw["p-unc"]).removeprefix("p = ").removeprefix("p "),
                     format_p(pw["p-corr"]).removeprefix("p = ").removeprefix("p "), f"{pw['hedges']:.2f}"]
            assert "| " + " | ".join(cells) + " |" in section
            n_rows += 1
    assert n_rows == 6
    # the means are Table I's: the same errors at the same targets
    t1 = quick_results["table1"]
    first = st["rm_r_se"]["pairwise"][0]
    assert first["mean(A)"] == pytest.approx(t1[first["A"]]["summary"]["r_msae"])


def test_table1_section_without_recorded_pairwise_tests_prints_none(quick_results, quick_report):
    import copy

    results = copy.deepcopy(quick_results)
    for key in ("rm_r_se", "rm_alpha_ae_deg"):
        del results["statistics"][key]["pairwise"]
    md = _throw_markdown(results, quick_report)
    assert "Pairwise comparisons" not in md and "pair (A − B)" not in md
