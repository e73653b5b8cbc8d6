"""``import dmpmanifold`` (which ``python -m dmpmanifold`` runs before its early signal handlers
are installed) imports neither ``typing`` nor ``collections``: dmpmanifold._lazy imported
``typing`` (~13 ms, ``collections`` with it) for names only its annotations use."""

from __future__ import annotations

import json
import subprocess
import sys

_PROBE = """
import json, sys
before = set(sys.modules)
import dmpmanifold
new = set(sys.modules) - before
print(json.dumps({"new": sorted(new), "error": dmpmanifold.ValidationError.__module__,
                  "dir": "ValidationError" in dir(dmpmanifold)}))
"""


def test_importing_the_package_loads_no_typing_and_the_lazy_names_still_resolve():
    proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    # modules the interpreter had loaded already (a site hook's) are not counted against it
    assert "typing" not in result["new"] and "collections" not in result["new"], result["new"]
    assert result["error"] == "dmpmanifold.errors" and result["dir"] is True
