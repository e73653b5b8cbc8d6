"""The units of work of the study, each a pure function of its settings returning JSON-safe results.

Every unit is a module-level function of plain arguments, so joblib can hand it to another
process (or a Ray/Dask backend) unchanged, and its result can be cached by its arguments.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np
import pandas as pd

from ..columns import MAP_INPUTS, MAP_OUTPUTS, PARAMETER_COLUMNS, POSITIVE_COLUMNS
from ..dataset import simulate_dataset
from ..evaluation import pointwise_errors, summarize
from ..flight import FLIGHT_MODELS
from ..simulate import simulate_throws
from ..throw import check_task
from ....estimators.methods import estimator_for
from ..map import TaskMetaMap
from .config import StudyConfig


def derived_seed(seed: int, *labels: Any) -> int:
    """A seed for one purpose (``"test", "ballistic"``), stable across runs and machines."""
    text = "/".join([str(seed), *map(str, labels)])
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little")


def test_set(cfg: StudyConfig, flight: str) -> pd.DataFrame:
    """The uniform test set of a model (``test_n`` throws)."""
    df, _ = simulate_dataset("uniform", flight, n=cfg.test_n, seed=derived_seed(cfg.seed, "test", flight))
    return df


def training_set(cfg: StudyConfig, flight: str, design: str, q: int) -> pd.DataFrame:
    """A training set of ``q^3`` throws: factorial, or uniform with the same count."""
    if design == "factorial":
        df, _ = simulate_dataset("factorial", flight, q=q)
    else:
        df, _ = simulate_dataset("uniform", flight, n=q**3, seed=derived_seed(cfg.seed, "train", flight, q))
    return df


def make_map(cfg: StudyConfig, method: str, flight: str, n_kernels: int | None = None) -> TaskMetaMap:
    """A fresh map of ``method`` configured as the study uses it."""
    seed = derived_seed(cfg.seed, "model", method, flight) % 2**31  # estimators take int32 seeds
    if method == "kernel":
        est = estimator_for("kernel", n_kernels=n_kernels or cfg.sizes_n_kernels.get(flight, max(cfg.sizes_n_kernels.values())), random_state=seed)
    elif method == "dnn":
        est = estimator_for(
            "dnn",
            hidden_layers=tuple(cfg.dnn_hidden_layers),
            neurons=tuple(cfg.dnn_neurons),
            learning_rates=tuple(cfg.dnn_learning_rates),
            max_epochs=cfg.dnn_max_epochs,
            patience=cfg.dnn_patience,
            random_state=seed,
        )
    else:
        est = estimator_for(method)
        if "random_state" in est.get_params():
            est.set_params(random_state=seed)
    return TaskMetaMap(est)


def _points_record(points: dict[str, np.ndarray], keep: tuple[str, ...] = ()) -> dict[str, Any]:
    rec: dict[str, Any] = {"summary": summarize(points)}
    for key in keep:
        rec[key] = [float(v) for v in points[key]]
    return rec


def complexity_set(cfg: StudyConfig, flight: str) -> pd.DataFrame:
    """The uniform data set of the complexity analysis (``complexity_n`` throws)."""
    df, _ = simulate_dataset("uniform", flight, n=cfg.complexity_n, seed=derived_seed(cfg.seed, "complexity", flight))
    return df


def unit_complexity(cfg_dict: dict[str, Any], flight: str, out_dir: str) -> dict[str, Any]:
    """PCA/LLE of ``complexity_n`` uniform throws of one model (Section 5.1), figures into ``out_dir``."""
    from ....analysis import analyze, save_analysis

    cfg = StudyConfig(**cfg_dict)
    result = analyze(complexity_set(cfg, flight), columns=PARAMETER_COLUMNS, lle_neighbors=cfg.lle_neighbors,
                     random_state=cfg.seed, outputs=MAP_OUTPUTS, inputs=MAP_INPUTS)
    paths = save_analysis(result, out_dir, label=flight)
    rec = result.to_dict()
    rec["files"] = {k: str(p) for k, p in paths.items()}
    return rec


def unit_kernels(cfg_dict: dict[str, Any], flight: str, k: int) -> dict[str, Any]:
    """Kernel map with ``k`` kernels per axis on the 125-tuple factorial set (Section 5.2)."""
    cfg = StudyConfig(**cfg_dict)
    train = training_set(cfg, flight, "factorial", cfg.kernels_train_q)
    model = make_map(cfg, "kernel", flight, n_kernels=k).fit(train)
    return _points_record(pointwise_errors(model, test_set(cfg, flight), flight))


def unit_sizes(cfg_dict: dict[str, Any], flight: str, method: str, q: int) -> dict[str, Any]:
    """One method on a ``q^3`` training set of one model, tested by re-throwing (Section 5.3).

    The kernel map and the baselines learn from factorial sets, the network from uniform ones
    (each the design the paper found suits it).
    """
    cfg = StudyConfig(**cfg_dict)
    design = "uniform" if method == "dnn" else "factorial"
    train = training_set(cfg, flight, design, q)
    model = make_map(cfg, method, flight).fit(train)
    rec = _points_record(pointwise_errors(model, test_set(cfg, flight), flight), keep=("r_se", "alpha_ae_deg", "R_se", "beta_ae_deg"))
    rec["n_train"] = int(len(train))
    rec["design"] = design
    if method == "dnn":
        rec["best_params"] = {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in model.estimator.best_params_.items()}
    return rec


def unit_table1(cfg_dict: dict[str, Any], source: str, data_digest: str = "") -> dict[str, Any]:
    """Table I: a kernel map from one data source, tested on the robot test set (Section 5.4).

    The robot's sets are simulated on ``table1_robot_flight`` unless the config names measured
    ones (``table1_robot_train_csv`` / ``table1_robot_test_csv``, data-set files with unit
    columns). Plans are re-thrown on ``table1_robot_flight``: with measured test targets that is
    the best executor we have here, and the report says so. ``data_digest`` only keys the cache.
    """
    from ....data.tables import read_table

    cfg = StudyConfig(**cfg_dict)
    robot_flight = cfg.table1_robot_flight
    if cfg.table1_robot_test_csv:
        test, test_meta = read_table(cfg.table1_robot_test_csv, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    else:
        test, test_meta = simulate_dataset("robot_test", robot_flight, seed=cfg.table1_robot_test_seed)
    if source == "robot" and cfg.table1_robot_train_csv:
        train, train_meta = read_table(cfg.table1_robot_train_csv, PARAMETER_COLUMNS, POSITIVE_COLUMNS)
    elif source == "robot":
        train, train_meta = simulate_dataset("robot", robot_flight)
    else:
        train, train_meta = simulate_dataset("factorial", source, q=cfg.table1_sim_q)
    model = make_map(cfg, "kernel", source, n_kernels=cfg.table1_n_kernels).fit(train)
    rec = _points_record(pointwise_errors(model, test, robot_flight), keep=("r_se", "alpha_ae_deg"))
    rec["n_train"] = int(len(train))
    rec["n_test"] = int(len(test))
    rec["measured_data"] = bool(cfg.table1_robot_test_csv or (source == "robot" and cfg.table1_robot_train_csv))
    rec["robot_flight"] = robot_flight
    rec["plans"] = _plans_record(model, test)
    if source in FLIGHT_MODELS:
        rec["vs_robot"] = model_vs_robot(test, source)
    # the sets themselves, so the run writes the data it used (the engine's robot sets take
    # seconds to simulate and are not re-made for writing); the run moves them out of the record
    rec["data_sets"] = {"train": table_record(train, train_meta), "test": table_record(test, test_meta)}
    return rec


def _finite_or_none(values: np.ndarray) -> list[float | None]:
    return [float(v) if np.isfinite(v) else None for v in values]


def _plans_record(model: TaskMetaMap, test: pd.DataFrame) -> dict[str, list[float | None]]:
    """The map's endpoints for the test targets before any clipping, in table units: what a
    count of plans outside the box cannot say (which bound, how far)."""
    h_in = test["h_m"].to_numpy(float) if "h_m" in model.inputs else None
    R, beta, h, _ = model.predict_meta(test["r_m"].to_numpy(float), np.deg2rad(test["alpha_deg"].to_numpy(float)), h_in)
    return {"R_m": _finite_or_none(R), "beta_deg": _finite_or_none(np.rad2deg(beta)), "h_m": _finite_or_none(h)}


def model_vs_robot(test: pd.DataFrame, flight: str) -> dict[str, list[float | None] | None]:
    """A flight model against the robot at the robot's own test endpoints.

    Each test endpoint (R, beta, h) is thrown by ``flight``; the ratios are the model's release
    speed to the robot's (``release_speed_mps``, None for a test file without that column) and
    its landing radius to the robot's ``r_m``. A model that describes the robot gives ratios
    of 1: Table I's map from that model then asks for the throws the robot makes. A measured
    test endpoint outside the meta box (where the models are not checked, and Eq. 6's
    exponential explodes past R_max) gets None.
    """
    R, beta_deg, h = (test[c].to_numpy(float) for c in ("R_m", "beta_deg", "h_m"))  # (n,) each
    box = check_task(None).config.box
    inside = np.ones(len(test), bool)
    for v, c in ((R, "R_m"), (beta_deg, "beta_deg"), (h, "h_m")):
        inside &= (box[c][0] <= v) & (v <= box[c][1])
    speed, r = np.full(len(test), np.nan), np.full(len(test), np.nan)
    if inside.any():
        res = simulate_throws(R[inside], np.deg2rad(beta_deg[inside]), h[inside], flight=flight)
        speed[inside], r[inside] = np.linalg.norm(res.release_velocity, axis=-1), res.r
    speed_ratio = None
    if "release_speed_mps" in test.columns:
        speed_ratio = _finite_or_none(speed / test["release_speed_mps"].to_numpy(float))
    return {"release_speed_ratio": speed_ratio, "r_ratio": _finite_or_none(r / test["r_m"].to_numpy(float))}


def table_record(df: pd.DataFrame, metadata: dict[str, Any] | None) -> dict[str, Any]:
    """A data set as a JSON-safe record (columns as lists, NaN as None) with its metadata."""
    from ...._json import to_jsonable

    cols = {c: [None if (isinstance(v, float) and not np.isfinite(v)) else v for v in df[c].tolist()] for c in df.columns}
    return {"columns": cols, "metadata": to_jsonable(dict(metadata or {}), nonfinite_to_none=True)}


def table_from_record(rec: dict[str, Any]) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Inverse of :func:`table_record` (None back to NaN in numeric columns)."""
    df = pd.DataFrame(rec["columns"])
    df = df.apply(lambda c: pd.to_numeric(c) if c.map(lambda v: v is None or isinstance(v, (int, float))).all() else c)
    return df, dict(rec.get("metadata", {}))


def study_flights_fast(cfg: StudyConfig) -> tuple[str, ...]:
    """The study's kinematic flight models (the robot's too), for grid-wide measurements.

    The engine throws ~5 per second: its spread is Table I's business, not an 11^3 grid's.
    """
    from ..flight import FLIGHT_MODELS

    return tuple(f for f in dict.fromkeys((*cfg.flights, cfg.table1_robot_flight)) if f in FLIGHT_MODELS)


def unit_throw_box(cfg_dict: dict[str, Any], q_arm: int, q_ranges: int) -> dict[str, Any]:
    """The throws of the meta box, measured for this run's report.

    The arm check over a ``q_arm^3`` factorial grid (reach, joint limits and speeds at every
    sample) and, per kinematic flight model of the study, the spread of release speeds and
    landings over a ``q_ranges^3`` grid and the smallest landing distance beyond the
    endpoint (:mod:`dmpmanifold.tasks.throw.ranges`). The report states these, not a fixed text.
    """
    from ..ranges import arm_box_check, task_ranges

    cfg = StudyConfig(**cfg_dict)
    return {"arm_check": arm_box_check(q=q_arm), "ranges": task_ranges(q=q_ranges, flights=study_flights_fast(cfg))}


def typical_throw_data(task: Any = None) -> dict[str, Any]:
    """What the typical-throw figure shows, from the task's public interface.

    Returns
    -------
    dict
        ``t_s`` (n,), ``position_m`` (n, 3) and ``speed_mps`` (n,) of the typical rollout;
        ``start_m``, ``endpoint_m`` and the endpoint's meta parameters; the release
        (``release_time_s``, ``release_position_m``, ``release_velocity_mps``: the task's
        release rule at the typical endpoint, whose transform is the identity) and the
        ballistic flight from it (``flight_m``, (100, 3)) down to the landing height.
    """
    from ..constants import GRAVITY_MPS2
    from ..flight import ballistic_landing
    from ..throw import check_task

    task = check_task(task)
    goal = np.asarray(task.config.typical_goal_m, float)
    meta = {"R_m": float(np.hypot(goal[0], goal[1])), "beta_rad": float(np.arctan2(goal[1], goal[0])), "h_m": float(goal[2])}
    roll = task.tdmp.typical_rollout(dt=task.config.dt_s)
    rel = task.release(meta["R_m"], meta["beta_rad"], meta["h_m"])
    p_rel, v_rel = rel.position_m[0], rel.velocity_mps[0]
    landing = ballistic_landing(p_rel[None], v_rel[None])
    s = np.linspace(0.0, float(landing.time_s[0]), 100)
    flight = p_rel + v_rel * s[:, None]
    flight[:, 2] -= 0.5 * GRAVITY_MPS2 * s**2
    return {
        "t_s": roll.t, "position_m": roll.position, "speed_mps": np.linalg.norm(roll.velocity, axis=1),
        "start_m": task.start_m, "endpoint_m": roll.position[-1], "endpoint_meta": meta,
        "release_time_s": float(rel.time_s[0]), "release_position_m": p_rel, "release_velocity_mps": v_rel,
        "flight_m": flight,
    }


def unit_library(cfg_dict: dict[str, Any], q_train: int, n_test: int, refine: int) -> dict[str, Any]:
    """The throw's library (issue 13), ballistic: coverage of the paper's region and per-member map errors.

    Each member (:data:`~dmpmanifold.tasks.throw.members.MEMBERS`) is fitted on its ``q_train^3``
    factorial; the union's coverage of r 0.5-1.8 m x alpha +-72 deg is the fraction of a
    53 x 97 grid some member's support holds. A member's map errors: its own uniform test set
    (``n_test`` throws over its box, seed derived from the study's), each landing planned by
    the member's own adapter (``refine`` Gauss-Newton steps) and re-thrown through its forward
    model; errors in r scaled by the target's r (|dr|/r, a fraction: ``r_mae_frac`` is the
    MSAE of Eq. 8) and absolute in alpha [deg]. Plans whose predicted
    landing misses the throw's outcome tolerance are scored, not refused (``allow_miss``): the
    errors are the map's over every supported test target.
    """
    from ....core.adapter import TaskAdapter
    from ..members import PAPER_REGION, library_coverage, simulate_member_dataset, throw_library

    cfg = StudyConfig(**cfg_dict)
    lib = throw_library("ballistic", q=q_train)
    members: dict[str, Any] = {}
    for name in lib:
        m = lib[name]
        task, adapter = m.task, TaskAdapter(m)
        test = simulate_member_dataset(task, "uniform", n=n_test, seed=derived_seed(cfg.seed, "library", name) % 2**31)
        r_err, a_err, refused = [], [], 0
        for r, a in zip(test.r_m, test.alpha_deg):
            try:
                # allow_miss: the map's error is what is measured, so a plan whose predicted
                # landing misses the tolerance (which plan() refuses at run time) is scored too
                plan = adapter.plan(r_m=float(r), alpha_deg=float(a), refine=refine, allow_miss=True)
            except Exception:  # noqa: BLE001 - a target outside the member's support: counted, not scored
                refused += 1
                continue
            y = task.forward(plan.meta_si)  # (2,) SI
            r_err.append(abs(float(y[0]) - r) / r)
            a_err.append(abs(float(np.rad2deg(y[1])) - a))
        re, ae = np.array(r_err), np.array(a_err)
        members[name] = {"aim_deg": float(task.aim_deg), "variant": task.spec.variant, "n_test": int(n_test),
                         "n_scored": int(len(re)), "n_refused": int(refused),
                         "r_mae_frac": float(re.mean()) if len(re) else None,
                         "r_max_frac": float(re.max()) if len(re) else None,
                         "alpha_mae_deg": float(ae.mean()) if len(ae) else None,
                         "alpha_max_deg": float(ae.max()) if len(ae) else None}
    cov = library_coverage(lib)
    return {"flight": "ballistic", "q_train": int(q_train), "refine": int(refine), "coverage": cov,
            "paper_region": {k: list(v) for k, v in PAPER_REGION.items()}, "members": members}
