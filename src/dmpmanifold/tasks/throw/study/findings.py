"""From the study's raw results to the paper's comparisons: statistics, findings, paper vs ours."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .config import StudyConfig
from ....study.task_study import NEEDS_TWO_KERNEL_COUNTS, NEEDS_TWO_SIZES, SIZE_FINDINGS

NEEDS_BOTH_FLIGHTS = "needs both the ballistic and the attenuated flight model (flights)"
"""Why the attenuated-versus-ballistic finding is not checked in a study without both."""

# The paper's results (Sections 5.1-5.4 and Table I; docs/constants.md), quoted for the side-by-side tables.
PAPER = {
    "pca": {"n95": 3, "n99": 4},
    "kernel_plateau_kernels": {"ballistic": 27, "attenuated": 64},
    "data_plateau_tuples": {"kernel": {"ballistic": 30, "attenuated": 64}, "dnn": {"ballistic": 500, "attenuated": 500}},
    "converged": {"ballistic": {"r_msae": 0.03, "alpha_mae_deg": 1.0}, "attenuated": {"r_msae": 0.12, "alpha_mae_deg": 2.0}},
    "table1": {
        "robot": {"n": 45, "r_msae": 0.32, "r_sd": 0.07, "alpha_mae_deg": 4.00, "alpha_sd": 2.72},
        "ballistic": {"n": 125, "r_msae": 0.03, "r_sd": 0.00, "alpha_mae_deg": 0.09, "alpha_sd": 0.05},
        "attenuated": {"n": 125, "r_msae": 0.02, "r_sd": 0.01, "alpha_mae_deg": 2.41, "alpha_sd": 0.46},
    },
}


def sizes_long_table(results: dict[str, Any], methods: tuple[str, ...] = ("kernel", "dnn")) -> pd.DataFrame:
    """Per-point errors of the data-set-size step in long form (one row per point and size)."""
    rows = []
    for flight, by_method in results["sizes"].items():
        for method in methods:
            for q, rec in by_method[method].items():
                for i, (r_se, a_ae) in enumerate(zip(rec["r_se"], rec["alpha_ae_deg"])):
                    rows.append({"model": flight, "method": method, "size": int(q) ** 3, "point": f"{flight}-{method}-{i}",
                                 "r_se": r_se, "alpha_ae_deg": a_ae})
    return pd.DataFrame(rows)


def study_statistics(results: dict[str, Any], cfg: StudyConfig) -> dict[str, Any]:
    """The paper's mixed ANOVA (Section 5.3) and repeated-measures ANOVA (Section 5.4)."""
    from ....study.statistics import anova_records, format_anova, mixed_anova, pairwise, rm_anova

    out: dict[str, Any] = {}
    long = sizes_long_table(results)
    for dv in ("r_se", "alpha_ae_deg"):
        if long["model"].nunique() < 2 or long["size"].nunique() < 2:
            out[f"mixed_{dv}"] = {"skipped": "needs two models and two sizes"}
            continue
        tab = mixed_anova(long, dv=dv, within="size", between=["method", "model"], subject="point")
        out[f"mixed_{dv}"] = {"table": anova_records(tab), "text": format_anova(tab, label=True)}
    rows = []
    for source, rec in results["table1"].items():
        for i, (r_se, a_ae) in enumerate(zip(rec["r_se"], rec["alpha_ae_deg"])):
            rows.append({"source": source, "point": i, "r_se": r_se, "alpha_ae_deg": a_ae})
    t1 = pd.DataFrame(rows)
    for dv in ("r_se", "alpha_ae_deg"):
        tab = rm_anova(t1, dv=dv, within="source", subject="point")
        pw = pairwise(t1, dv=dv, within="source", subject="point")
        out[f"rm_{dv}"] = {"table": anova_records(tab), "text": format_anova(tab, label=True), "pairwise": anova_records(pw)}
    return out


def _all(holds: dict[str, dict[str, bool]]) -> bool:
    return all(bool(v) for case in holds.values() for v in case.values())


def holds_text(holds: dict[str, dict[str, bool]]) -> str:
    """``{"ballistic": {"r": True, "alpha": False}}`` -> ``"ballistic: r yes, alpha no"``."""
    return "; ".join(f"{case}: " + ", ".join(f"{q} {'yes' if v else 'no'}" for q, v in by.items()) for case, by in holds.items())


def _mean_task(rec: dict[str, Any]) -> tuple[float, float]:
    s = rec["summary"]
    return s["r_msae"], s["alpha_mae_deg"]


def study_findings(results: dict[str, Any], cfg: StudyConfig) -> dict[str, Any]:
    """Whether each of the paper's findings holds here, with the numbers that decide it."""
    sizes = results["sizes"]
    qs = sorted(int(q) for q in next(iter(sizes.values()))["kernel"])
    small, large = qs[: max(1, min(3, len(qs) - 1))], qs[-1]
    f: dict[str, Any] = {}
    if len(qs) < 2:
        # small and large would be the one size: the two findings would judge the same numbers
        # as both small and large data
        f["not_checked"] = {key: NEEDS_TWO_SIZES for key in SIZE_FINDINGS}
    else:
        _size_findings(f, sizes, small, large)
    _flight_and_table1_findings(f, results, large)
    return f


def _size_findings(f: dict[str, Any], sizes: dict[str, Any], small: list[int], large: int) -> None:
    small_rows = {}
    for flight in sizes:
        k = np.mean([_mean_task(sizes[flight]["kernel"][str(q)]) for q in small], axis=0)
        d = np.mean([_mean_task(sizes[flight]["dnn"][str(q)]) for q in small], axis=0)
        small_rows[flight] = {"kernel": k.tolist(), "dnn": d.tolist()}
    holds = {fl: {"r": v["kernel"][0] < v["dnn"][0], "alpha": v["kernel"][1] < v["dnn"][1]} for fl, v in small_rows.items()}
    f["kernel_better_on_small_data"] = {
        "paper": True, "ours": _all(holds), "holds": holds, "sizes": [q**3 for q in small],
        "mean_errors_r_msae_alpha_deg": small_rows,
    }

    large_rows, holds = {}, {}
    for flight in sizes:
        k = _mean_task(sizes[flight]["kernel"][str(large)])
        d = _mean_task(sizes[flight]["dnn"][str(large)])
        large_rows[flight] = {"kernel": list(k), "dnn": list(d)}
        within = [abs(np.log(max(a, 1e-12) / max(b, 1e-12))) < np.log(2.0) for a, b in zip(k, d)]
        holds[flight] = {"r": within[0], "alpha": within[1]}
    f["similar_on_large_data"] = {
        "paper": True, "ours": _all(holds), "holds": holds, "size": large**3,
        "criterion": "errors within a factor of 2", "errors_r_msae_alpha_deg": large_rows,
    }


def _flight_and_table1_findings(f: dict[str, Any], results: dict[str, Any], large: int) -> None:
    sizes = results["sizes"]
    if {"ballistic", "attenuated"} <= set(sizes):
        holds = {
            m: {q: _mean_task(sizes["attenuated"][m][str(large)])[i] > _mean_task(sizes["ballistic"][m][str(large)])[i]
                for i, q in enumerate(("r", "alpha"))}
            for m in ("kernel", "dnn")
        }
        f["attenuated_harder"] = {"paper": True, "ours": _all(holds), "holds": holds, "size": large**3}
    else:  # a study of other flights (--flight ballistic): say so rather than drop the finding unsaid
        f.setdefault("not_checked", {})["attenuated_harder"] = NEEDS_BOTH_FLIGHTS

    t1 = results["table1"]
    holds = {s: {"r": t1[s]["summary"]["r_msae"] < t1["robot"]["summary"]["r_msae"]} for s in ("ballistic", "attenuated")}
    f["simulation_maps_beat_robot_map_on_radius"] = {"paper": True, "ours": _all(holds), "holds": holds}

    _kernel_plateau(f, results["kernels"])


def _kernel_plateau(f: dict[str, Any], kernels: dict[str, Any]) -> None:
    """Per flight model, the fewest kernels within 10 % of the best MSAE_r (not checked for one count).

    ``reached`` is False where that is the most kernels tested: every smaller count was more
    than 10 % worse, so the error was still falling there and no plateau was seen.
    """
    if any(len(by_k) < 2 for by_k in kernels.values()):  # one count is its own best: no measurement
        f.setdefault("not_checked", {})["kernel_plateau"] = NEEDS_TWO_KERNEL_COUNTS
        return
    plateau = {}
    for flight, by_k in kernels.items():
        ks = sorted(int(k) for k in by_k)
        r_err = np.array([by_k[str(k)]["summary"]["r_msae"] for k in ks])
        best = r_err.min()
        first = next(k for k, e in zip(ks, r_err) if e <= 1.1 * best + 1e-12)
        plateau[flight] = {"k_per_axis": first, "kernels": first**3, "reached": first < ks[-1]}
    f["kernel_plateau"] = {"paper": PAPER["kernel_plateau_kernels"], "ours": plateau,
                           "criterion": "fewest kernels within 10 % of the best MSAE_r"}
