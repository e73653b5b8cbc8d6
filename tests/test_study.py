"""The main job: `reproduce --quick` writes a complete, self-consistent report."""

import json
import math
import re
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from dmpmanifold import simulate_throws
from dmpmanifold.cli import main
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.data.tables import read_table
from dmpmanifold.tasks.throw.map import TaskMetaMap, estimator_for
from dmpmanifold.tasks.throw.study.steps import derived_seed
from dmpmanifold.tasks.throw.throw import default_task
from dmpmanifold.errors import ValidationError
from dmpmanifold.tasks.throw.study.config import StudyConfig


@pytest.fixture(scope="module")
def report(quick_report, tmp_path_factory):
    # the README's command as a user runs it (relative --out, fresh working folder), copied so
    # that tests changing the report cannot disturb the others reading it
    out = tmp_path_factory.mktemp("study") / "report"
    shutil.copytree(quick_report, out)
    return out


def _numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield obj


def test_report_files_exist(report):
    for name in ("index.html", "report.md", "results.json", "fig7_kernels.png", "fig8_sizes.png", "table1.png", "typical_throw.png"):
        assert (report / name).is_file() and (report / name).stat().st_size > 1000, name
    for flight in ("ballistic", "attenuated"):
        assert (report / "data" / f"test_{flight}.csv").is_file()
        assert (report / "complexity" / flight / "fig6_embeddings.png").is_file()


def test_html_is_self_contained(report):
    html = (report / "index.html").read_text()
    srcs = re.findall(r"src='([^']*)'", html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "http://" not in html and "https://" not in html
    for heading in ("Data complexity", "Number of kernels", "Data-set size", "Table I", "Statistics"):
        assert heading in html


def test_markdown_links_resolve(report):
    md = (report / "report.md").read_text()
    for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
        assert (report / link).is_file(), link


def test_results_are_finite_and_consistent(report):
    res = json.loads((report / "results.json").read_text())
    assert all(math.isfinite(x) for x in _numbers(res))
    for flight in ("ballistic", "attenuated"):
        for by_q in res["sizes"][flight].values():
            for rec in by_q.values():
                # the summary is the mean and SD of the per-point errors the record holds
                assert len(rec["r_se"]) == res["config"]["test_n"]
                np.testing.assert_allclose(rec["summary"]["r_msae"], np.mean(rec["r_se"]), rtol=1e-12)
                np.testing.assert_allclose(rec["summary"]["alpha_mae_deg"], np.mean(rec["alpha_ae_deg"]), rtol=1e-12)
    for source in ("robot", "ballistic", "attenuated"):
        assert len(res["table1"][source]["r_se"]) == 12
        assert "data_sets" not in res["table1"][source]  # written to data/, not into results.json


def test_pca_counts_and_variances_match_an_independent_svd(report):
    res = json.loads((report / "results.json").read_text())
    for flight, n95, n99 in (("ballistic", 3, 3), ("attenuated", 3, 4)):
        df, _ = read_table(report / "data" / f"complexity_{flight}.csv")
        x = df[["R_m", "beta_deg", "h_m", "r_m", "alpha_deg"]].to_numpy(float)
        z = (x - x.mean(0)) / x.std(0, ddof=1)
        sv = np.linalg.svd(z, compute_uv=False)
        cum = np.cumsum(sv**2) / np.sum(sv**2)
        pca = res["complexity"][flight]["pca"]
        np.testing.assert_allclose(pca["cumulative_variance_ratio"], cum, atol=1e-9)
        assert (pca["n_components_95"], pca["n_components_99"]) == (n95, n99)
        assert (int(np.searchsorted(cum, 0.95) + 1), int(np.searchsorted(cum, 0.99) + 1)) == (n95, n99)


def test_kernel_unit_matches_an_independent_refit_and_rethrow(report):
    """Fit the 27-kernel map on the written training set, plan every written test target,
    re-throw the plans with simulate_throws and score them here: the run's numbers."""
    res = json.loads((report / "results.json").read_text())
    cfg = StudyConfig.from_toml().with_quick()
    train, _ = read_table(report / "data" / f"train_ballistic_factorial_q{cfg.kernels_train_q}.csv")
    test, _ = read_table(report / "data" / "test_ballistic.csv")
    seed = derived_seed(cfg.seed, "model", "kernel", "ballistic") % 2**31
    model = TaskMetaMap(estimator_for("kernel", n_kernels=3, random_state=seed)).fit(train)
    alpha = np.deg2rad(test["alpha_deg"].to_numpy())
    R, beta, h, _ = model.predict_meta(test["r_m"].to_numpy(), alpha, test["h_m"].to_numpy())
    box = default_task().config.box
    thrown = simulate_throws(np.clip(R, *box["R_m"]), np.clip(beta, *np.deg2rad(box["beta_deg"])), np.clip(h, *box["h_m"]))
    r_msae = np.mean(np.abs(thrown.r - test["r_m"].to_numpy()) / test["r_m"].to_numpy())
    alpha_mae = np.mean(np.abs(np.rad2deg(thrown.alpha - alpha)))
    s = res["kernels"]["ballistic"]["3"]["summary"]
    np.testing.assert_allclose([s["r_msae"], s["alpha_mae_deg"]], [r_msae, alpha_mae], rtol=1e-9)
    # and the value itself: the 27-kernel map lands the quick test targets within 0.3 % / 0.15 deg
    # (0.1-0.2 % / ~0.1 deg measured, depending on the sigma selection); a broken map or throw
    # lands them percent away
    assert 0 < s["r_msae"] < 0.003 and 0 < s["alpha_mae_deg"] < 0.15


def test_findings_follow_from_the_numbers(report):
    res = json.loads((report / "results.json").read_text())
    sizes, f = res["sizes"], res["findings"]
    qs = sorted(sizes["ballistic"]["kernel"], key=int)
    small, large = qs[: max(1, min(3, len(qs) - 1))], qs[-1]
    for flight in ("ballistic", "attenuated"):
        for i, key in enumerate(("r_msae", "alpha_mae_deg")):
            k = np.mean([sizes[flight]["kernel"][q]["summary"][key] for q in small])
            d = np.mean([sizes[flight]["dnn"][q]["summary"][key] for q in small])
            assert f["kernel_better_on_small_data"]["holds"][flight][("r", "alpha")[i]] == bool(k < d)
            k, d = sizes[flight]["kernel"][large]["summary"][key], sizes[flight]["dnn"][large]["summary"][key]
            assert f["similar_on_large_data"]["holds"][flight][("r", "alpha")[i]] == bool(max(k, d) < 2 * min(k, d))
    holds = f["kernel_better_on_small_data"]["holds"]
    assert f["kernel_better_on_small_data"]["ours"] == all(v for case in holds.values() for v in case.values())
    t1 = res["table1"]
    for source in ("ballistic", "attenuated"):
        beats = t1[source]["summary"]["r_msae"] < t1["robot"]["summary"]["r_msae"]
        assert f["simulation_maps_beat_robot_map_on_radius"]["holds"][source]["r"] == beats


def test_between_effects_equal_a_two_way_anova_on_point_means(report):
    """The split-plot's between-subjects F equals an ordinary two-way ANOVA of the per-point
    means over sizes (statsmodels), so the report's F values are the design's."""
    import statsmodels.api as sm
    from statsmodels.formula.api import ols

    res = json.loads((report / "results.json").read_text())
    rows = []
    for flight in ("ballistic", "attenuated"):
        for method in ("kernel", "dnn"):
            per_size = np.array([rec["r_se"] for rec in res["sizes"][flight][method].values()])  # (sizes, points)
            rows += [{"model": flight, "method": method, "m": v} for v in per_size.mean(axis=0)]
    aov = sm.stats.anova_lm(ols("m ~ C(method) * C(model)", data=pd.DataFrame(rows)).fit(), typ=2)
    table = {rec["Source"]: rec for rec in res["statistics"]["mixed_r_se"]["table"]}
    np.testing.assert_allclose(table["model"]["F"], aov.loc["C(model)", "F"], rtol=1e-8)
    np.testing.assert_allclose(table["method"]["F"], aov.loc["C(method)", "F"], rtol=1e-8)
    assert table["model"]["DF_error"] == aov.loc["Residual", "df"]


def test_report_states_what_the_run_measured(report):
    res = json.loads((report / "results.json").read_text())
    md = (report / "report.md").read_text()
    # every ANOVA line names its effect
    for key in ("mixed_r_se", "mixed_alpha_ae_deg", "rm_r_se", "rm_alpha_ae_deg"):
        lines = res["statistics"][key]["text"]
        sources = [rec["Source"] for rec in res["statistics"][key]["table"]]
        assert [ln.split(":")[0] for ln in lines] == sources
        assert all(f"- {ln}" in md for ln in lines)
    # the arm check and the landing margin are this run's, on the grids named
    arm = res["arm_check"]
    assert arm["n"] == arm["q"] ** 3 == 27 and arm["all_ok"] and arm["n_ok"] == 27
    assert f"the HP6 can follow all {arm['n']}" in md
    assert f"U at {100 * arm['fastest']['speed_ratio']:.0f} %" in md
    rb = res["ranges"]["ballistic"]
    assert rb["n"] == 11**3
    # the smallest margin beyond the endpoint: 3.43 cm at R 0.7 m, beta 0, h 0.4 m (checked here)
    c = rb["closest_landing"]
    assert (c["R_m"], c["beta_deg"], c["h_m"]) == pytest.approx((0.7, 0.0, 0.4))
    one = simulate_throws([0.7], [0.0], [0.4])
    assert rb["beyond_endpoint_m"][0] == pytest.approx(float(one.r[0]) - 0.7, abs=1e-12)
    assert 0.033 < rb["beyond_endpoint_m"][0] < 0.036
    assert f"by at least {100 * rb['beyond_endpoint_m'][0]:.1f} cm" in md
    # Table I: SD in the same unit as the mean (%)
    s = res["table1"]["robot"]["summary"]
    assert f"{100 * s['r_msae']:.3g} ({100 * s['r_msae_sd']:.2g})" in md


def test_data_folder_holds_every_set_the_run_used(report):
    res = json.loads((report / "results.json").read_text())
    names = sorted(p.name for p in (report / "data").iterdir())
    assert names == sorted(res["data_sets"])
    cfg = StudyConfig.from_toml().with_quick()
    test, _ = read_table(report / "data" / "test_ballistic.csv")
    again, _ = simulate_dataset("uniform", "ballistic", n=cfg.test_n, seed=derived_seed(cfg.seed, "test", "ballistic"))
    np.testing.assert_array_equal(test[["R_m", "beta_deg", "h_m", "r_m", "alpha_deg"]].to_numpy(),
                                  again[["R_m", "beta_deg", "h_m", "r_m", "alpha_deg"]].to_numpy())
    robot, meta = read_table(report / "data" / "table1_train_robot.csv")
    assert len(robot) == 45 and meta["flight"] == res["config"]["table1_robot_flight"] == "mujoco"
    # the paper's robot design: 3 R x 5 beta x 3 h
    assert sorted(set(np.round(robot["R_m"], 9))) == [0.5, 0.6, 0.7]
    assert sorted(set(np.round(robot["beta_deg"], 9))) == [-10, -5, 0, 5, 10]
    assert sorted(set(np.round(robot["h_m"], 9))) == [0.4, 0.9, 1.4]
    robot_test, _ = read_table(report / "data" / "table1_test_robot.csv")
    assert len(robot_test) == res["table1"]["robot"]["n_test"] == 12
    for source in ("ballistic", "attenuated"):
        t, _ = read_table(report / "data" / f"table1_train_{source}.csv")
        assert len(t) == res["table1"][source]["n_train"] == 125


def test_arm_check_fails_when_a_joint_is_too_slow():
    """The arm check is not a constant 'ok': U needs 91 % of its speed at the far corner, so
    an HP6 with U 20 % slower cannot follow the box's fastest throws."""
    from dataclasses import replace

    from dmpmanifold.robots.hp6 import DEFAULT_HP6
    from dmpmanifold.tasks.throw.ranges import arm_box_check

    speeds = list(DEFAULT_HP6.speed_limits_deg_s)
    speeds[2] *= 0.8
    slow = arm_box_check(q=2, arm=replace(DEFAULT_HP6, speed_limits_deg_s=tuple(speeds)))
    assert not slow["all_ok"] and 0 < slow["n_ok"] < 8
    assert slow["fastest"]["joint"] == "U" and slow["fastest"]["speed_ratio"] > 1.0
    assert slow["fastest"]["R_m"] == pytest.approx(0.7) and slow["fastest"]["h_m"] == pytest.approx(1.4)


def test_rerun_resumes_from_the_cache_and_gives_the_same_numbers(report):
    first = json.loads((report / "results.json").read_text())
    assert main(["reproduce", "--quick", "--out", str(report), "--no-progress"]) == 0
    again = json.loads((report / "results.json").read_text())
    assert again["cache"]["misses"] == 0 and again["cache"]["hits"] > 0
    assert again["sizes"] == first["sizes"] and again["table1"] == first["table1"]


def test_config_file_errors_name_the_setting(tmp_path):
    bad = tmp_path / "study.toml"
    bad.write_text('seed = 1\n[kernels]\nk = [2, 3]\nwidth = 3\n')
    with pytest.raises(ValidationError, match=r"kernels\.width"):
        StudyConfig.from_toml(bad)
    bad.write_text("seed = [")
    with pytest.raises(ValidationError, match="not valid TOML"):
        StudyConfig.from_toml(bad)
    assert StudyConfig.from_toml().sizes_q == tuple(range(2, 11))


@pytest.mark.skipif(shutil.which("chromium") is None, reason="headless Chromium not installed")
def test_html_renders_in_headless_chromium(report, tmp_path):
    shot = tmp_path / "shot.png"
    subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1200,3000", f"--screenshot={shot}",
         (report / "index.html").as_uri()],
        check=True, capture_output=True, timeout=120,
    )
    assert shot.stat().st_size > 50_000  # a page with figures, not a blank one


def test_measured_robot_data_replace_the_simulated_sets(report, tmp_path):
    measured = tmp_path / "measured_test.csv"
    assert main(["dataset", "--flight", "attenuated_drag", "--design", "robot_test", "--seed", "3", "--out", str(measured)]) == 0
    out = report.parent / "with_measured"
    shutil.copytree(report, out)  # reuse the cached steps; only Table I is recomputed
    assert main(["reproduce", "--quick", "--out", str(out), "--no-progress", "--robot-test", str(measured)]) == 0
    res = json.loads((out / "results.json").read_text())
    for source in ("robot", "ballistic", "attenuated"):
        assert res["table1"][source]["measured_data"] and res["table1"][source]["n_test"] == 12
    assert res["cache"]["misses"] == 3  # the three Table I units, nothing else
    assert "Measured data replace" in (out / "report.md").read_text()
    bad = tmp_path / "bad.csv"
    bad.write_text("r_m,alpha_deg\n1.0,5\n")
    assert main(["reproduce", "--quick", "--out", str(out), "--no-progress", "--robot-test", str(bad)]) == 2


def test_study_summary_prints_the_runs_numbers(report):
    """tools/study_summary.py (which makes the README's study tables) prints this run's numbers."""
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "tools" / "study_summary.py"
    out = subprocess.run([sys.executable, str(script), str(report / "results.json")],
                         capture_output=True, text=True, check=True, timeout=60).stdout
    res = json.loads((report / "results.json").read_text())
    s = res["table1"]["robot"]["summary"]
    assert f"| robot (45) | {100 * s['r_msae']:.3g} ({100 * s['r_msae_sd']:.2g}) |" in out
    pca = res["complexity"]["attenuated"]["pca"]
    assert f"attenuated {pca['n_components_95']} / {pca['n_components_99']}" in out
    assert res["statistics"]["mixed_r_se"]["text"][0] in out


def test_a_study_worker_holds_pytorch_from_its_first_unit():
    # loky measures a worker's memory after its first unit and replaces a worker that grows 300 MB
    # beyond it ("A worker stopped ... memory leak", once in every full study when PyTorch came
    # with a later network unit): every unit of either study (dmpmanifold.study.units) therefore
    # loads it, and the first unit's memory has it
    from joblib.externals.loky import get_reusable_executor

    from dmpmanifold.study.units import _indexed

    def probe(*_):
        return "torch" in sys.modules

    executor = get_reusable_executor(max_workers=1, reuse=False)  # a fresh worker process
    try:
        seen = executor.submit(_indexed, 0, probe).result(timeout=120)
    finally:
        executor.shutdown(wait=True)
    assert seen == (0, True)


def test_a_finished_unit_is_cached_while_an_earlier_one_still_runs(tmp_path):
    # an interrupted run resumes from the cache: a unit finished behind a long one must already be
    # in it (results used to be taken, and cached, in submission order)
    from dmpmanifold.study.cache import StepCache
    from dmpmanifold.tasks.throw.study.run import _run_units

    cache = StepCache(tmp_path / "cache")
    folder = str(cache.folder)

    def unit(cfg_dict, which):
        import glob
        import time

        if which == "fast":
            return {"which": which}
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:  # the long unit: runs until the short one is cached
            if glob.glob(f"{folder}/probe-*-fast.json"):
                return {"which": which, "saw_fast_cached": True}
            time.sleep(0.05)
        return {"which": which, "saw_fast_cached": False}

    out = _run_units(cache, "probe", ("seed",), StudyConfig(), unit, [("slow",), ("fast",)], 2, "probe", False)
    assert out[("fast",)] == {"which": "fast"}
    assert out[("slow",)] == {"which": "slow", "saw_fast_cached": True}
    again = _run_units(cache, "probe", ("seed",), StudyConfig(), unit, [("slow",), ("fast",)], 2, "probe", False)
    assert again == out  # both from the cache now


def test_a_study_of_one_size_leaves_the_size_findings_unchecked(report, tmp_path):
    """With one data-set size (`--sizes 3`, or sizes.q = [3]) the small sets and the largest are
    that one size: the two findings comparing them judged the same numbers as both "small"
    and "large" data, and the report printed both verdicts as measured findings. They are now
    "not checked", in the results and the report (the command prints it too)."""
    from dmpmanifold.tasks.throw.study.findings import study_findings
    from dmpmanifold.tasks.throw.study.report import build_blocks

    res = json.loads((report / "results.json").read_text())
    cfg = StudyConfig.from_toml().with_quick()
    assert study_findings(res, cfg) == res["findings"]  # several sizes: the run's findings, unchanged
    one = json.loads(json.dumps(res))
    q = sorted(one["sizes"]["ballistic"]["kernel"], key=int)[1]
    for by_method in one["sizes"].values():
        for method, by_q in by_method.items():
            by_method[method] = {q: by_q[q]}
    f = study_findings(one, cfg)
    why = "needs at least two data-set sizes (sizes.q)"
    assert f["not_checked"] == {"kernel_better_on_small_data": why, "similar_on_large_data": why}
    assert "kernel_better_on_small_data" not in f and "similar_on_large_data" not in f
    assert f["simulation_maps_beat_robot_map_on_radius"] == res["findings"]["simulation_maps_beat_robot_map_on_radius"]
    assert f["attenuated_harder"]["size"] == int(q) ** 3
    one["findings"] = f
    table = next(body for kind, body in build_blocks(one, cfg, tmp_path) if kind == "table" and body[0][0] == "finding")
    rows = {row[0]: row[2:] for row in table[1]}
    assert rows["Kernel map better than the network on small data sets"] == ["not checked", why]
    assert rows["Similar errors on large data sets"] == ["not checked", why]


def test_a_study_of_one_kernel_count_claims_no_plateau(report, tmp_path):
    """With one kernel count (`--kernels 3`) the plateau ("fewest kernels within 10 % of the best
    MSAE_r") compared that count with itself, and the report printed it beside the paper's."""
    from dmpmanifold.tasks.throw.study.findings import study_findings
    from dmpmanifold.tasks.throw.study.report import build_blocks

    res = json.loads((report / "results.json").read_text())
    cfg = StudyConfig.from_toml().with_quick()
    one = json.loads(json.dumps(res))
    for flight, by_k in one["kernels"].items():
        k = sorted(by_k, key=int)[0]
        one["kernels"][flight] = {k: by_k[k]}
    f = study_findings(one, cfg)
    assert "kernel_plateau" not in f
    assert f["not_checked"] == {"kernel_plateau": "needs at least two kernel counts (kernels.k)"}
    one["findings"] = f
    blocks = build_blocks(one, cfg, tmp_path)
    assert ("p", "Plateau: not checked, needs at least two kernel counts (kernels.k).") in blocks
    assert not any(kind == "table" and body[0][:2] == ["model", "plateau: paper"] for kind, body in blocks)

