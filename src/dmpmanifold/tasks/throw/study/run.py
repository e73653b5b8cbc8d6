"""``reproduce``: run the paper's study end to end and write the report."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
from tqdm.auto import tqdm

from ...._json import to_jsonable
from ....study.cache import StepCache
from ....study.report_folder import check_report_folder, mark_report_folder, remove_stale_data_sets
from ....study.units import run_units
from .config import StudyConfig
from . import steps

# The paper's Table I sources: its two simulation models, whatever the study's `flights` list
# (default.toml says so); a study of other flights still compares the robot with these two.
TABLE1_SOURCES: tuple[str, ...] = ("robot", "ballistic", "attenuated")


def _call_unit(fn: Callable[..., Any], cfg_dict: dict[str, Any], *item: Any) -> Any:
    """``fn(cfg_dict, *item)`` with BLAS on one thread.

    BLAS rounds differently on one thread and on several, and worker processes (loky, Dask)
    run it on one; so does this, so a unit gives the same numbers in this process (--jobs 1),
    in a local worker and on a cluster (--scheduler).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return fn(cfg_dict, *item)


def _run_units(
    cache: StepCache,
    name: str,
    key_fields: tuple[str, ...],
    cfg: StudyConfig,
    fn: Callable[..., Any],
    items: list[tuple],
    jobs: int,
    desc: str,
    progress: bool,
) -> dict[tuple, Any]:
    """Run ``fn(cfg_dict, *item)`` for every item not cached yet, in ``jobs`` workers."""
    base_key = cfg.fingerprint(*key_fields)
    keys = {item: f"{base_key}-" + "-".join(map(str, item)) for item in items}
    # inside dmpmanifold._distributed.use_scheduler() joblib's backend is Dask: the same units
    # run on the cluster's workers
    return run_units(cache, name, keys, _call_unit, (fn, cfg.worker_dict()), jobs, desc, progress)


def _files_digest(*paths: str | None) -> str:
    """Short hash of the bytes of the given files (measured data sets), '' if none."""
    import hashlib

    h = hashlib.sha256()
    for p in paths:
        if p:
            h.update(Path(p).read_bytes())
    return h.hexdigest()[:12] if any(paths) else "none"


def run_study(
    cfg: StudyConfig,
    out: str | Path,
    *,
    jobs: int = 1,
    fresh: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Run every step of the study; returns the results record (also written to ``out``).

    BLAS runs on one thread throughout, in this process as in the workers (see
    :func:`_call_unit`): what this process computes and caches before a unit runs here (the
    typical throw's roll-out, say) then has the bits a worker computes, so ``--jobs 1``, local
    workers and a cluster give identical results.

    Parameters
    ----------
    cfg : StudyConfig
        The settings (``StudyConfig.from_toml()`` for the shipped defaults).
    out : path
        Report folder: new, empty or one a study wrote (:func:`~dmpmanifold.study.report_folder.check_report_folder`;
        a folder of other files is refused); the cache lives in ``out/cache``.
    jobs : int
        Parallel workers (joblib); -1 for all cores.
    fresh : bool
        Ignore cached results.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _run_study(cfg, out, jobs=jobs, fresh=fresh, progress=progress)


def _run_study(cfg: StudyConfig, out: str | Path, *, jobs: int, fresh: bool, progress: bool) -> dict[str, Any]:
    """The steps of :func:`run_study` (BLAS already on one thread)."""
    out = check_report_folder(out)
    mark_report_folder(out)  # first: a run interrupted from here on resumes in this folder
    cache = StepCache(out / "cache", fresh=fresh)
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    results: dict[str, Any] = {"config": cfg.to_dict()}

    def timed(label: str, t_start: float) -> None:
        timings[label] = round(time.perf_counter() - t_start, 2)

    t = time.perf_counter()
    # cheap (seconds) and it writes figures: always run, never cached
    with tqdm(cfg.flights, desc="1/4 PCA and LLE", disable=not progress) as flights:  # closed if interrupted too
        results["complexity"] = {f: steps.unit_complexity(cfg.worker_dict(), f, str(out / "complexity" / f)) for f in flights}
    # figure paths relative to the report folder, so report.md links resolve wherever it is opened
    for rec in results["complexity"].values():
        rec["files"] = {k: Path(os.path.relpath(Path(p).absolute(), out.absolute())).as_posix() for k, p in rec["files"].items()}
    timed("complexity", t)

    t = time.perf_counter()
    kern_items = [(f, k) for f in cfg.flights for k in cfg.kernels_k]
    kern = _run_units(cache, "kernels", ("seed", "test_n", "kernels_train_q"), cfg, steps.unit_kernels,
                      kern_items, jobs, "2/4 number of kernels", progress)
    results["kernels"] = {f: {str(k): kern[(f, k)] for k in cfg.kernels_k} for f in cfg.flights}
    timed("kernels", t)

    t = time.perf_counter()
    methods = ("kernel", "dnn", *cfg.baselines)
    size_items = [(f, m, q) for f in cfg.flights for m in methods for q in cfg.sizes_q]
    # the network grids are the long units: start them first so workers stay busy
    size_items.sort(key=lambda it: (it[1] != "dnn", -it[2]))
    sizes = _run_units(cache, "sizes", ("seed", "test_n", "sizes_n_kernels", "dnn_hidden_layers", "dnn_neurons",
                                        "dnn_learning_rates", "dnn_max_epochs", "dnn_patience"),
                       cfg, steps.unit_sizes, size_items, jobs, "3/4 data-set size", progress)
    results["sizes"] = {f: {m: {str(q): sizes[(f, m, q)] for q in cfg.sizes_q} for m in methods} for f in cfg.flights}
    timed("sizes", t)

    t = time.perf_counter()
    # "+sets+plans": the Table I units return their data sets, their plans and their model
    # against the robot (older cached records lack them)
    digest = _files_digest(cfg.table1_robot_train_csv, cfg.table1_robot_test_csv) + "+sets+plans"
    t1 = _run_units(cache, "table1", ("seed", "table1_robot_flight", "table1_n_kernels", "table1_sim_q", "table1_robot_test_seed",
                                      "table1_robot_train_csv", "table1_robot_test_csv"),
                    cfg, steps.unit_table1, [(s, digest) for s in TABLE1_SOURCES], jobs, "4/4 training-data source", progress)
    results["table1"] = {s: dict(t1[(s, digest)]) for s in TABLE1_SOURCES}
    table1_sets = {s: rec.pop("data_sets") for s, rec in results["table1"].items()}  # written to data/, not results.json
    timed("table1", t)

    t = time.perf_counter()
    # what the report says about the throws of the box is measured here, on the grids named
    q_arm, q_ranges = (3, 11) if cfg.quick else (6, 11)
    box = _run_units(cache, "throw_box", ("flights", "table1_robot_flight"), cfg, steps.unit_throw_box,
                     [(q_arm, q_ranges)], 1, "throws of the box", progress)[(q_arm, q_ranges)]
    results["arm_check"], results["ranges"] = box["arm_check"], box["ranges"]
    typical = steps.typical_throw_data()
    results["typical_throw"] = {k: to_jsonable(typical[k]) for k in ("start_m", "endpoint_m", "endpoint_meta", "release_time_s",
                                                                      "release_position_m", "release_velocity_mps")}
    results["typical_throw"]["release_speed_mps"] = float(np.linalg.norm(typical["release_velocity_mps"]))
    results["data_sets"] = _write_data_sets(cfg, out / "data", table1_sets)
    timed("throw_box_and_data", t)

    t = time.perf_counter()
    # the library of typical throws (issue 13): coverage of the paper's region, map errors per member
    from ..members import LIBRARY_REFINE

    lib_item = (5, 20, LIBRARY_REFINE) if cfg.quick else (7, cfg.test_n, LIBRARY_REFINE)
    results["library"] = _run_units(cache, "library", ("seed",), cfg, steps.unit_library, [lib_item], 1,
                                    "library of throws", progress)[lib_item]
    timed("library", t)

    t = time.perf_counter()
    from .findings import study_findings, study_statistics

    results["statistics"] = study_statistics(results, cfg)
    results["findings"] = study_findings(results, cfg)
    timed("statistics", t)

    timings["total"] = round(time.perf_counter() - t0, 2)
    results["timings_s"] = timings
    results["cache"] = {"hits": cache.hits, "misses": cache.misses}

    from .report import write_report

    write_report(results, cfg, out, typical_throw=typical)
    return results


def _write_data_sets(cfg: StudyConfig, folder: Path, table1_sets: dict[str, dict[str, Any]]) -> list[str]:
    """Write every data set the run used into ``folder`` (CSV); returns their names.

    The complexity, test and training sets are re-made here from the seeds the units used
    (deterministic, milliseconds for the kinematic models); Table I's sets come from its
    units, because the robot's are engine throws.
    """
    from ....data.tables import write_table

    written: list[str] = []

    def put(df, name: str, meta: dict[str, Any]) -> None:
        write_table(df, folder / name, meta)
        written.append(name)

    for flight in cfg.flights:
        put(steps.test_set(cfg, flight), f"test_{flight}.csv", {"flight": flight, "design": "uniform", "purpose": "test"})
        put(steps.complexity_set(cfg, flight), f"complexity_{flight}.csv", {"flight": flight, "design": "uniform", "purpose": "complexity"})
        for q in sorted(set(cfg.sizes_q) | {cfg.kernels_train_q}):
            put(steps.training_set(cfg, flight, "factorial", q), f"train_{flight}_factorial_q{q}.csv", {"flight": flight, "design": "factorial", "q": q})
        for q in cfg.sizes_q:
            put(steps.training_set(cfg, flight, "uniform", q), f"train_{flight}_uniform_n{q ** 3}.csv", {"flight": flight, "design": "uniform", "n": q ** 3})
    robot_test = None
    for source, sets in table1_sets.items():
        df, meta = steps.table_from_record(sets["train"])
        put(df, f"table1_train_{source}.csv", {**meta, "purpose": f"Table I training ({source})"})
        robot_test = robot_test or sets["test"]
    if robot_test is not None:  # one test set for all sources
        df, meta = steps.table_from_record(robot_test)
        put(df, "table1_test_robot.csv", {**meta, "purpose": "Table I test (robot)"})
    remove_stale_data_sets(folder, written)  # an earlier run's, in a reused report folder
    return written
