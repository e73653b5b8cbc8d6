"""What the throw study's report says, against the results it was made from.

The report is rebuilt from the session's quick report's ``results.json`` (the ``quick_report``
fixture), so no study runs here beyond that shared one.
"""

from __future__ import annotations

import copy
import json
from dataclasses import replace

import pytest

from dmpmanifold.study.render import render_markdown
from dmpmanifold.tasks.throw.study.config import StudyConfig
from dmpmanifold.tasks.throw.study.findings import PAPER
from dmpmanifold.tasks.throw.study.report import build_blocks


@pytest.fixture(scope="module")
def quick_results(quick_report):
    return json.loads((quick_report / "results.json").read_text())


def _markdown(results, cfg, out):
    return render_markdown(build_blocks(results, cfg, out))


def _findings_row(md: str, label: str) -> list[str]:
    line = next(ln for ln in md.splitlines() if ln.startswith(f"| {label} |"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_attenuated_harder_names_the_size_it_was_judged_at(quick_results, quick_report):
    # the finding compares the errors at the run's largest size; the quick run's 125 tuples
    # are short of the paper's converged sizes (500 for the network), so "converged" is not
    # what the run measured
    cfg = StudyConfig.from_toml().with_quick()
    md = _markdown(quick_results, cfg, quick_report)
    size = quick_results["findings"]["attenuated_harder"]["size"]
    assert size == max(quick_results["config"]["sizes_q"]) ** 3
    how = _findings_row(md, "Attenuated model harder than ballistic")[3]
    assert "converged" not in how
    assert f"{size} tuples" in how


def test_table1_text_gives_the_set_sizes_the_run_trained_on(quick_results, quick_report):
    # table1.sim_q = 4 trains the simulations' maps on 64 factorial tuples: the sentence must
    # not keep the default's 125 (the table beside it already shows n_train)
    results = copy.deepcopy(quick_results)
    for source in ("ballistic", "attenuated"):
        results["table1"][source]["n_train"] = 64
    cfg = replace(StudyConfig.from_toml().with_quick(), table1_sim_q=4)
    md = _markdown(results, cfg, quick_report)
    para = next(ln for ln in md.splitlines() if "trains one map" in ln)
    assert "125" not in para
    assert "(64 and 64 factorial tuples)" in para
    robot = results["table1"]["robot"]
    assert f"robot's set ({robot['n_train']} tuples)" in para
    assert f"its {robot['n_test']} test targets" in para
    assert robot["n_test"] == len(robot["r_se"])


def _labelled_y_ticks(ax) -> list[str]:
    lo, hi = sorted(ax.get_ylim())
    ticks = [(t.get_loc(), t.label1.get_text()) for t in ax.yaxis.get_major_ticks() + ax.yaxis.get_minor_ticks()]
    return [text for loc, text in ticks if lo <= loc <= hi and text]


def test_fig7_log_axes_within_one_decade_still_carry_numbers(tmp_path, monkeypatch):
    # the quick run's attenuated errors (MSAE 2.2-6.3 %, MAE 0.35-0.77 deg) lie within one
    # decade: with the minor tick labels blanked those panels had no number on the y axis
    from dmpmanifold.tasks.throw.study import figures

    summary = lambda R, r, beta, alpha: {"summary": {"R_msae": R, "r_msae": r, "beta_mae_deg": beta, "alpha_mae_deg": alpha}}
    kernels = {"attenuated": {"2": summary(0.0628, 0.0614, 0.772, 0.349), "3": summary(0.0287, 0.0593, 0.638, 0.535),
                              "4": summary(0.0221, 0.0575, 0.467, 0.393)}}
    drawn = []
    save = figures.save_study_figure
    monkeypatch.setattr(figures, "save_study_figure", lambda fig, path: (drawn.append(fig), save(fig, path))[1])
    figures.plot_kernels(kernels, tmp_path / "fig7.png")
    (fig,) = drawn
    for ax in fig.axes:
        assert len(_labelled_y_ticks(ax)) >= 2, (ax.get_title(), ax.get_ylim())
        # the kernel counts are the x labels, and nothing overprints them
        assert [t.get_text() for t in ax.get_xticklabels()] == ["8", "27", "64"]
        assert not [t.label1.get_text() for t in ax.xaxis.get_minor_ticks() if t.label1.get_text()]


def test_table1_figure_caption_says_what_the_whiskers_are(quick_results, quick_report):
    # plot_table1 draws mean bars with one-SD whiskers; the caption named neither
    md = _markdown(quick_results, StudyConfig.from_toml().with_quick(), quick_report)
    n_test = quick_results["table1"]["robot"]["n_test"]
    assert f"*Table I as bars: each training set's mean error over the {n_test} robot test targets, whiskers one SD.*" in md


def test_kernel_plateau_table_states_the_rule_that_picked_ours(quick_results, quick_report):
    md = _markdown(quick_results, StudyConfig.from_toml().with_quick(), quick_report)
    pl = quick_results["findings"]["kernel_plateau"]
    assert pl["criterion"] == "fewest kernels within 10 % of the best MSAE_r"
    assert f"| model | plateau: paper | plateau: ours ({pl['criterion']}) |" in md
    # and each model's count follows from the kernel table by that rule
    for flight, rec in pl["ours"].items():
        by_k = quick_results["kernels"][flight]
        errs = {int(k): v["summary"]["r_msae"] for k, v in by_k.items()}
        first = min(k for k, e in errs.items() if e <= 1.1 * min(errs.values()) + 1e-12)
        assert rec["kernels"] == first ** 3
        assert f"| {flight} | {PAPER['kernel_plateau_kernels'][flight]} kernels | {first ** 3} kernels |" in md


def test_statistics_section_says_its_p_values_are_uncorrected(quick_results, quick_report):
    # the throw's ANOVA lines use pingouin's uncorrected p (format_anova's default); the
    # report did not say so, beside a task report that gives its kernel-count test corrected
    md = _markdown(quick_results, StudyConfig.from_toml().with_quick(), quick_report)
    assert "F tests and p values are uncorrected for sphericity" in md
    st = quick_results["statistics"]["mixed_r_se"]
    size = next(row for row in st["table"] if row["Source"] == "size")
    assert size["eps"] < 1 and size["p-GG-corr"] > size["p-unc"]  # the correction would change p
    # the printed line is the uncorrected test: df 2 and 2 x subjects, not scaled by eps
    line = next(x for x in st["text"] if x.startswith("size:"))
    assert line.startswith(f"size: F({size['DF']}, {size['DF_error']}) = ")
    assert f"- {line}" in md


def test_task_study_figures_label_x_with_the_counts_and_nothing_between(tmp_path, monkeypatch):
    # the strike study's Fig. 8 printed log minor labels 3x10^1 and 4x10^1 over each other
    # between its 25 and 64 rows; Fig. 7 printed 6x10^0 between its 4 and 9 kernels
    from dmpmanifold.study import task_report

    def err(rel, mae):
        return {"mean_relative_error": rel, "mae": mae}

    def rec(scale, **more):
        return {"meta_errors": {"tau_s": err(0.07 * scale, 0.05 * scale)},
                "task_errors": {"phi_deg": err(None, 0.3 * scale)}, **more}

    results = {"task": {"meta": [["tau_s", 0.5, 1.1]], "meta_kinds": ["time"],
                        "task": [["phi_deg", -17.0, 17.0]], "task_kinds": ["angle"]},
               "kernels": {str(k): rec(1 / k, kernels=k * k) for k in (2, 3, 4)},
               "sizes": {m: {str(q): rec(1 / q, n_train=q * q) for q in (3, 5, 8)} for m in ("kernel", "dnn")}}
    drawn = []
    save = task_report.save_study_figure
    monkeypatch.setattr(task_report, "save_study_figure", lambda fig, path: (drawn.append(fig), save(fig, path))[1])
    task_report.plot_task_kernels(results, tmp_path / "fig7.png")
    task_report.plot_task_sizes(results, tmp_path / "fig8.png")
    fig7, fig8 = drawn
    for fig, labels in ((fig7, ["4", "9", "16"]), (fig8, ["9", "25", "64"])):
        for ax in fig.axes:
            assert [t.get_text() for t in ax.get_xticklabels()] == labels
            assert not [t.label1.get_text() for t in ax.xaxis.get_minor_ticks() if t.label1.get_text()]


def test_kernel_plateau_at_the_most_kernels_tested_reads_as_not_reached(quick_results, quick_report):
    # a model whose MSAE_r still falls by more than 10 % to the last count: the rule's pick is
    # that last count, which is where the run stopped looking, not a plateau it saw
    from dmpmanifold.tasks.throw.study.findings import _kernel_plateau

    res = copy.deepcopy(quick_results)
    by_k = res["kernels"]["attenuated"]
    ks = sorted(by_k, key=int)
    for i, k in enumerate(ks):
        by_k[k]["summary"]["r_msae"] = 0.10 / 2**i
    f = {k: v for k, v in res["findings"].items() if k != "kernel_plateau"}
    _kernel_plateau(f, res["kernels"])
    res["findings"] = f
    last = int(ks[-1]) ** 3
    assert f["kernel_plateau"]["ours"]["attenuated"] == {"k_per_axis": int(ks[-1]), "kernels": last, "reached": False}
    md = _markdown(res, StudyConfig.from_toml().with_quick(), quick_report)
    assert (f"| attenuated | {PAPER['kernel_plateau_kernels']['attenuated']} kernels | not reached: still falling by "
            f"more than 10 % to the most tested, {last} kernels |") in md
    # the quick run's own ballistic rows are untouched: a plateau before the last count reads as it did
    ball = f["kernel_plateau"]["ours"]["ballistic"]
    assert ball["reached"] == (ball["k_per_axis"] < max(int(k) for k in res["kernels"]["ballistic"]))
    if ball["reached"]:
        assert f"| ballistic | {PAPER['kernel_plateau_kernels']['ballistic']} kernels | {ball['kernels']} kernels |" in md


def test_table1_quotes_the_papers_numbers_as_printed(quick_results, quick_report):
    # the paper's Table I: Physical (45) 32 (0.07) / 4.00 (2.72); Ballistic (125) 3 (0.00) /
    # 0.09 (.05); Attenuated (125) 2 (0.01) / 2.41 (0.46). Significant digits had made them
    # "4 (2.7)" and "3 (0)", numbers the paper does not print (README quotes 4.00 (2.72))
    md = _markdown(quick_results, StudyConfig.from_toml().with_quick(), quick_report)
    printed = {"robot": ("32 (0.07)", "4.00 (2.72)"), "ballistic": ("3 (0.00)", "0.09 (0.05)"),
               "attenuated": ("2 (0.01)", "2.41 (0.46)")}
    for source, (r, alpha) in printed.items():
        row = _findings_row(md, f"{source} ({quick_results['table1'][source]['n_train']})")
        assert row[3:5] == [r, alpha]


def test_sizes_text_gives_the_network_grid_the_run_searched(quick_results, quick_report):
    # --quick searches 1 depth x 2 widths x 1 rate (2 networks, 150 epochs): "full grid search"
    # read as the paper's 48-network grid
    quick = StudyConfig.from_toml().with_quick()
    md = _markdown(quick_results, quick, quick_report)
    assert "full grid search" not in md
    assert (len(quick.dnn_hidden_layers), len(quick.dnn_neurons), len(quick.dnn_learning_rates)) == (1, 2, 1)
    assert (f"the network (grid of 1 depth × 2 widths × 1 learning rate, at most {quick.dnn_max_epochs} epochs, "
            "searched per size)") in md
    assert quick_results["config"]["dnn_neurons"] == list(quick.dnn_neurons)  # the grid the results came from
    full = StudyConfig.from_toml()
    assert "the network (grid of 4 depths × 4 widths × 3 learning rates, at most 1000 epochs, searched per size)" in \
        _markdown(quick_results, full, quick_report)


def test_tables_count_the_plans_clipped_to_the_box(quick_results, quick_report):
    # the quick run's attenuated map plans 11 of the 12 robot targets outside the meta box;
    # each is clipped before the throw, which the errors beside it did not say
    md = _markdown(quick_results, StudyConfig.from_toml().with_quick(), quick_report)
    assert "| training set (size) |" in md and "ours: plans outside the box (clipped) |" in md
    for source, rec in quick_results["table1"].items():
        row = _findings_row(md, f"{source} ({rec['n_train']})")
        assert row[5] == f"{rec['summary']['n_outside_box']}/{rec['n_test']}"
    assert sum(rec["summary"]["n_outside_box"] for rec in quick_results["table1"].values()) > 0  # not all 0/12
    largest = str(max(quick_results["config"]["sizes_q"]))
    lines = md.splitlines()
    for flight, by_m in quick_results["sizes"].items():
        for method, by_q in by_m.items():
            rec = by_q[largest]
            row = next(ln for ln in lines if ln.startswith(f"| {flight} | {method} | "))
            assert row.endswith(f"| {rec['summary']['n_outside_box']}/{len(rec['r_se'])} |")
            assert len(rec["r_se"]) == quick_results["config"]["test_n"] == 40
    assert "clipped to the box before it is re-thrown" in md


def test_robot_finding_says_it_compares_the_means(quick_results, quick_report):
    # the paper finds the simulation maps' errors "significantly lower"; the run compares the
    # Table I means (findings: r_msae < the robot's), which "Table I, robot: mujoco" left unsaid
    md = _markdown(quick_results, StudyConfig.from_toml().with_quick(), quick_report)
    row = _findings_row(md, "Maps from simulation beat the small robot set (radius)")
    assert row[3] == ("Table I: mean MSAE r below the robot map's (means compared, no test; robot: mujoco; "
                      "the paired tests of the same sets: section 4)")
    # a results.json without the pairwise tests has no section 4 table to point to
    bare = {**quick_results, "statistics": {k: {kk: vv for kk, vv in v.items() if kk != "pairwise"}
                                            for k, v in quick_results["statistics"].items()}}
    row = _findings_row(_markdown(bare, StudyConfig.from_toml().with_quick(), quick_report),
                        "Maps from simulation beat the small robot set (radius)")
    assert row[3] == "Table I: mean MSAE r below the robot map's (means compared, no test; robot: mujoco)"
    t1 = quick_results["table1"]
    holds = quick_results["findings"]["simulation_maps_beat_robot_map_on_radius"]["holds"]
    for source in ("ballistic", "attenuated"):
        assert holds[source]["r"] == (t1[source]["summary"]["r_msae"] < t1["robot"]["summary"]["r_msae"])


def test_similar_on_large_data_says_when_its_largest_set_is_short_of_the_papers(quick_results, quick_report):
    # the paper's network error levelled off at ~500 tuples (Section 5.3); --quick's largest set
    # is 125, so its verdict on "large data sets" is not at the paper's large sizes
    cfg = StudyConfig.from_toml().with_quick()
    md = _markdown(quick_results, cfg, quick_report)
    rec = quick_results["findings"]["similar_on_large_data"]
    assert rec["size"] == 125 < PAPER["data_plateau_tuples"]["dnn"]["ballistic"] == 500
    how = _findings_row(md, "Similar errors on large data sets")[3]
    assert how == ("125 tuples, errors within a factor of 2; fewer than the ~500 at which the paper's network "
                   "levelled off")
    full = copy.deepcopy(quick_results)
    full["findings"]["similar_on_large_data"]["size"] = 1000  # the full study's largest set
    how = _findings_row(_markdown(full, cfg, quick_report), "Similar errors on large data sets")[3]
    assert how == "1000 tuples, errors within a factor of 2"
