"""YAML text of plain records, through libyaml's emitter where PyYAML was built with it.

``yaml.safe_dump`` runs PyYAML's pure-Python emitter: a 5 s JointTrajectory at 1 kHz (2 MB of
text) takes seconds. ``CSafeDumper`` pairs the same safe representer with libyaml's C emitter
and gives the same text for a mapping or a list (tests compare the two) in a quarter of the
time. (For a bare scalar libyaml leaves out the ``...`` document end that PyYAML writes.)
"""

from __future__ import annotations

from typing import Any

import yaml

#: the dumper used: libyaml's when PyYAML has it, else PyYAML's own (the same text, slower)
SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def safe_dump_text(record: Any, **options: Any) -> str:
    """``yaml.safe_dump(record, **options)``'s text, emitted by :data:`SAFE_DUMPER`."""
    return yaml.dump(record, Dumper=SAFE_DUMPER, **options)
