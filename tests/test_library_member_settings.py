"""A library's members keep their own estimators: per-member settings, and refitting a loaded library."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.neighbors import KNeighborsRegressor

from dmpmanifold.core.library import LibraryAdapter, TaskLibrary
from dmpmanifold.errors import ValidationError
from dmpmanifold.estimators.baselines import KNNBaseline
from test_task_library import HALVES, HalfTask, _table


@pytest.fixture(scope="module")
def tasks():
    return {side: HalfTask(side) for side in HALVES}


@pytest.fixture(scope="module")
def tables(tasks):
    return {side: _table(t) for side, t in tasks.items()}


def test_each_member_fits_with_its_own_estimator_and_seed(tasks, tables):
    lib = TaskLibrary(tasks, estimator={"left": "kernel", "right": KNeighborsRegressor(n_neighbors=2)},
                      random_state={"left": 3, "right": 0}).fit(tables)
    assert type(lib["left"].estimator_).__name__ == "KernelEstimator"
    assert lib["left"].random_state == 3
    assert isinstance(lib["right"].estimator_, KNeighborsRegressor)
    assert lib["right"].estimator_.n_neighbors == 2


def test_a_mapping_that_misses_a_member_is_refused_before_any_fit(tasks, tables):
    lib = TaskLibrary(tasks, estimator={"left": "kernel"})
    with pytest.raises(ValidationError, match=r"estimator as a mapping must name exactly the members.*missing \['right'\]"):
        lib.fit(tables)
    assert not hasattr(lib, "maps_")


def test_a_loaded_library_refits_each_member_as_it_was_fitted(tasks, tables, tmp_path):
    lib = TaskLibrary(tasks, estimator={"left": "kernel", "right": KNNBaseline(n_neighbors=3)}).fit(tables)
    back = TaskLibrary.load(lib.save(tmp_path / "lib"))
    # refitted on the same data, the loaded library plans as the original (before: every member
    # came back as the default kernel map, so the right member planned with another method)
    back.fit(tables)
    assert type(back["right"].estimator_).__name__ == "KNNBaseline"
    assert back["right"].estimator_.n_neighbors == 3
    a, b = LibraryAdapter(lib), LibraryAdapter(back)
    for target in ({"x_m": 0.3, "y_m": 0.2}, {"x_m": 1.7, "y_m": 0.5}):
        pa, pb = a.plan(**target), b.plan(**target)
        assert pa.member == pb.member
        np.testing.assert_allclose(pb.plan.meta_si, pa.plan.meta_si, rtol=0, atol=1e-12)
