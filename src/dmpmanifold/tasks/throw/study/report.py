"""The study's report: ``report.md`` (with PNGs beside it), a self-contained ``index.html``,
``results.json`` (every number in the report) and the data sets used (CSV).

The report is built once as a list of blocks (headings, paragraphs, tables, figures) and
rendered to both Markdown and HTML, so the two never disagree.
"""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path
from typing import Any

import numpy as np


from ...._json import to_jsonable
from ...._validation import distinct_numbers
from ....persistence import atomic_write_text
from ....study.report_folder import remove_stale_outputs
from ....study.render import Block, render_html, render_markdown
from ....study.task_report import count_text, network_grid_text, steps_time_text
from ..evaluation import beyond_bounds
from ..throw import check_task
from .config import StudyConfig
from .findings import PAPER

#: the paper's ballistic ranges (Section 4.3), beside the library's coverage
PAPER_RANGES_BALLISTIC = {"r_m": (0.5, 1.8), "alpha_deg": (-72.0, 72.0)}



def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _deg(x: float) -> str:
    return f"{x:.3g}°"


def _yes(b: bool) -> str:
    return "yes" if b else "no"


#: pingouin's names of the multiple-comparison corrections (statistics.pairwise's padjust)
_CORRECTIONS = {"bonf": "Bonferroni", "holm": "Holm", "sidak": "Šidák", "fdr_bh": "Benjamini–Hochberg (FDR)",
                "fdr_by": "Benjamini–Yekutieli (FDR)", "none": "none"}


def _p_cell(p: float | None) -> str:
    from ....study.statistics import format_p  # here, not at the top: statistics loads pingouin (~0.65 s beside pandas and scipy)

    return "n/a" if p is None else format_p(p).removeprefix("p = ").removeprefix("p ")


def _ratio_phrase(ratios: list[float | None] | None, what: str) -> str | None:
    """``"at 1.99–3.16x the robot's speed"``, or ``"within 0.3 % of ..."`` for ratios near 1."""
    vals = [v for v in (ratios or ()) if v is not None]
    if not vals:
        return None
    worst = max(abs(v - 1.0) for v in vals)
    if worst < 0.05:
        return f"within {100 * worst:.2g} % of the robot's {what}"
    return f"at {min(vals):.2f}–{max(vals):.2f}× the robot's {what}"


def _plans_outside_text(source: str, plans: dict[str, list[float | None]], n: int) -> str | None:
    """Which bounds of the meta box a source's plans pass, how often and how far."""
    box = check_task(None).config.box
    names = {"R_m": ("R", " m"), "beta_deg": ("beta", "°"), "h_m": ("h", " m")}
    parts = []
    for col, (name, unit) in names.items():
        if col not in plans:
            continue
        v = np.array([np.nan if x is None else x for x in plans[col]], float)
        lo, hi = box[col]
        below, above = beyond_bounds(v, lo, hi)
        if below.any():
            # the digits that tell the plan from the bound: 0.49999 is not "0.5 below 0.5"
            bound, low = distinct_numbers(lo, v[below].min(), digits=3)
            parts.append(f"{name} below the box's {bound}{unit} in {int(below.sum())} of {n} plans (lowest {low}{unit})")
        if above.any():
            bound, high = distinct_numbers(hi, v[above].max(), digits=3)
            parts.append(f"{name} above the box's {bound}{unit} in {int(above.sum())} of {n} plans (highest {high}{unit})")
    return f"the {source} map has {', '.join(parts)}" if parts else None


def _model_vs_robot_text(table1: dict[str, Any], n_test: int) -> str | None:
    """Each simulation model against the robot at the robot's test endpoints, and where the plans
    outside the box lie: what explains a map from simulation that misses the robot's landings."""
    models = []
    for source, rec in table1.items():
        vs = rec.get("vs_robot")
        if not vs:
            continue
        speed, radius = _ratio_phrase(vs.get("release_speed_ratio"), "speed"), _ratio_phrase(vs.get("r_ratio"), "radius")
        said = [f"releases the ball {speed}" if speed else "", f"lands {'it' if speed else 'the ball'} {radius}" if radius else ""]
        if any(said):
            models.append(f"the {source} model {' and '.join(x for x in said if x)}")
    outside = [t for source, rec in table1.items() if rec["summary"].get("n_outside_box") and rec.get("plans")
               for t in [_plans_outside_text(source, rec["plans"], rec["n_test"])] if t]
    if not models and not outside:
        return None
    text = ""
    if models:
        text = (f"Each simulation model against the robot, at the robot's {n_test} test endpoints (each thrown by the "
                f"model as the robot threw it): {'; '.join(models)}. A model whose ratios are near 1 throws as this "
                "robot does, and its map asks the robot for the throws it makes; the paper built its attenuated model "
                "(Eq. 6) for its physical robot, which released the ball faster than the DMP's profile prescribes "
                "(paper Section 4.3).")
    if outside:
        text += (" " if text else "") + f"The plans outside the box: {'; '.join(outside)}."
    return text


def _pairwise_records(statistics: dict[str, Any]) -> list[tuple[list[dict[str, Any]], str, float, str]]:
    """``(pairwise tests, error name, scale, unit)`` of each Table I error whose tests results.json holds."""
    measures = (("rm_r_se", "scaled r error", 100.0, " %"), ("rm_alpha_ae_deg", "alpha error", 1.0, "°"))
    return [(statistics[key]["pairwise"], name, scale, unit) for key, name, scale, unit in measures
            if statistics.get(key, {}).get("pairwise")]


def _pairwise_blocks(statistics: dict[str, Any], n_test: int) -> list[Block]:
    """Table I's pairwise comparisons as findings.study_statistics recorded them (``rm_*.pairwise``).

    The paper reports Table I's differences pairwise; the run computed the paired t tests but
    the report printed only the omnibus repeated-measures ANOVA. Nothing is computed here.
    """
    recs = _pairwise_records(statistics)
    if not recs:  # a results.json from before the pairwise tests were recorded
        return []
    rows, corrections, sides = [], set(), set()
    for pairs, name, scale, unit in recs:
        for pw in pairs:
            corrections.add(_CORRECTIONS.get(pw.get("p-adjust"), str(pw.get("p-adjust"))))
            sides.add(pw.get("alternative", "two-sided"))

            def mean(v: float | None) -> str:
                return "n/a" if v is None else f"{scale * v:.3g}{unit}"

            t = "n/a" if pw.get("T") is None or pw.get("dof") is None else f"t({pw['dof']:g}) = {pw['T']:.2f}"
            g = pw.get("hedges")
            rows.append([name, f"{pw['A']} − {pw['B']}", mean(pw.get("mean(A)")), mean(pw.get("mean(B)")), t,
                         _p_cell(pw.get("p-unc")), _p_cell(pw.get("p-corr")), "n/a" if g is None else f"{g:.2f}"])
    correction = ", ".join(sorted(corrections))
    n_pairs = len(recs[0][0])
    b: list[Block] = [("p", f"Pairwise comparisons of the training sets (the paper reports Table I's differences "
                            f"pairwise): paired {' and '.join(sorted(sides))} t tests, each pair's errors at the same "
                            f"{n_test} robot test targets, p corrected for the {n_pairs} pairs of each error "
                            f"({correction}); Hedges' g is the effect size. From results.json, statistics.rm_r_se and "
                            "rm_alpha_ae_deg, pairwise."),
                      ("table", (["error", "pair (A − B)", "mean A", "mean B", "t (df)", "p uncorrected",
                                  f"p ({correction})", "Hedges' g"], rows))]
    return b


def build_blocks(results: dict[str, Any], cfg: StudyConfig, out: Path) -> list[Block]:
    from .... import __version__

    b: list[Block] = []
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    b.append(("h1", "dmpmanifold: the paper's study, reproduced"))
    b.append(("p", f"Cohen, Bar-Shira & Berman, Robotica 39 (2021) 1299–1315, on dmpmanifold {__version__}'s built-in "
                   f"simulation. Run {now}{' (quick mode: reduced grids, not the full study)' if cfg.quick else ''}; "
                   f"seed {cfg.seed}; {steps_time_text(results, '.0f')}."))

    # -- findings --------------------------------------------------------------------
    f = results["findings"]
    b.append(("h2", "The paper's findings, checked"))
    from .findings import holds_text

    dnn_plateau = max(PAPER["data_plateau_tuples"]["dnn"].values())
    paired_tests = bool(_pairwise_records(results.get("statistics", {})))  # printed in section 4
    labels = {
        "kernel_better_on_small_data": ("Kernel map better than the network on small data sets",
                                        lambda rec: f"task errors averaged over {', '.join(map(str, rec['sizes']))} tuples"),
        # the paper's network levelled off at ~500 tuples: a largest set short of that (--quick's
        # 125) is not the paper's "large", so the cell says so beside the verdict
        "similar_on_large_data": ("Similar errors on large data sets",
                                  lambda rec: f"{rec['size']} tuples, {rec['criterion']}" + (
                                      f"; fewer than the ~{dnn_plateau} at which the paper's network levelled off"
                                      if rec["size"] < dnn_plateau else "")),
        # judged at the run's largest size, which --quick or a short --sizes leaves short of the
        # paper's converged sizes: name that size rather than claim convergence
        "attenuated_harder": ("Attenuated model harder than ballistic",
                              lambda rec: f"task errors at {rec['size']} tuples, per method"),
        "simulation_maps_beat_robot_map_on_radius": ("Maps from simulation beat the small robot set (radius)",
                                                     # the paper's "significantly lower" is a test; this is the means
                                                     lambda rec: f"Table I: mean MSAE r below the robot map's (means "
                                                                 f"compared, no test; robot: {cfg.table1_robot_flight}"
                                                                 + ("; the paired tests of the same sets: section 4"
                                                                    if paired_tests else "") + ")"),
    }
    not_checked = f.get("not_checked", {})
    rows = [[label, _yes(f[key]["paper"]), ("yes" if f[key]["ours"] else "no") + " (" + holds_text(f[key]["holds"]) + ")",
             how(f[key])] if key in f else [label, "yes", "not checked", not_checked[key]]
            for key, (label, how) in labels.items() if key in f or key in not_checked]
    b.append(("table", (["finding", "paper", "ours", "how decided"], rows)))

    # -- the throw ---------------------------------------------------------------------
    b.append(("h2", "The throw"))
    b.append(("p", "The typical throw is ours (the paper's was hand-programmed and is not given): from low and close to "
                   "the base the holder swings far out and up, the ball leaves it at peak speed moving outward, and the arm "
                   "follows through to the endpoint. Every throw is this shape under the TDMP's similarity transform."))
    tt = results.get("typical_throw")
    if tt:
        b.append(("p", f"Typical throw (endpoint R {tt['endpoint_meta']['R_m']:.2f} m, h {tt['endpoint_meta']['h_m']:.2f} m): "
                       f"release {tt['release_time_s']:.2f} s into the motion at {tt['release_speed_mps']:.2f} m/s."))
    b.append(("figure", ("typical_throw.png", "The typical throw: side view and speed profile with the release.")))
    arm = results.get("arm_check")
    if arm:
        # "a grid of 11³ points", never "a 11³ grid": the article of a number is its spoken first sound
        grid = (f"a factorial grid of {arm['q']}³ points over the meta box ({arm['n']} throws, every sample of the "
                "5 s motion checked by inverse kinematics)")
        if arm["all_ok"]:
            verdict = f"Checked in this run on {grid}: the HP6 can follow all {arm['n']} within its joint limits and speeds."
        else:
            verdict = (f"Checked in this run on {grid}: the HP6 can follow {arm['n_ok']} of {arm['n']}; "
                       f"failures: {'; '.join(arm['reasons'])}.")
        fast = arm["fastest"]
        verdict += (" Smallest joint-limit margins: " + ", ".join(f"{k} {v:.0f}°" for k, v in arm["min_limit_margin_deg"].items())
                    + f". Fastest joint: {fast['joint']} at {100 * fast['speed_ratio']:.0f} % of its speed limit "
                    f"(R {fast['R_m']:.2f} m, beta {fast['beta_deg']:+.0f}°, h {fast['h_m']:.2f} m).")
        b.append(("p", verdict))
    ranges = results.get("ranges", {})
    if ranges:
        from ..ranges import PAPER_RANGES

        sentences = []
        for flight, rec in ranges.items():
            lo, c = rec["beyond_endpoint_m"][0], rec["closest_landing"]
            where = f"R {c['R_m']:.2f} m, beta {c['beta_deg']:+.0f}°, h {c['h_m']:.2f} m"
            if lo > 0:
                sentences.append(f"{flight}: every ball lands beyond its endpoint, by at least {100 * lo:.1f} cm (at {where})")
            else:
                sentences.append(f"{flight}: some balls land short of their endpoint, by up to {-100 * lo:.1f} cm (at {where})")
        q = next(iter(ranges.values()))["q"]
        b.append(("p", f"On a grid of {q}³ points over the box, measured in this run: " + "; ".join(sentences) + "."))
        rows = []
        for flight, rec in ranges.items():
            for key, label in (("speed_mps", "release speed [m/s]"), ("r_m", "landing radius r [m]"), ("alpha_deg", "landing angle alpha [deg]")):
                paper = PAPER_RANGES.get(flight, {}).get(key)
                rows.append([flight, label, f"{rec[key][0]:.3g} – {rec[key][1]:.3g}", f"{paper[0]:g} – {paper[1]:g}" if paper else "–"])
        b.append(("table", (["model", "quantity", f"ours ({q}³ grid over the box)", "paper"], rows)))

    # -- complexity ----------------------------------------------------------------------
    b.append(("h2", "1. Data complexity: PCA and LLE (paper Section 5.1, Figs. 4–6)"))
    comp = results["complexity"]
    rows = []
    for flight, rec in comp.items():
        rows.append([flight, str(rec["pca"]["n_components_95"]), str(rec["pca"]["n_components_99"]),
                     " ".join(f"{100 * c:.1f}" for c in rec["pca"]["cumulative_variance_ratio"]),
                     "; ".join(f"{k} ← {', '.join(v)}" for k, v in rec["grouping"]["equations"].items())])
    rows.append(["paper (both)", str(PAPER["pca"]["n95"]), str(PAPER["pca"]["n99"]), "–", "R ← r, alpha, h; beta ← r, alpha, h"])
    b.append(("table", (["model", "components > 95 %", "components > 99 %", "cumulative variance [%]", "suggested regressions"], rows)))
    for flight, rec in comp.items():
        for key, caption in (("explained_variance", "cumulative explained variance (Fig. 4)"),
                             ("loadings", "weight of each parameter in each component (Fig. 5)"),
                             ("embeddings", "top-3 PCA and LLE components (Fig. 6)")):
            b.append(("figure", (rec["files"][key], f"{flight}: {caption}")))

    # -- kernels ------------------------------------------------------------------------
    b.append(("h2", "2. Number of kernels (paper Section 5.2, Fig. 7)"))
    b.append(("p", f"Kernel map trained on the {cfg.kernels_train_q ** 3}-tuple factorial set, tested on {cfg.test_n} uniform "
                   "throws; task errors by re-throwing the planned throw."))
    rows = []
    for flight, by_k in results["kernels"].items():
        for k in sorted(by_k, key=int):
            s = by_k[k]["summary"]
            rows.append([flight, f"{int(k) ** 3}", _pct(s["R_msae"]), _deg(s["beta_mae_deg"]), _pct(s["r_msae"]), _deg(s["alpha_mae_deg"])])
    b.append(("table", (["model", "kernels", "MSAE R", "MAE beta", "MSAE r", "MAE alpha"], rows)))
    if "kernel_plateau" in f:
        pl = f["kernel_plateau"]

        def ours(rec: dict[str, Any]) -> str:
            if rec.get("reached", True):
                return f"{rec['kernels']} kernels"
            # the rule's pick is the last count: the error still fell there, no plateau was seen
            return f"not reached: still falling by more than 10 % to the most tested, {rec['kernels']} kernels"

        # the rule that picked ours (findings._kernel_plateau), which the table otherwise left unsaid
        b.append(("table", (["model", "plateau: paper", f"plateau: ours ({pl['criterion']})"],
                            [[m, f"{PAPER['kernel_plateau_kernels'].get(m, '–')} kernels", ours(pl["ours"][m])] for m in pl["ours"]])))
    else:  # a study of one kernel count
        b.append(("p", f"Plateau: not checked, {not_checked['kernel_plateau']}."))
    b.append(("figure", ("fig7_kernels.png", "Errors vs the number of kernels.")))

    # -- sizes --------------------------------------------------------------------------
    b.append(("h2", "3. Data-set size (paper Section 5.3, Fig. 8)"))
    # the grid as run: --quick searches 2 of the paper's 48 networks, not its "full grid"
    b.append(("p", f"Kernel map and baselines on factorial sets, the network (grid of {network_grid_text(cfg)}, "
                   f"at most {count_text(cfg.dnn_max_epochs, 'epoch')}, searched per size) on uniform sets "
                   f"of the same size; {cfg.test_n}-throw uniform test set per model. A plan outside the meta box is "
                   "clipped to the box before it is re-thrown (the arm is checked on the box only): the last column "
                   "counts them."))
    sizes = results["sizes"]
    largest = max(int(q) for q in next(iter(sizes.values()))["kernel"])
    rows = []
    for flight, by_m in sizes.items():
        for method, by_q in by_m.items():
            rec = by_q[str(largest)]
            s = rec["summary"]
            rows.append([flight, method, _pct(s["r_msae"]), _deg(s["alpha_mae_deg"]), _pct(s["R_msae"]), _deg(s["beta_mae_deg"]),
                         f"{s['n_outside_box']}/{len(rec['r_se'])}"])
        conv = PAPER["converged"].get(flight)
        if conv:
            rows.append([flight, "paper (converged)", _pct(conv["r_msae"]), _deg(conv["alpha_mae_deg"]), "–", "–", "–"])
    # a plan outside the box is clipped to it before the re-throw (evaluation.pointwise_errors),
    # so its r and alpha errors are those of another throw: how many, beside the errors
    b.append(("table", (["model", "method", f"MSAE r ({largest ** 3} tuples)", "MAE alpha", "MSAE R", "MAE beta",
                         "plans outside the box (clipped)"], rows)))
    b.append(("figure", ("fig8_sizes.png", "Errors vs data-set size; kernel map and network bold, baselines dashed.")))
    dnn_rows = [[fl, str(int(q) ** 3), json.dumps(rec.get("best_params", {}))] for fl, by_m in sizes.items() for q, rec in sorted(by_m["dnn"].items(), key=lambda kv: int(kv[0]))]
    b.append(("table", (["model", "tuples", "network chosen by the grid search"], dnn_rows)))

    # -- table I ------------------------------------------------------------------------
    b.append(("h2", "4. Training-data source (paper Section 5.4, Table I)"))
    if cfg.table1_robot_flight == "mujoco":
        robot_text = ("There is no physical robot here. The 'robot' is the HP6 in the MuJoCo physics engine: "
                      "position-controlled joints tracking the planned motion, the ball released from the holder "
                      "at peak speed, MuJoCo's air drag and a sticky floor contact.")
    elif cfg.table1_robot_flight == "cell":
        robot_text = ("There is no physical robot here. The 'robot' is the robot cell of docs/robot_cell.md: the "
                      "plan streamed to a controller model (link sampling, interpolation, limits, servo delay), "
                      "the ball released by contact from a tilted cup, seeded variation of ball and holder, and "
                      "the landing read by the camera pipeline from rendered frames.")
    else:
        robot_text = (f"There is no physical robot here. The stand-in 'robot' is the {cfg.table1_robot_flight} "
                      "model.")
    if cfg.table1_robot_train_csv or cfg.table1_robot_test_csv:
        robot_text += (f" Measured data replace the robot's simulated sets: training {cfg.table1_robot_train_csv or '(simulated)'}, "
                       f"test {cfg.table1_robot_test_csv or '(simulated)'}; plans are still re-thrown on "
                       f"{cfg.table1_robot_flight} to score them.")
    # the sizes as trained (table1.sim_q sets the simulations'), not the default's 125
    t1_n = {s: rec["n_train"] for s, rec in results["table1"].items()}
    t1_test_n = results["table1"]["robot"]["n_test"]
    b.append(("p", robot_text + f" The robot's set ({t1_n['robot']} tuples) trains one map, the ballistic and "
                   f"attenuated simulations ({t1_n['ballistic']} and {t1_n['attenuated']} factorial tuples) train "
                   f"the others; all are tested by throwing on the robot at its {t1_test_n} test targets."))
    rows = []
    for source, rec in results["table1"].items():
        s, p = rec["summary"], PAPER["table1"][source]
        # ours: mean and SD both in % (r_msae_sd is a fraction like r_msae); the paper's SD is
        # quoted as printed there (its "32 (0.07)" reads as a % mean with a fractional SD), and
        # at its decimals: significant digits made its "4.00 (2.72)" read "4 (2.7)"
        rows.append([f"{source} ({rec['n_train']})", f"{100 * s['r_msae']:.3g} ({100 * s['r_msae_sd']:.2g})", f"{s['alpha_mae_deg']:.3g} ({s['alpha_mae_deg_sd']:.2g})",
                     f"{100 * p['r_msae']:.0f} ({p['r_sd']:.2f})", f"{p['alpha_mae_deg']:.2f} ({p['alpha_sd']:.2f})",
                     f"{s['n_outside_box']}/{rec['n_test']}"])
    b.append(("table", (["training set (size)", "ours MSAE r % (SD, %)", "ours MAE alpha deg (SD, deg)",
                         "paper MSAE r % (SD as printed)", "paper MAE alpha deg (SD)", "ours: plans outside the box (clipped)"], rows)))
    b.append(("p", "The last column counts the plans outside the meta box: each is clipped to the box before it is "
                   "thrown, so its errors are those of the clipped throw."))
    vs_text = _model_vs_robot_text(results["table1"], t1_test_n)
    if vs_text:
        b.append(("p", vs_text))
    # the whiskers are figures.plot_table1's yerr, the SD the table gives in brackets
    b.append(("figure", ("table1.png", f"Table I as bars: each training set's mean error over the {t1_test_n} robot "
                                       "test targets, whiskers one SD.")))
    b.extend(_pairwise_blocks(results.get("statistics", {}), t1_test_n))

    # -- the library of typical throws ------------------------------------------------------
    lib = results.get("library")
    if lib:
        cov = lib["coverage"]
        reg = lib["paper_region"]
        b.append(("h2", "The library of typical throws (paper Section 3)"))
        b.append(("p", f"One typical throw lands within a part of the paper's ballistic region; the library's "
                       f"{len(lib['members'])} members (the throw turned to several aims, a lob and a far throw; "
                       f"docs/throw_library.md) are each fitted on a factorial set of {lib['q_train']}³ tuples over its own box. "
                       f"Their learned supports together hold {_pct(cov['fraction'])} of the paper's region "
                       f"r {reg['r_m'][0]:g}–{reg['r_m'][1]:g} m × alpha {reg['alpha_deg'][0]:+g}..{reg['alpha_deg'][1]:+g}° "
                       f"({cov['grid'][0]}×{cov['grid'][1]} grid, ballistic flight)."))
        paper = PAPER_RANGES_BALLISTIC
        b.append(("table", (["", "r [m]", "alpha [deg]", "covered"],
                            [["paper's ranges (ballistic)", f"{paper['r_m'][0]:g} .. {paper['r_m'][1]:g}",
                              f"{paper['alpha_deg'][0]:+g} .. {paper['alpha_deg'][1]:+g}", ""],
                             # the coverage is measured on the region only (members.library_coverage):
                             # the library's own extent is not, so its row must not read as one
                             ["library (union of supports) within the region", f"{reg['r_m'][0]:g} .. {reg['r_m'][1]:g}",
                              f"{reg['alpha_deg'][0]:+g} .. {reg['alpha_deg'][1]:+g}", _pct(cov["fraction"])]])))
        b.append(("p", f"Map errors per member: each member's own uniform test set, planned by its map "
                       f"({count_text(lib['refine'], 'Gauss-Newton step')} through its forward model) and re-thrown; "
                       "r errors scaled by the target's r (|Δr|/r, as MSAE, Eq. 8), alpha errors absolute."))
        rows = []
        for name, m in lib["members"].items():
            if m["n_scored"]:
                rows.append([name, f"{m['aim_deg']:+g}", f"{m['n_scored']}/{m['n_test']}", _pct(m["r_mae_frac"]),
                             _pct(m["r_max_frac"]), _deg(m["alpha_mae_deg"]), _deg(m["alpha_max_deg"]),
                             _pct(cov["per_member"][name])])
            else:
                rows.append([name, f"{m['aim_deg']:+g}", f"0/{m['n_test']}", "-", "-", "-", "-", _pct(cov["per_member"][name])])
        # r_mae_frac is the mean of |r - r_target| / r_target (steps.unit_library): a scaled
        # error, the paper's MSAE, which "MAE r" beside a % read as an absolute error
        b.append(("table", (["member", "aim [deg]", "scored", "MSAE r", "max scaled r error", "MAE alpha", "max alpha error",
                             "share of the region"], rows)))

    # -- statistics -----------------------------------------------------------------------
    b.append(("h2", "5. Statistics (paper Section 4.6)"))
    st = results["statistics"]
    # findings.study_statistics formats these without the sphericity correction; say so, since
    # the task studies' report gives its kernel-count test corrected. format_anova adds the
    # corrected p where Mauchly's test (rm_anova's and mixed_anova's tables) rejects sphericity
    b.append(("p", "The mixed ANOVAs take the per-point scaled r error and alpha error of the kernel map and the "
                   "network (baselines not included); the repeated-measures ones, those of Table I's kernel maps at "
                   "the robot's test targets. F tests and p values are uncorrected for sphericity. Both come with "
                   "Mauchly's test of sphericity (in the mixed ANOVAs, of the size, on the covariance pooled within "
                   "the method × model cells): where it rejects sphericity the line says so and gives the "
                   "Greenhouse–Geisser epsilon and corrected p after the uncorrected test. In the mixed ANOVAs the "
                   "size's epsilon corrects the size row and each interaction with size alike."))
    for key, title in (("mixed_r_se", "Mixed ANOVA of the scaled r error: method × model between, size within"),
                       ("mixed_alpha_ae_deg", "Mixed ANOVA of the alpha error"),
                       ("rm_r_se", "Repeated-measures ANOVA of the scaled r error over the data source (Table I)"),
                       ("rm_alpha_ae_deg", "Repeated-measures ANOVA of the alpha error over the data source")):
        rec = st.get(key, {})
        if "text" in rec:
            b.append(("h3", title))
            b.append(("list", rec["text"]))
    b.append(("h2", "Files"))
    sets = results.get("data_sets", [])
    b.append(("p", f"results.json holds every number above; data/ holds the {len(sets)} data sets this run used "
                   "(CSV, units in the column names): " + ", ".join(sets) + "."))
    return b


def write_report(results: dict[str, Any], cfg: StudyConfig, out: Path, *, typical_throw: dict[str, Any] | None = None) -> dict[str, Path]:
    """Render what the run computed: figures, ``results.json``, ``report.md`` and ``index.html``.

    Nothing is simulated or measured here: ``results`` (and ``typical_throw``, the data of
    the typical-throw figure, :func:`~dmpmanifold.tasks.throw.study.steps.typical_throw_data`) hold it
    all, and the data sets are already in ``out/data`` (written by the run).
    """
    from . import figures

    out.mkdir(parents=True, exist_ok=True)
    if typical_throw is not None:
        figures.plot_typical_throw(typical_throw, out / "typical_throw.png")
    figures.plot_kernels(results["kernels"], out / "fig7_kernels.png")
    figures.plot_sizes(results["sizes"], out / "fig8_sizes.png")
    figures.plot_table1(results["table1"], out / "table1.png")
    drawn = ["fig7_kernels.png", "fig8_sizes.png", "table1.png"] + (["typical_throw.png"] if typical_throw is not None else [])

    blocks = build_blocks(results, cfg, out)
    if typical_throw is None:  # no data for the figure: do not link one
        blocks = [blk for blk in blocks if not (blk[0] == "figure" and blk[1][0] == "typical_throw.png")]
    paths = {
        "results": atomic_write_text(out / "results.json", json.dumps(to_jsonable(results, nonfinite_to_none=True), indent=1, allow_nan=False)),
        "markdown": atomic_write_text(out / "report.md", render_markdown(blocks)),
        "html": atomic_write_text(out / "index.html", render_html(blocks, out)),
    }
    # a reused report folder: an earlier run's other flights (or another task) left theirs
    remove_stale_outputs(out, drawn, results["complexity"])
    return paths
