"""The package as a user installs it: built into an sdist and a wheel (not the editable install
every other test imports), then run from an empty folder.

The build runs setuptools' own backend in a copy of the source tree, so the checkout is left as
it was (no ``build/`` or ``*.egg-info`` appears beside the editable install's sources).
"""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

import dmpmanifold

pytest.importorskip("setuptools", minversion="77")  # the build backend pyproject.toml names (the test extra has it)

ROOT = Path(__file__).resolve().parents[1]
PKG = "dmpmanifold"

_BUILD = """
import json, sys, warnings
from setuptools import build_meta
from setuptools.warnings import SetuptoolsDeprecationWarning

out = sys.argv[1]
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always", SetuptoolsDeprecationWarning)
    sdist = build_meta.build_sdist(out)
    wheel = build_meta.build_wheel(out)
deprecated = sorted({str(w.message).strip().splitlines()[0] for w in caught
                     if issubclass(w.category, SetuptoolsDeprecationWarning)})
print(json.dumps({"sdist": sdist, "wheel": wheel, "deprecated": deprecated}))
"""


def _source_files() -> list[str]:
    """The files a build sees: tracked and new ones of a git checkout, else (an unpacked sdist) all."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                             capture_output=True, check=True, timeout=60).stdout
    except (OSError, subprocess.CalledProcessError):
        return [str(p.relative_to(ROOT)) for p in ROOT.rglob("*")
                if p.is_file() and "__pycache__" not in p.parts and ".venv" not in p.parts]
    return [f for f in out.decode().split("\0") if f and (ROOT / f).is_file()]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """``(source copy, sdist member names, wheel member names, the build's report)``."""
    base = tmp_path_factory.mktemp("packaging")
    src, dist = base / "src", base / "dist"
    for rel in _source_files():
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, src / rel)
    dist.mkdir()
    run = subprocess.run([sys.executable, "-c", _BUILD, str(dist)], cwd=src, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    report = json.loads(run.stdout.strip().splitlines()[-1])
    with tarfile.open(dist / report["sdist"]) as tf:
        top = tf.getnames()[0].split("/")[0]
        sdist = {n.removeprefix(top + "/") for n in tf.getnames()}
    with zipfile.ZipFile(dist / report["wheel"]) as zf:
        wheel = set(zf.namelist())
    return src, sdist, wheel, report, dist / report["wheel"]


def test_the_build_uses_no_configuration_setuptools_has_deprecated(built):
    # setuptools stops building a deprecated configuration at a set date (the `license` table:
    # 2027-02-18), and pip's isolated build takes the newest setuptools: the package would stop installing
    *_, report, _ = built
    assert report["deprecated"] == []


def test_the_wheel_declares_its_license_version_and_command(built):
    *_, wheel_path = built
    with zipfile.ZipFile(wheel_path) as zf:
        info = next(n for n in zf.namelist() if n.endswith(".dist-info/METADATA"))
        metadata = zf.read(info).decode()
        entry_points = zf.read(info.replace("METADATA", "entry_points.txt")).decode()
    fields = [line.split(": ", 1) for line in metadata.split("\n\n", 1)[0].splitlines() if ": " in line]
    assert ["License-Expression", "MIT"] in fields
    # `dmpmanifold --version` prints __version__; pip and importlib.metadata read this one
    assert ["Version", dmpmanifold.__version__] in fields
    assert "dmpmanifold = dmpmanifold.cli:console_main" in entry_points


def test_the_license_text_is_in_the_sdist_and_the_wheel(built):
    # pyproject.toml says `license = "MIT"`, whose text asks to be shipped with every copy
    src, sdist, wheel, _, wheel_path = built
    text = (src / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License") and "Copyright (c) 2026 the dmpmanifold developers" in text
    assert "LICENSE" in sdist
    licenses = [n for n in wheel if re.fullmatch(r"[^/]+\.dist-info/licenses/LICENSE", n)]
    assert len(licenses) == 1
    with zipfile.ZipFile(wheel_path) as zf:
        assert zf.read(licenses[0]).decode("utf-8") == text
        info = next(n for n in zf.namelist() if n.endswith(".dist-info/METADATA"))
        assert "License-File: LICENSE" in zf.read(info).decode().split("\n\n", 1)[0].splitlines()


def test_the_wheel_holds_every_data_file_of_the_package(built):
    # the study configurations are read with importlib.resources; a missing strike study.toml
    # would not even fail: `reproduce --task strike` would fall back to the generic one
    src, _, wheel, *_ = built
    data = sorted(str(p.relative_to(src / "src")) for p in (src / "src" / PKG).rglob("*")
                  if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts)
    assert {"dmpmanifold/tasks/strike/study.toml", "dmpmanifold/tasks/throw/study/default.toml",
            "dmpmanifold/study/task_default.toml", "dmpmanifold/py.typed"} <= set(data)
    assert [f for f in data if f not in wheel] == []
    modules = sorted(str(p.relative_to(src / "src")) for p in (src / "src" / PKG).rglob("*.py"))
    assert [m for m in modules if m not in wheel] == []


def test_the_installed_wheel_runs_from_an_empty_folder(built, tmp_path):
    *_, wheel_path = built
    site, work = tmp_path / "site", tmp_path / "work"
    work.mkdir()
    with zipfile.ZipFile(wheel_path) as zf:
        zf.extractall(site)  # what `pip install --target` lays out (without the console script)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    code = ("import importlib.metadata as md, json, dmpmanifold\n"
            "from dmpmanifold.tasks.throw.study.config import StudyConfig\n"
            "from dmpmanifold.cli.reproduce import _resolve_task\n"
            "StudyConfig.from_toml()\n"
            "print(json.dumps({'file': dmpmanifold.__file__, 'version': md.version('dmpmanifold'),\n"
            "                  'strike': _resolve_task('strike')[3]}))\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-3000:]
    got = json.loads(run.stdout.strip().splitlines()[-1])
    assert Path(got["file"]).is_relative_to(site)
    assert got["version"] == dmpmanifold.__version__
    assert got["strike"] == "strike/study.toml"
    assert list(work.iterdir()) == []


def test_the_sdist_ships_every_docs_and_examples_path_the_readme_and_the_package_name(built):
    # `fit --help` says "see docs/your_own_task.md", the study's report names docs/throw_library.md
    # and docs/robot_cell.md, README.md (the sdist's and PyPI's description) points at
    # examples/reach2d/, docs/figures/*.png and tools/check_report_links.py: the sdist is where
    # a user without the clone finds them
    src, sdist, *_ = built
    texts = [(src / "README.md").read_text(encoding="utf-8")]
    texts += [p.read_text(encoding="utf-8") for p in (src / "src" / PKG).rglob("*.py")]
    named = {m for t in texts for m in re.findall(r"\b((?:docs|examples|tools|benchmarks)/[\w./-]*\w)", t)}
    present = sorted(n for n in named if (src / n).exists())
    assert {"docs/your_own_task.md", "docs/throw_library.md", "examples/reach2d"} <= set(present)
    missing = [n for n in present if n not in sdist and not any(f.startswith(n + "/") for f in sdist)]
    assert missing == []
    assert not [f for f in sdist if "__pycache__" in f or f.endswith(".pyc")]


def test_no_message_of_the_package_tells_a_user_to_install_from_a_clone():
    # `pip install -e '.[app]'` in a user's own folder fails ("does not appear to be a Python
    # project"): a wheel's user has no clone. `pip install 'dmpmanifold[app]'` works for both
    said = []
    for path in sorted((ROOT / "src" / PKG).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and "pip install -e" in node.value:
                said.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value.strip()[:80]}")
    assert said == []


class _Numpy1UInt64(int):
    """A uint64 scalar as numpy < 2 promotes it: ``>>`` with a Python int goes through float64,
    which ``right_shift`` refuses (NEP 50 made numpy 2 keep the uint64)."""

    def __rshift__(self, other):
        if type(other) is int:
            raise TypeError("ufunc 'right_shift' not supported for the input types")
        return int(self) >> other


def test_the_network_fits_on_the_oldest_numpy_pyproject_allows(monkeypatch):
    # pyproject.toml allows numpy>=1.26 (a ROS 2 Jazzy machine has 1.26): there `dmpmanifold fit
    # --method dnn` and the study's network step stopped with that TypeError's traceback
    import numpy as np

    from dmpmanifold.estimators import dnn

    assert "numpy>=1.26" in (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    real = np.random.SeedSequence

    class Numpy1SeedSequence:
        def __init__(self, entropy):
            self._seq = real(entropy)

        def generate_state(self, n_words, dtype):
            return [_Numpy1UInt64(v) for v in self._seq.generate_state(n_words, dtype)]

    expected = int(real([0, 2, 16]).generate_state(1, np.uint64)[0]) // 2
    monkeypatch.setattr(np.random, "SeedSequence", Numpy1SeedSequence)
    seed = dnn._member_seed(0, 2, 16)
    assert type(seed) is int and seed == expected and 0 <= seed < 2**63


def _floor(requirement: str) -> tuple[int, ...]:
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    found = re.search(rf'"{re.escape(requirement)}>=([0-9.]+)"', text)
    assert found, f"pyproject.toml has no {requirement}>= floor"
    return tuple(int(p) for p in found.group(1).split("."))


def test_the_mujoco_floor_compiles_the_throws_model():
    # the throw holds the ball with a weld between two sites, which MuJoCo added in 3.2.3
    # (its changelog); with mujoco 3.2.0, which `mujoco>=3.2` allowed, every MuJoCo command
    # stopped: "XML Error: Schema violation: unrecognized attribute: 'site1'; Element 'weld'"
    from dmpmanifold.tasks.throw.engine.mjcf import hp6_mjcf

    assert re.search(r"<weld [^>]*site1=", hp6_mjcf())
    assert _floor("mujoco") >= (3, 2, 3)


def test_the_scikit_learn_floor_has_what_the_estimators_import():
    # with scikit-learn 1.4 or 1.5, which `scikit-learn>=1.4` allowed, nearly every command
    # (dataset, fit, evaluate, adapt, ranges, import dmpmanifold.core) stopped with a traceback:
    # "ImportError: cannot import name 'validate_data' from 'sklearn.utils.validation'" (added in 1.6)
    importers = [p.name for p in (ROOT / "src" / PKG / "estimators").rglob("*.py")
                 if re.search(r"from sklearn\.utils\.validation import [^\n]*\bvalidate_data\b", p.read_text(encoding="utf-8"))]
    assert importers
    assert _floor("scikit-learn") >= (1, 6)


def test_the_pingouin_floor_has_what_the_study_calls():
    # with pingouin 0.5.0 or 0.5.1, which `pingouin>=0.5` allowed, `dmpmanifold reproduce` computed
    # every step and then stopped with a traceback at the statistics: "AttributeError: module
    # 'pingouin' has no attribute 'pairwise_tests'" (0.5.2 renamed pairwise_ttests)
    source = (ROOT / "src" / PKG / "study" / "statistics.py").read_text(encoding="utf-8")
    assert "pg.pairwise_tests(" in source
    assert _floor("pingouin") >= (0, 5, 2)
