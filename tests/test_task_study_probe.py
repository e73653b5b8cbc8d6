"""The generic task study as a new user meets it: odd but valid settings, reruns in one folder."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from dmpmanifold.errors import ValidationError
from dmpmanifold.study.task_report import build_task_blocks
from dmpmanifold.study.task_study import TaskStudyConfig, executor_simulator, run_task_study
from toy_tasks import WarpedReach

# the smallest study that runs every step: seconds, not minutes
TINY = TaskStudyConfig(test_n=12, complexity_n=30, complexity_lle_neighbors=6, kernels_k=(2, 3), kernels_train_q=3,
                       sizes_q=(3, 4), sizes_n_kernels=2, dnn_hidden_layers=(1,), dnn_neurons=(4,),
                       dnn_learning_rates=(0.01,), dnn_max_epochs=5, dnn_patience=2)


def _run(cfg: TaskStudyConfig, out: Path) -> dict:
    task = WarpedReach()
    return run_task_study(task, executor_simulator(task), cfg, out, progress=False)


def _paragraphs(res: dict, cfg: TaskStudyConfig) -> list[str]:
    return [body for kind, body in build_task_blocks(res, cfg) if kind == "p"]


def test_complexity_figures_are_those_of_the_reported_numbers(tmp_path, monkeypatch):
    """A run of other complexity settings redraws out/complexity/<task>; going back to the first
    settings must not reuse their cached numbers beside the other run's figures."""
    import dmpmanifold.study.task_report as task_report

    monkeypatch.setattr(task_report, "write_task_report", lambda *a, **k: {})  # Figs. 7-8: not what is tested
    out = tmp_path / "r"
    other = replace(TINY, complexity_n=45)
    _run(TINY, out)
    _run(other, out)
    res = _run(TINY, out)
    summary = json.loads((out / res["complexity"]["files"]["summary"]).read_text())
    assert res["complexity"]["n_samples"] == summary["n_samples"] == 30
    assert summary["pca"] == res["complexity"]["pca"]
    # the stale record was not reused: it is counted once, as computed
    n_units = 1 + len(TINY.kernels_k) + 2 * len(TINY.sizes_q)
    assert res["cache"] == {"hits": n_units - 1, "misses": 1}
    again = _run(TINY, out)  # and now it is the folder's own: reused
    assert again["cache"] == {"hits": n_units, "misses": 0}


def test_one_kernel_count_claims_no_plateau(tmp_path, monkeypatch):
    """With one kernel count the plateau would be that count, found by comparing it with itself."""
    import dmpmanifold.study.task_report as task_report

    monkeypatch.setattr(task_report, "write_task_report", lambda *a, **k: {})  # the blocks are checked below
    cfg = replace(TINY, kernels_k=(3,))
    res = _run(cfg, tmp_path / "r")
    f = res["findings"]
    assert "kernel_plateau" not in f
    assert f["not_checked"]["kernel_plateau"] == "needs at least two kernel counts (kernels.k)"
    text = [p for p in _paragraphs(res, cfg) if p.startswith("Plateau")]
    assert text == ["Plateau: not checked, needs at least two kernel counts (kernels.k)."]
    assert not any("1 kernels" in p or "9 kernels (k = 3)" in p for p in _paragraphs(res, cfg))


def test_too_small_a_complexity_set_is_refused_by_name_before_any_work(tmp_path):
    """4 columns need 5 rows in the analysis; the study used to start and fail in it, naming no setting."""
    cfg = replace(TINY, complexity_n=4, complexity_lle_neighbors=2)
    out = tmp_path / "r"
    with pytest.raises(ValidationError, match=r"complexity\.n = 4 .*complexity\.lle_neighbors = 2.* at least 5"):
        _run(cfg, out)
    assert not out.exists()


def test_an_lle_neighbourhood_the_data_refuse_names_the_settings(tmp_path):
    """The LLE dimension is found in the data (2 components here), so this one is refused in the step."""
    cfg = replace(TINY, complexity_lle_neighbors=2)
    with pytest.raises(ValidationError, match=r"complexity step \(complexity\.n = 30, complexity\.lle_neighbors = 2\)"):
        _run(cfg, tmp_path / "r")


def test_quick_with_settings_that_have_no_quick_table_is_refused(tmp_path, monkeypatch, capsys):
    """--quick on a --config file without [quick] ran the full study and labelled it quick mode."""
    from dmpmanifold.cli import main

    with pytest.raises(ValidationError, match=r"--quick: .*no \[quick\] table"):
        TaskStudyConfig.from_toml_text("seed = 1\n").with_quick()
    assert TaskStudyConfig.from_toml_text("[quick]\ntest_n = 20\n").with_quick().test_n == 20
    monkeypatch.chdir(tmp_path)
    (tmp_path / "full.toml").write_text("seed = 1\n[sizes]\nq = [3, 4]\n")
    assert main(["reproduce", "--task", "strike", "--quick", "--config", "full.toml", "--out", "r"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "[quick]" in err
    assert not (tmp_path / "r").exists()  # refused before any work


def test_sizes_table_counts_clipped_predictions_out_of_the_test_points(tmp_path, monkeypatch):
    """The column of predictions clipped to the meta box gave a bare count ('10'), not of how
    many test points: it now reads n/N, N the test set the errors are over."""
    import dmpmanifold.study.task_report as task_report

    monkeypatch.setattr(task_report, "write_task_report", lambda *a, **k: {})
    res = _run(TINY, tmp_path / "r")
    table = next(body for kind, body in build_task_blocks(res, TINY)
                 if kind == "table" and body[0][:3] == ["method", "rows", "design"])
    header, rows = table
    assert header[-1] == "test points with the prediction clipped to the box"
    cells = [row[-1] for row in rows]
    expected = [f"{res['sizes'][m][q]['n_clipped_to_meta_box']}/{TINY.test_n}"
                for m in res["sizes"] for q in sorted(res["sizes"][m], key=int)]
    assert cells == expected and all(c.endswith("/12") for c in cells)
