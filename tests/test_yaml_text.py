"""The YAML writers' fast emitter gives yaml.safe_dump's text, byte for byte."""

from __future__ import annotations

import math

import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpmanifold._yaml import SAFE_DUMPER, safe_dump_text
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.adaptation.export import plan_joint_message, write_joint_trajectory
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap

names = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789", min_size=1, max_size=12)
numbers = st.floats(allow_nan=False, allow_infinity=False) | st.integers(-10**12, 10**12)
# the shapes a JointTrajectory message has: named fields, lists of numbers, nested records
records = st.recursive(
    numbers | names,
    lambda inner: st.lists(inner, max_size=6) | st.dictionaries(names, inner, max_size=5),
    max_leaves=40,
)


def test_libyaml_emitter_is_used_where_pyyaml_has_it():
    assert SAFE_DUMPER is (yaml.CSafeDumper if yaml.__with_libyaml__ else yaml.SafeDumper)


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(names, records, max_size=6) | st.lists(records, max_size=6), st.sampled_from([False, None]))
def test_same_text_as_safe_dump(record, flow_style):
    # a record is a mapping (a message) or a list at the top; a bare scalar is not a record
    # (libyaml omits the "..." document end PyYAML writes after one)
    assert safe_dump_text(record, sort_keys=False, default_flow_style=flow_style) == yaml.safe_dump(
        record, sort_keys=False, default_flow_style=flow_style
    )


def test_joint_trajectory_yaml_equals_safe_dump(tmp_path):
    train, meta = simulate_dataset("factorial", "ballistic", q=4)
    adapter = Adapter(TaskMetaMap("kernel").fit(train, info={"data_metadata": meta}))
    message = plan_joint_message(adapter.plan(1.0, 0.2, 0.9), stride=20)  # 251 points
    path = write_joint_trajectory(message, tmp_path / "throw.yaml")
    text = path.read_text()
    assert text == yaml.safe_dump(message, sort_keys=False)
    back = yaml.safe_load(text)
    assert len(back["points"]) == len(message["points"]) == 251
    q_last = back["points"][-1]["positions"]
    assert all(math.isclose(a, b, rel_tol=0, abs_tol=0) for a, b in zip(q_last, message["points"][-1]["positions"]))
