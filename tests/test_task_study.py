"""The generic task study (``dmpmanifold reproduce --task NAME``) on the strike task and on a toy task."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from dmpmanifold.cli import main
from dmpmanifold.errors import ValidationError
from dmpmanifold.study.task_study import TaskStudyConfig

ROOT = Path(__file__).resolve().parents[1]


def _cli(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dmpmanifold", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env=dict(os.environ))


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """One quick strike study from a fresh working folder, with a relative --out."""
    cwd = tmp_path_factory.mktemp("work")
    proc = _cli(cwd, "reproduce", "--task", "strike", "--quick", "--out", "report", "--no-progress", "--jobs", "1")
    assert proc.returncode == 0, proc.stderr
    return cwd, proc


def test_quick_run_writes_the_report(quick_run):
    cwd, proc = quick_run
    out = cwd / "report"
    for name in ("report.md", "index.html", "results.json", "fig7_kernels.png", "fig8_sizes.png"):
        assert (out / name).is_file(), name
    assert "report written to report/index.html" in proc.stdout
    links = subprocess.run([sys.executable, str(ROOT / "tools" / "check_report_links.py"), "--no-external", str(out)],
                           capture_output=True, text=True)
    assert links.returncode == 0, links.stdout + links.stderr
    md = (out / "report.md").read_text()
    assert md.count("![") >= 5  # three complexity figures, Fig. 7, Fig. 8
    assert "<img" in (out / "index.html").read_text() and "data:image/png;base64," in (out / "index.html").read_text()
    res = json.loads((out / "results.json").read_text())
    assert res["task"]["name"] == "strike"
    assert res["config"]["quick"] is True
    assert set(res["sizes"]) == {"kernel", "dnn"}
    # every data set named in the report exists, with unit-suffixed columns
    for name in res["data_sets"]:
        head = (out / "data" / name).read_text().splitlines()[1]
        assert head.split(",") == ["tau_s", "psi_deg", "d_m", "phi_deg"], (name, head)


def _seed(seed: int, *labels) -> int:
    # written out again here (not imported) so that the test checks the study's seeding too
    return int.from_bytes(hashlib.sha256("/".join([str(seed), *map(str, labels)]).encode()).digest()[:4], "little")


def test_a_kernel_unit_recomputed_from_the_written_data(quick_run):
    from dmpmanifold.data.tables import read_table
    from dmpmanifold.estimators.kernel import KernelEstimator
    from dmpmanifold.tasks.strike import StrikeTask

    cwd, _ = quick_run
    out = cwd / "report"
    res = json.loads((out / "results.json").read_text())
    cfg = res["config"]
    cols = ["tau_s", "psi_deg", "d_m", "phi_deg"]
    train, _ = read_table(out / "data" / f"train_factorial_q{cfg['kernels_train_q']}.csv", required=cols)
    test, meta = read_table(out / "data" / "test_uniform.csv", required=cols)
    assert len(test) == cfg["test_n"] and meta["seed"] == _seed(cfg["seed"], "test", "strike")
    k = max(cfg["kernels_k"])
    est = KernelEstimator(n_kernels=k, random_state=_seed(cfg["seed"], "model", "kernel", "strike") % 2**31)
    est.fit(train[["d_m", "phi_deg"]].to_numpy(), train[["tau_s", "psi_deg"]].to_numpy())
    pred = est.predict(test[["d_m", "phi_deg"]].to_numpy())  # (n, 2): tau_s, psi_deg
    task = StrikeTask()
    lo, hi = task.meta_space.low, task.meta_space.high
    reached = task.outcomes(np.column_stack([np.clip(pred[:, 0], lo[0], hi[0]),
                                             np.deg2rad(np.clip(pred[:, 1], lo[1], hi[1]))]))  # batch path, SI
    d, phi_deg = reached[:, 0], np.rad2deg(reached[:, 1])
    rec = res["kernels"][str(k)]
    assert rec["n_train"] == len(train) == cfg["kernels_train_q"] ** 2
    assert rec["task_errors"]["d_m"]["mean_relative_error"] == pytest.approx(np.mean(np.abs(d - test["d_m"]) / test["d_m"]), rel=1e-9)
    assert rec["task_errors"]["phi_deg"]["mae"] == pytest.approx(np.mean(np.abs(phi_deg - test["phi_deg"])), rel=1e-9)
    assert rec["meta_errors"]["tau_s"]["mean_relative_error"] == pytest.approx(
        np.mean(np.abs(pred[:, 0] - test["tau_s"]) / test["tau_s"]), rel=1e-9)
    assert rec["meta_errors"]["psi_deg"]["mae"] == pytest.approx(np.mean(np.abs(pred[:, 1] - test["psi_deg"])), rel=1e-9)
    # a map that learned something: the re-simulated distance within a few per cent
    assert rec["task_errors"]["d_m"]["mean_relative_error"] < 0.05


def test_per_point_errors_agree_with_the_summaries_and_the_anova(quick_run):
    cwd, _ = quick_run
    res = json.loads((cwd / "report" / "results.json").read_text())
    n = res["config"]["test_n"]
    for method, by_q in res["sizes"].items():
        assert [by_q[str(q)]["n_train"] for q in res["config"]["sizes_q"]] == [q**2 for q in res["config"]["sizes_q"]]
        for rec in by_q.values():
            pts = rec["task_point_errors"]
            assert len(pts["d_m"]) == n
            assert np.mean(pts["d_m"]) == pytest.approx(rec["task_errors"]["d_m"]["mean_relative_error"], rel=1e-12)
            assert np.mean(pts["phi_deg"]) == pytest.approx(rec["task_errors"]["phi_deg"]["mae"], rel=1e-12)
    st = res["statistics"]["sizes_d_m"]["rm_method_size"]["table"]
    rows = {r["Source"]: r for r in st}
    n_sizes = len(res["config"]["sizes_q"])
    # method x size both within, the test points the subjects: error df (n - 1) and (w - 1)(n - 1)
    assert (rows["method"]["ddof1"], rows["method"]["ddof2"]) == (1, n - 1)
    assert (rows["size"]["ddof1"], rows["size"]["ddof2"]) == (n_sizes - 1, (n_sizes - 1) * (n - 1))
    mixed = {r["Source"]: r for r in res["statistics"]["sizes_d_m"]["mixed_method_between"]["table"]}
    assert (mixed["method"]["DF"], mixed["method"]["DF_error"]) == (1, 2 * (n - 1))


def test_rerun_hits_the_cache_and_keeps_only_this_runs_data_sets(quick_run):
    cwd, _ = quick_run
    before = json.loads((cwd / "report" / "results.json").read_text())
    # an earlier run's data set (another --sizes) in the reused folder, and a CSV of the user's own
    data = cwd / "report" / "data"
    (data / "train_factorial_q99.csv").write_bytes((data / "test_uniform.csv").read_bytes())
    (data / "my_notes.csv").write_text("a,b\n1,2\n")
    proc = _cli(cwd, "reproduce", "--task", "strike", "--quick", "--out", "report", "--no-progress", "--jobs", "1")
    assert proc.returncode == 0, proc.stderr
    res = json.loads((cwd / "report" / "results.json").read_text())
    assert res["cache"]["misses"] == 0 and res["cache"]["hits"] > 0
    assert "0 computed" in proc.stdout
    assert res["sizes"] == before["sizes"] and res["kernels"] == before["kernels"]
    assert sorted(p.name for p in data.glob("*.csv")) == sorted(res["data_sets"] + ["my_notes.csv"])
    (data / "my_notes.csv").unlink()


def test_unknown_task_and_throw_only_flags_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--task", "juggle", "--quick", "--out", "r"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unknown task 'juggle'" in err and "throw" in err and "strike" in err
    assert "task file" not in err
    # a task file only said "unknown task"
    (tmp_path / "mine.toml").write_text("name = 'mine'\n")
    assert main(["reproduce", "--task", "mine.toml", "--quick", "--out", "r"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("(a task file has no forward model to simulate the study's data sets with; fit, evaluate and "
                        "adapt take it)"), err
    for flags in (["--flight", "ballistic"], ["--robot-train", "x.csv"], ["--robot-test", "x.csv"]):
        assert main(["reproduce", "--task", "strike", "--quick", "--out", "r", *flags]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and flags[0] in err and "throw" in err
    (tmp_path / "afile").write_text("x")
    assert main(["reproduce", "--task", "strike", "--quick", "--out", "afile"]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()  # refused before any work


def test_config_validation():
    with pytest.raises(ValidationError, match="kernels.k"):
        TaskStudyConfig(kernels_k=(0, 2))
    with pytest.raises(ValidationError, match="unknown setting"):
        TaskStudyConfig.from_toml_text("[sizes]\nqq = [3]\n")
    with pytest.raises(ValidationError, match=r"\[quick\]"):
        TaskStudyConfig.from_toml_text("[quick]\ntest_n = 1\n")
    with pytest.raises(ValidationError, match="complexity.n"):
        TaskStudyConfig(complexity_n=10, complexity_lle_neighbors=12)
    cfg = TaskStudyConfig.from_toml_text("[sizes]\nq = [2, 3]\n")
    from dmpmanifold.tasks.strike import StrikeTask

    with pytest.raises(ValidationError, match="sizes.q = 2 gives 4 training rows"):
        cfg.check_for(StrikeTask())


TOY = textwrap.dedent('''
    import math, sys, tempfile
    import numpy as np, pandas as pd
    from dmpmanifold.core import ParameterSpace, Task, Typical
    from dmpmanifold.study.task_study import TaskStudyConfig, run_task_study

    class Toss(Task):
        """A toy task: a goal (x_m, y_m) sends a token to (d_m, phi_deg), smooth and one-to-one."""
        name = "toss"
        def __init__(self):
            self.meta_space = ParameterSpace({"x_m": [0.6, 1.2], "y_m": [0.1, 0.6]})
            self.task_space = ParameterSpace({"d_m": [0.6, 3.0], "phi_deg": [0.0, 50.0]})
            t = np.linspace(0.0, 1.0, 51)
            self.typical = Typical(t, np.column_stack([t, 0.5 * t]), ("x_m", "y_m"))
        def landmarks(self, meta_si):
            return self.typical.start, np.asarray(meta_si, float)
        def forward(self, meta_si):
            g = np.asarray(meta_si, float)
            r = float(np.hypot(*g))
            return np.array([r * (1 + 0.2 * r), math.atan2(g[1], g[0])])

    def simulate(design, *, q=None, n=None, seed=0):
        task = Toss()
        lo, hi = task.meta_space.low, task.meta_space.high
        if design == "factorial":
            a, b = np.meshgrid(np.linspace(lo[0], hi[0], q), np.linspace(lo[1], hi[1], q), indexing="ij")
            meta = np.column_stack([a.ravel(), b.ravel()])
        else:
            meta = lo + (hi - lo) * np.random.default_rng(seed).random((n, 2))
        out = task.task_space.from_si(np.array([task.forward(m) for m in meta]))
        return pd.DataFrame({"x_m": meta[:, 0], "y_m": meta[:, 1], "d_m": out[:, 0], "phi_deg": out[:, 1]})

    cfg = TaskStudyConfig(test_n=20, complexity_n=60, complexity_lle_neighbors=8, kernels_k=(2, 3), kernels_train_q=4,
                          sizes_q=(3, 4), sizes_n_kernels=3, dnn_hidden_layers=(2,), dnn_neurons=(8,),
                          dnn_learning_rates=(0.01,), dnn_max_epochs=20)
    res = run_task_study(Toss(), simulate, cfg, tempfile.mkdtemp() + "/r", progress=False)
    assert res["task"]["name"] == "toss" and set(res["kernels"]) == {"2", "3"}
    assert res["kernels"]["3"]["task_errors"]["d_m"]["mean_relative_error"] < 0.05
    assert [m for m in sys.modules if m.startswith("dmpmanifold.tasks")] == [], "the study imported a task package"
    print("ok")
''')


def test_the_study_runs_a_toy_task_without_any_task_package():
    proc = subprocess.run([sys.executable, "-c", TOY], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("ok"), proc.stderr[-2000:]


def test_a_study_of_one_size_leaves_the_size_findings_unchecked(quick_run):
    """As the throw's study: with one data-set size the two findings that compare small and
    large sets are "not checked" (they judged that one size twice), in the results and the report."""
    from dmpmanifold.core import get_task
    from dmpmanifold.study.task_report import build_task_blocks
    from dmpmanifold.study.task_study import task_findings

    cwd, _ = quick_run
    res = json.loads((cwd / "report" / "results.json").read_text())
    task = get_task("strike")
    assert task_findings(res, task) == res["findings"]  # several sizes: the run's findings, unchanged
    q = sorted(res["sizes"]["kernel"], key=int)[0]
    res["sizes"] = {method: {q: by_q[q]} for method, by_q in res["sizes"].items()}
    f = task_findings(res, task)
    why = "needs at least two data-set sizes (sizes.q)"
    assert f["not_checked"] == {"kernel_better_on_small_data": why, "similar_on_large_data": why}
    assert set(f) == {"not_checked", "kernel_plateau"} and f["kernel_plateau"] == res["findings"]["kernel_plateau"]
    res["findings"] = f
    cfg = TaskStudyConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in res["config"].items()})
    table = next(body for kind, body in build_task_blocks(res, cfg) if kind == "table" and body[0][0] == "finding")
    assert [row[2:] for row in table[1]] == [["not checked", why], ["not checked", why]]
