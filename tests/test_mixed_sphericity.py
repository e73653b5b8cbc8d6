"""Mauchly's test and the Greenhouse-Geisser correction of the mixed (split-plot) ANOVA, and the
guard on an impossible Greenhouse-Geisser epsilon (mixed and repeated-measures ANOVAs)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pingouin as pg
import pytest
from packaging.version import Version
from scipy import stats

from dmpmanifold.study.statistics import _format_f, format_p, anova_records, format_anova, mixed_anova, rm_anova
from test_statistics import split_plot, table_one, with_unique_ids

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:pingouin")

BETWEEN = ["method", "model"]
WITHIN_ROWS = ["size", "size * method", "size * model", "size * method * model"]


def unequal_variances(seed: int = 4, n: int = 12, sizes=(1, 2, 3, 4)) -> pd.DataFrame:
    """Split-plot data whose within levels have very different variances: not spherical."""
    df = split_plot(seed, n=n, sizes=list(sizes), subject_sd=0.2, noise_sd=0.1)
    rng = np.random.default_rng(seed + 1)
    df["err"] += rng.normal(0.0, 1.0, len(df)) * df["size"] ** 2 * 0.3
    df["err"] += 0.05 * df["size"] * (df["method"] == "dnn")
    return df


def hand_sphericity(df: pd.DataFrame, within: str = "size") -> tuple[float, float, float]:
    """eps, Mauchly's W and its p by hand, from the eigenvalues of the double-centred covariance
    pooled within the between cells (not the contrast route of the code under test)."""
    wide = df.pivot_table(index=[*BETWEEN, "tp"], columns=within, values="err")
    resid = wide - wide.groupby(level=BETWEEN).transform("mean")
    n_cells = wide.groupby(level=BETWEEN).ngroups
    df_resid = len(wide) - n_cells
    s = resid.to_numpy().T @ resid.to_numpy() / df_resid
    k = s.shape[0]
    h = np.eye(k) - 1.0 / k
    lam = np.sort(np.linalg.eigvalsh(h @ s @ h))[1:]  # the one zero eigenvalue (of 1) dropped
    d = k - 1
    eps = lam.sum() ** 2 / (d * (lam**2).sum())
    w = np.prod(lam / lam.mean())
    # R's mauchly.test: Box's chi-square with the second-order term
    rho = 1 - (2 * d**2 + d + 2) / (6 * d * df_resid)
    w2 = (d + 2) * (d - 1) * (d - 2) * (2 * d**3 + 6 * d**2 + 3 * k + 2) / (288 * (df_resid * d * rho) ** 2)
    z = -df_resid * rho * math.log(w)
    f = d * (d + 1) / 2 - 1
    p = stats.chi2.sf(z, f) + w2 * (stats.chi2.sf(z, f + 4) - stats.chi2.sf(z, f))
    return eps, w, p


@pytest.mark.parametrize("sizes", [(1, 2, 3), (1, 2, 3, 4), (1, 2, 3, 4, 5, 6)])
def test_mixed_mauchly_and_gg_match_a_hand_computation(sizes):
    df = unequal_variances(sizes=sizes)
    table = mixed_anova(df, dv="err", within="size", between=BETWEEN, subject="tp")
    eps, w, p = hand_sphericity(df)
    within = table[table["Stratum"] == "within"]
    assert list(within["Source"]) == WITHIN_ROWS
    np.testing.assert_allclose(within["eps"], eps, rtol=1e-9)
    np.testing.assert_allclose(within["W-spher"], w, rtol=1e-9)
    np.testing.assert_allclose(within["p-spher"], p, rtol=1e-7, atol=1e-300)
    assert (within["sphericity"] == (p > 0.05)).all()
    # the interactions are corrected with the within factor's eps: df scaled by eps
    for _, r in within.iterrows():
        np.testing.assert_allclose(r["p-GG-corr"], stats.f.sf(r["F"], r["DF"] * eps, r["DF_error"] * eps),
                                   rtol=1e-9)
    between = table[table["Stratum"] == "between"]
    assert between["sphericity"].isna().all() and between["W-spher"].isna().all()
    assert between["p-spher"].isna().all() and between["eps"].isna().all()


@pytest.mark.skipif(Version(pg.__version__) < Version("0.7"),
                    reason="the mixed_anova of the pingouin this compares with pools the covariance within groups")
@pytest.mark.parametrize("seed", [4, 9])
def test_mixed_mauchly_matches_pingouin_with_the_cells_as_one_factor(seed):
    # pingouin 0.7 tests sphericity on the covariance pooled within the groups, with n - groups df
    df = with_unique_ids(unequal_variances(seed), BETWEEN)
    ours = mixed_anova(df, dv="err", within="size", between=BETWEEN, subject="tp")
    ref = pg.mixed_anova(df, dv="err", within="size", between="cell", subject="sid", correction=True)
    a, b = ours[ours["Source"] == "size"].iloc[0], ref[ref["Source"] == "size"].iloc[0]
    np.testing.assert_allclose([a["W-spher"], a["p-spher"], a["eps"], a["p-GG-corr"]],
                               [b["W_spher"], b["p_spher"], b["eps"], b["p_GG_corr"]], rtol=1e-8)
    assert bool(a["sphericity"]) == bool(b["sphericity"])


def test_mixed_lines_give_the_gg_p_where_mauchly_rejects():
    table = mixed_anova(unequal_variances(), dv="err", within="size", between=BETWEEN, subject="tp")
    assert not table.loc[table["Stratum"] == "within", "sphericity"].any()
    lines = format_anova(table, label=True)
    for (_, r), line in zip(table.iterrows(), lines, strict=True):
        if r["Stratum"] == "between":
            assert "Mauchly" not in line and "Greenhouse" not in line
            continue
        head, tail = line.split("; Mauchly's test rejects sphericity ")
        assert head == f"{r['Source']}: F(3, 132) = {_format_f(r['F'])}, {format_p(r['p-unc'])}"
        assert tail == (f"(W = {r['W-spher']:.3g}, {format_p(r['p-spher'])}): "
                        f"Greenhouse–Geisser eps = {r['eps']:.2f}, {format_p(r['p-GG-corr'])}")
    # the same lines from the records as results.json holds them
    records = json.loads(json.dumps(anova_records(table), allow_nan=False))
    assert format_anova(pd.DataFrame(records), label=True) == lines
    assert records[0]["sphericity"] is None and records[3]["sphericity"] is False


def test_mixed_lines_say_nothing_new_while_sphericity_holds():
    df = split_plot(3, n=12, sizes=[1, 2, 3])  # i.i.d. noise: spherical
    table = mixed_anova(df, dv="err", within="size", between=BETWEEN, subject="tp")
    assert table.loc[table["Stratum"] == "within", "sphericity"].all()
    plain = mixed_anova(df, dv="err", within="size", between=BETWEEN, subject="tp", correction=False)
    assert format_anova(table) == format_anova(plain)


def test_two_within_levels_are_spherical_without_a_test():
    df = unequal_variances(sizes=(1, 4))
    table = mixed_anova(df, dv="err", within="size", between=BETWEEN, subject="tp")
    within = table[table["Stratum"] == "within"]
    assert (within["sphericity"] == True).all() and (within["eps"] == 1.0).all()  # noqa: E712
    assert within["W-spher"].isna().all() and within["p-spher"].isna().all()
    plain = mixed_anova(df, dv="err", within="size", between=BETWEEN, subject="tp", correction=False)
    assert format_anova(table) == format_anova(plain)


# --------------------------------------------------------------------------------------
# an impossible Greenhouse-Geisser eps: refused (null, with the reason), as an impossible W is
# --------------------------------------------------------------------------------------


def _mixed_with_eps(monkeypatch, eps):
    import dmpmanifold.study.statistics as statistics

    monkeypatch.setattr(statistics.pg, "epsilon", lambda *a, **k: eps)
    return mixed_anova(unequal_variances(sizes=(1, 2, 3)), dv="err", within="size", between=BETWEEN,
                       subject="tp")


@pytest.mark.parametrize("eps, reason", [
    (1.3, "Greenhouse–Geisser eps = 1.3, outside [0.5, 1]"),
    (0.2, "Greenhouse–Geisser eps = 0.2, outside [0.5, 1]"),
    (float("nan"), "a non-finite Greenhouse–Geisser eps (nan)"),
])
def test_impossible_mixed_eps_is_recorded_null_with_a_reason(monkeypatch, eps, reason):
    table = _mixed_with_eps(monkeypatch, eps)
    records = json.loads(json.dumps(anova_records(table), allow_nan=False))
    for rec, line in zip(records, format_anova(table), strict=True):
        assert rec["eps"] is None and rec["p-GG-corr"] is None
        if rec["Stratum"] == "within":
            assert rec["eps-note"] == f"the pooled within-cell covariance gave {reason}"
            # Mauchly's test is still made (it does not use eps); no corrected p is printed
            assert rec["sphericity"] is False
            assert line.endswith(f": no Greenhouse–Geisser correction ({rec['eps-note']})")
        else:
            assert rec["eps-note"] is None
        assert "Greenhouse–Geisser eps =" not in line.replace(rec["eps-note"] or "", "")
    assert format_anova(pd.DataFrame(records)) == format_anova(table)


def test_eps_at_its_bounds_is_kept(monkeypatch):
    for eps in (0.5, 1.0, 1.0 + 1e-12):
        table = _mixed_with_eps(monkeypatch, eps)
        within = table[table["Stratum"] == "within"]
        assert (within["eps"] == eps).all() and "eps-note" not in table.columns
        assert within["p-GG-corr"].notna().all()


def _rm_with_eps(monkeypatch, eps):
    import dmpmanifold.study.statistics as statistics

    real = statistics.pg.rm_anova

    def patched(*args, **kwargs):
        table = real(*args, **kwargs)
        table.loc[0, "eps"] = eps
        return table

    monkeypatch.setattr(statistics.pg, "rm_anova", patched)
    return rm_anova(table_one(), dv="err", within="source", subject="point")


def test_impossible_rm_eps_is_recorded_null_with_a_reason(monkeypatch):
    table = _rm_with_eps(monkeypatch, 1.7)
    (rec,) = anova_records(table)
    assert rec["eps"] is None and rec["p-GG-corr"] is None
    assert rec["eps-note"] == "pingouin gave Greenhouse–Geisser eps = 1.7, outside [0.5, 1]"
    (line,) = format_anova(table)
    (corrected,) = format_anova(table, corrected=True)
    # the corrected line (the task study's kernel-count test) stays uncorrected and says why
    assert corrected == f"{line.split(';')[0].split(' (')[0]} (not corrected: {rec['eps-note']})"
    assert corrected.startswith("F(2, 22) = ")
    assert "Greenhouse–Geisser eps = " not in line.replace(rec["eps-note"], "")


def test_pingouin_table_with_impossible_eps_gets_no_correction():
    # the task study prints pingouin's own two-way table: eps = 1.7 on a 2-df row is no correction
    table = pd.DataFrame({"Source": ["size"], "ddof1": [2], "ddof2": [78], "F": [26.1], "p_unc": [2.1e-9],
                          "p_GG_corr": [4.8e-8], "eps": [1.7], "sphericity": [False], "W_spher": [0.769],
                          "p_spher": [0.00688]})
    reason = "pingouin gave Greenhouse–Geisser eps = 1.7, outside [0.5, 1]"
    assert format_anova(table) == [
        "F(2, 78) = 26.1, p < 0.0001; Mauchly's test rejects sphericity (W = 0.769, p = 0.00688): "
        f"no Greenhouse–Geisser correction ({reason})"]
    assert format_anova(table, corrected=True) == [f"F(2, 78) = 26.1, p < 0.0001 (not corrected: {reason})"]
