"""A user's pass over `dmpmanifold reproduce`: its options as typed, without running a whole study.

``run_study`` is replaced by a stand-in that records the settings it was given, so each
check takes milliseconds; what the study does with them is tested in test_study.py.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from dmpmanifold.cli import main
from dmpmanifold.tasks.throw.study import run as study_run
from dmpmanifold.tasks.throw.study.config import StudyConfig


class _Stop(Exception):
    """Raised by the stand-in study once it has the settings."""


@pytest.fixture
def settings_given(monkeypatch):
    seen = []

    def fake_run_study(cfg, out, **kwargs):
        seen.append(cfg)
        raise _Stop

    monkeypatch.setattr(study_run, "run_study", fake_run_study)
    return seen


def _reproduce(seen, *args):
    with pytest.raises(_Stop):
        main(["reproduce", "--no-progress", *args])
    return seen[-1]


def test_quick_with_a_config_without_a_quick_table_reduces_what_the_file_leaves_out(settings_given, tmp_path,
                                                                                   monkeypatch):
    """`--config my.toml --quick` with a file of a few settings and no [quick] table reduced
    nothing: the full study's grids (108 size units, ten minutes and more) ran, in a report
    saying "quick mode: reduced grids". The shipped [quick] now reduces what the file leaves out;
    what it sets stays as written."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "my.toml").write_text("seed = 3\ntest_n = 30\n[sizes]\nq = [2, 4]\n")
    cfg = _reproduce(settings_given, "--config", "my.toml", "--quick", "--out", "report")
    quick = StudyConfig.from_toml().with_quick()
    assert cfg.quick
    assert (cfg.seed, cfg.test_n, cfg.sizes_q) == (3, 30, (2, 4))  # the file's own settings
    for field in ("complexity_n", "kernels_k", "baselines", "dnn_hidden_layers", "dnn_neurons",
                  "dnn_learning_rates", "dnn_max_epochs"):
        assert getattr(cfg, field) == getattr(quick, field), field

    # a file with its own [quick] table keeps it, and nothing else is reduced
    (tmp_path / "own.toml").write_text("[quick]\ntest_n = 20\n")
    cfg = _reproduce(settings_given, "--config", "own.toml", "--quick", "--out", "report")
    full = StudyConfig.from_toml()
    assert cfg.test_n == 20 and cfg.sizes_q == full.sizes_q and cfg.dnn_neurons == full.dnn_neurons

    # without --quick a file's settings are the full study's
    cfg = _reproduce(settings_given, "--config", "my.toml", "--out", "report")
    assert not cfg.quick and cfg.kernels_k == full.kernels_k and cfg.test_n == 30


def test_an_unknown_setting_is_named_as_written_in_the_file(tmp_path, monkeypatch, capsys):
    """A misspelt key in a section was named by its internal field name
    (`complexity_lle_neighbours`), which is not what the file says; a whole unknown section
    was named like a key. Both are now named as written: `complexity.lle_neighbours`, `[table2]`."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "typo.toml").write_text("[complexity]\nlle_neighbours = 3\n[table2]\nn_kernels = 3\n")
    assert main(["reproduce", "--config", "typo.toml", "--out", "report"]) == 2
    err = capsys.readouterr().err
    assert "unknown setting(s) ['[table2]', 'complexity.lle_neighbours']" in err, err
    assert not (tmp_path / "report").exists()
    # the strike's settings have no [table1] and no sizes.baselines: a throw file is refused by those names
    from importlib import resources
    text = resources.files("dmpmanifold.tasks.throw.study").joinpath("default.toml").read_text()
    (tmp_path / "throw.toml").write_text(text)
    assert main(["reproduce", "--task", "strike", "--config", "throw.toml", "--out", "report"]) == 2
    err = capsys.readouterr().err
    assert "unknown setting(s) ['[table1]', 'flights', 'sizes.baselines']" in err, err


def test_a_study_without_the_attenuated_model_says_its_finding_is_not_checked(quick_report, tmp_path):
    """`reproduce --flight ballistic` dropped "Attenuated model harder than ballistic" from the
    findings table and the command's lines without a word, where one size or one kernel count
    report their findings as not checked. It is now not checked, with the reason."""
    import json

    from dmpmanifold.tasks.throw.study.findings import NEEDS_BOTH_FLIGHTS, study_findings
    from dmpmanifold.tasks.throw.study.report import build_blocks

    res = json.loads((quick_report / "results.json").read_text())
    assert "attenuated_harder" in res["findings"] and "not_checked" not in res["findings"]  # both models
    one = json.loads(json.dumps(res))
    for step in ("sizes", "kernels", "complexity"):
        one[step] = {"ballistic": one[step]["ballistic"]}
    cfg = replace(StudyConfig.from_toml().with_quick(), flights=("ballistic",))
    f = study_findings(one, cfg)
    assert "attenuated_harder" not in f
    assert f["not_checked"] == {"attenuated_harder": NEEDS_BOTH_FLIGHTS}
    assert f["similar_on_large_data"]["holds"] == {"ballistic": res["findings"]["similar_on_large_data"]["holds"]["ballistic"]}
    one["findings"] = f
    table = next(body for kind, body in build_blocks(one, cfg, tmp_path) if kind == "table" and body[0][0] == "finding")
    rows = {row[0]: row[1:] for row in table[1]}
    assert rows["Attenuated model harder than ballistic"] == ["yes", "not checked", NEEDS_BOTH_FLIGHTS]


def test_the_library_row_does_not_pass_the_region_off_as_the_librarys_extent(quick_report, tmp_path):
    """The library table's second row, "library (union of supports) | 0.5 .. 1.8 | -72 .. +72",
    read as the library's own ranges; those cells are the paper's region the coverage is
    measured on (results.json's library.paper_region), and the library's extent is not measured.
    The row now says the share is of that region."""
    import json

    from dmpmanifold.tasks.throw.study.report import build_blocks

    res = json.loads((quick_report / "results.json").read_text())
    cfg = StudyConfig.from_toml().with_quick()
    table = next(body for kind, body in build_blocks(res, cfg, tmp_path)
                 if kind == "table" and body[0] == ["", "r [m]", "alpha [deg]", "covered"])
    region = res["library"]["paper_region"]
    label, r, alpha, covered = table[1][1]
    assert label == "library (union of supports) within the region"
    assert r == f"{region['r_m'][0]:g} .. {region['r_m'][1]:g}"
    assert covered == f"{100 * res['library']['coverage']['fraction']:.3g} %"
