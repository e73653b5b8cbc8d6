"""The README's commands work as written: the main command from a working folder with a
relative output folder writes a report whose every image and link resolves; CI runs the
README's own commands; a damaged cache is recomputed, not fatal."""

import base64
import importlib.util
import json
import os
import re
import shutil
import stat
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

from dmpmanifold.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _load_checker():
    spec = importlib.util.spec_from_file_location("check_report_links", ROOT / "tools" / "check_report_links.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


checker = _load_checker()


def _readme_commands():
    text = (ROOT / "README.md").read_text()
    return [b.strip() for b in re.findall(r"```sh\n(.*?)```", text, re.DOTALL)]


def test_ci_runs_the_readme_commands_as_written():
    blocks = _readme_commands()
    test_cmd = next(b for b in blocks if "pytest" in b)
    main_cmd = next(b for b in blocks if "dmpmanifold reproduce" in b)
    ci = (ROOT / ".ci" / "run").read_text()
    assert f"TEST_CMD='{test_cmd}'" in ci
    # the main command's last step, in quick mode, with the README's relative output folder
    last = main_cmd.split("&&")[-1].strip()
    assert last == ".venv/bin/dmpmanifold reproduce --out report"
    assert f"MAIN_CMD='{last.replace('reproduce', 'reproduce --quick')}'" in ci
    assert "check_report_links.py" in ci


def test_reproduce_from_a_working_folder_with_relative_out(quick_report):
    # quick_report ran `dmpmanifold reproduce --quick --out report` with cwd = a temporary folder
    assert quick_report.name == "report" and not (quick_report / "report").exists()
    assert checker.main([str(quick_report), "--no-external"]) == 0
    md = (quick_report / "report.md").read_text()
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(images) >= 8 and not any(i.startswith(("report/", "/")) for i in images)
    html = (quick_report / "index.html").read_text()
    assert html.count("data:image/png;base64,") >= 8
    # written under umask 022: a web server or controller running as another user can read it
    for p in [quick_report, *quick_report.rglob("*")]:
        assert stat.S_IMODE(p.stat().st_mode) == (0o755 if p.is_dir() else 0o644), p


def test_link_checker_finds_broken_references(tmp_path):
    png = b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)
    png += struct.pack(">I", zlib.crc32(png[12:29])) + b"\0" * 12
    (tmp_path / "ok.png").write_bytes(png)
    (tmp_path / "fake.png").write_text("not a png")
    (tmp_path / "report.md").write_text(
        "![a](ok.png) ![b](missing.png) [c](fake.png) `![code](ignored.png)`\n[ref]: sub/none.csv\n"
    )
    good = base64.b64encode(png).decode()
    (tmp_path / "index.html").write_text(
        f"<img src='data:image/png;base64,{good}'><img src='data:image/png;base64,AAAA'>"
        "<a href='#here'>x</a><a href='#nowhere'>y</a><p id='here'></p><a href='ok.png'>z</a>"
    )
    problems = []
    for name in ("report.md", "index.html"):
        n, probs = checker.check_file(tmp_path / name, [])
        problems += probs
    text = "\n".join(problems)
    assert len(problems) == 5, text
    for bad in ("missing.png", "fake.png", "sub/none.csv", "does not decode to a PNG", "nowhere"):
        assert bad in text
    assert "ignored.png" not in text and "ok.png" not in text
    assert checker.main([str(tmp_path)]) == 1


def _plant_an_earlier_runs_data_set(data: Path) -> None:
    """A data set an earlier run into this folder used and this one does not (another --sizes),
    and a CSV of the user's own (no data-set header), which must stay."""
    first = sorted(data.glob("*.csv"))[0]
    (data / "train_earlier_run_q99.csv").write_bytes(first.read_bytes())
    (data / "my_notes.csv").write_text("a,b\n1,2\n")


def _assert_only_this_runs_data_sets(report: Path) -> None:
    res = json.loads((report / "results.json").read_text())
    on_disk = sorted(p.name for p in (report / "data").glob("*.csv"))
    assert on_disk == sorted(res["data_sets"] + ["my_notes.csv"])
    assert "train_earlier_run_q99.csv" not in on_disk


def test_a_reused_report_folder_recomputes_damaged_cache_and_keeps_only_this_runs_data_sets(quick_report, tmp_path,
                                                                                            capsys):
    out = tmp_path / "report"
    shutil.copytree(quick_report, out)
    _plant_an_earlier_runs_data_set(out / "data")
    kern = sorted((out / "cache").glob("kernels-*.json"))
    assert len(kern) >= 4
    damage = [b"\x00\xff\xfebinary junk", b"{}", b"[1, 2, 3]",
              json.dumps({"cache_format": 1, "name": "kernels", "key": "another", "value": {}}).encode()]
    for p, junk in zip(kern, damage):
        p.write_bytes(junk)
    assert main(["reproduce", "--quick", "--out", str(out), "--no-progress"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["cache"]["misses"] == len(damage)
    first = json.loads((quick_report / "results.json").read_text())
    assert res["kernels"] == first["kernels"]  # recomputed to the same numbers (same seed)
    for p in kern[:4]:
        assert json.loads(p.read_text())["cache_format"] == 1
    # the report says "data/ holds the N data sets this run used"
    _assert_only_this_runs_data_sets(out)


STUB_PY = """#!/usr/bin/env bash
# stands in for python3: `-m venv .venv` makes stub tools; anything else is the real Python
if [ "$1" = "-m" ] && [ "$2" = "venv" ]; then
    mkdir -p "$3/bin"
    printf '#!/usr/bin/env bash\\nexit 0\\n' > "$3/bin/pip"
    printf '#!/usr/bin/env bash\\necho "pytest $*" >> ci.log\\nexit ${STUB_PYTEST_RC:-0}\\n' > "$3/bin/python"
    cat > "$3/bin/dmpmanifold" <<'EOS'
#!/usr/bin/env bash
echo "dmpmanifold $*" >> ci.log
mkdir -p report && cp "$STUB_REPORT"/* report/
exit ${STUB_MAIN_RC:-0}
EOS
    chmod +x "$3/bin/"*
    exit 0
fi
exec "$REAL_PY" "$@"
"""


@pytest.mark.parametrize("case,env,status,says", [
    ("ok", {}, 0, "all steps passed"),
    ("no-tests", {"STUB_PYTEST_RC": "5"}, 1, "pytest collected no tests (exit status 5)"),
    ("tests-fail", {"STUB_PYTEST_RC": "1"}, 1, "the test command exited with status 1"),
    ("main-fails", {"STUB_MAIN_RC": "2"}, 1, "the main command exited with status 2"),
    ("broken-link", {"BROKEN": "1"}, 1, "report links"),
])
def test_ci_script_fails_on_any_failing_step(tmp_path, case, env, status, says):
    clone = tmp_path / "clone"
    (clone / ".ci").mkdir(parents=True)
    (clone / "tools").mkdir()
    for rel in (".ci/run", "tools/check_report_links.py", "README.md"):
        shutil.copy2(ROOT / rel, clone / rel)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "python3").write_text(STUB_PY)
    (bin_dir / "python3").chmod(0o755)
    rep = tmp_path / "stub_report"
    rep.mkdir()
    (rep / "fig.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0\0\0\x0dIHDR" + b"\0\0\0\x01\0\0\0\x01" + b"\x08\x02\0\0\0" + b"\0" * 16)
    (rep / "report.md").write_text("![f](fig.png)\n" + ("[x](missing.csv)\n" if env.get("BROKEN") else ""))
    (rep / "index.html").write_text("<a href='fig.png'>f</a>")
    full_env = dict(os.environ, PATH=f"{bin_dir}:{os.environ['PATH']}", REAL_PY=sys.executable,
                    STUB_REPORT=str(rep), CI="", **env)
    proc = subprocess.run(["bash", str(clone / ".ci" / "run")], cwd=tmp_path, env=full_env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == status, proc.stdout + proc.stderr
    assert says in proc.stdout + proc.stderr
    log = (clone / "ci.log").read_text().splitlines()
    assert log[0] == "pytest -m pytest -q"  # the README's test command, run from the clone root
    if case != "no-tests" and case != "tests-fail":
        assert log[1] == "dmpmanifold reproduce --quick --out report"
