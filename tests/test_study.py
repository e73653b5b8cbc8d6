"""The main job: `reproduce --quick` writes a complete, self-consistent report."""

import json
import math
import re
import shutil
import subprocess

import pytest

from dmpmanifold.cli import main
from dmpmanifold.errors import ValidationError
from dmpmanifold.study.config import StudyConfig


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "report"
    assert main(["reproduce", "--quick", "--out", str(out), "--no-progress"]) == 0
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


def test_results_are_finite_and_sane(report):
    res = json.loads((report / "results.json").read_text())
    assert all(math.isfinite(x) for x in _numbers(res))
    for flight in ("ballistic", "attenuated"):
        comp = res["complexity"][flight]["pca"]
        assert 1 <= comp["n_components_95"] <= comp["n_components_99"] <= 5
        for by_q in res["sizes"][flight].values():
            for rec in by_q.values():
                s = rec["summary"]
                assert 0 <= s["r_msae"] < 5 and 0 <= s["alpha_mae_deg"] < 180
                assert len(rec["r_se"]) == res["config"]["test_n"]
    # the kernel map on the largest quick set is accurate on the ballistic model
    largest = max(res["sizes"]["ballistic"]["kernel"], key=int)
    assert res["sizes"]["ballistic"]["kernel"][largest]["summary"]["r_msae"] < 0.02
    for source in ("robot", "ballistic", "attenuated"):
        assert len(res["table1"][source]["r_se"]) == 12
    st = res["statistics"]
    assert any("F(" in line for line in st["mixed_r_se"]["text"])
    assert any("F(" in line for line in st["rm_alpha_ae_deg"]["text"])
    for finding in ("kernel_better_on_small_data", "similar_on_large_data", "attenuated_harder"):
        assert isinstance(res["findings"][finding]["ours"], bool)


def test_rerun_resumes_from_the_cache_and_gives_the_same_numbers(report):
    first = json.loads((report / "results.json").read_text())
    assert main(["reproduce", "--quick", "--out", str(report), "--no-progress"]) == 0
    again = json.loads((report / "results.json").read_text())
    assert again["cache"]["misses"] == 0 and again["cache"]["hits"] > 0
    assert again["sizes"] == first["sizes"] and again["table1"] == first["table1"]


def test_config_file_errors_name_the_setting(tmp_path):
    bad = tmp_path / "study.toml"
    bad.write_text('seed = 1\n[kernels]\nk = [2, 3]\nwidth = 3\n')
    with pytest.raises(ValidationError, match="kernels_width"):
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
