"""A map is loaded from an adapter bundle too: ``evaluate --model`` on the folder Adapter.save wrote."""

from __future__ import annotations

import numpy as np

from dmpmanifold.cli import main
from dmpmanifold.tasks.throw.adaptation.adapter import Adapter
from dmpmanifold.tasks.throw.dataset import simulate_dataset
from dmpmanifold.tasks.throw.map import TaskMetaMap


def test_the_map_inside_an_adapter_bundle_loads_and_evaluates(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    train, meta = simulate_dataset("factorial", "ballistic", q=4)
    model = TaskMetaMap("kernel").fit(train, info={"data_metadata": meta})
    Adapter(model).save("adapter")  # relative, as examples/quickstart.py writes quickstart_out/adapter
    back = TaskMetaMap.load("adapter")
    r, a, h = train.r_m.to_numpy(), np.deg2rad(train.alpha_deg.to_numpy()), train.h_m.to_numpy()
    np.testing.assert_array_equal(back.predict_meta(r, a, h)[0], model.predict_meta(r, a, h)[0])
    simulate_dataset("uniform", "ballistic", n=20, seed=3)[0].to_csv("test.csv", index=False)
    assert main(["evaluate", "--model", "adapter", "--data", "test.csv", "--flight", "ballistic"]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert out.startswith("kernel map on 20 test rows") and "re-thrown (ballistic): MSAE_r" in out, out
