"""Tests of dmpmanifold.study.statistics against pingouin, statsmodels and scipy."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pingouin as pg
import pytest
import statsmodels.formula.api as smf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats
from statsmodels.stats.anova import AnovaRM, anova_lm

from dmpmanifold.errors import ValidationError

# pingouin 0.7 itself triggers pandas deprecation warnings; they are not ours to fix.
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning:pingouin")
from dmpmanifold.study.statistics import (
    ANOVA_COLUMNS,
    anova_records,
    format_anova,
    mixed_anova,
    pairwise,
    rm_anova,
)

SIZES = [10, 30, 64, 125, 250, 500, 1000, 2000, 4000]  # 9 within levels, as in the paper
TOL = dict(rtol=1e-8, atol=1e-10)


def split_plot(
    seed: int,
    n: int = 10,
    *,
    between: dict[str, list[str]] | None = None,
    sizes: list[int] = SIZES,
    effect=None,
    subject_sd: float = 1.0,
    noise_sd: float = 1.0,
) -> pd.DataFrame:
    """Balanced split-plot data; the test index 0..n-1 is reused in every cell (paper)."""
    rng = np.random.default_rng(seed)
    between = between or {"method": ["kernel", "dnn"], "model": ["ballistic", "attenuated"]}
    names = list(between)
    grids = np.meshgrid(*between.values(), np.arange(n), sizes, indexing="ij")
    df = pd.DataFrame({name: g.ravel() for name, g in zip([*names, "tp", "size"], grids)})
    df["tp"] = df["tp"].astype(int)
    df["size"] = df["size"].astype(int)
    cell_keys = df[names].astype(str).agg("|".join, axis=1) + "|" + df["tp"].astype(str)
    subj_effect = pd.Series(rng.normal(0.0, subject_sd, cell_keys.nunique()), cell_keys.unique())
    df["err"] = subj_effect[cell_keys].to_numpy() + rng.normal(0.0, noise_sd, len(df))
    if effect is not None:
        df["err"] += effect(df)
    return df


def with_unique_ids(df: pd.DataFrame, between: list[str], subject: str = "tp") -> pd.DataFrame:
    """Same data with subject ids unique across cells (what pingouin requires)."""
    out = df.copy()
    out["sid"] = out[between].astype(str).agg("|".join, axis=1) + "|" + out[subject].astype(str)
    out["cell"] = out[between].astype(str).agg("|".join, axis=1)
    return out


def row(table: pd.DataFrame, source: str) -> pd.Series:
    match = table[table["Source"] == source]
    assert len(match) == 1, f"{source!r} not in {list(table['Source'])}"
    return match.iloc[0]


# --------------------------------------------------------------------------------------
# cross-checks
# --------------------------------------------------------------------------------------


def test_one_between_factor_equals_pingouin_mixed_anova():
    df = split_plot(
        3,
        n=8,
        between={"model": ["ballistic", "attenuated"]},
        effect=lambda d: 0.4 * (d["model"] == "attenuated") - 0.05 * np.log(d["size"]),
    )
    df = with_unique_ids(df, ["model"])
    ours = mixed_anova(df, dv="err", within="size", between="model", subject="sid")
    ref = pg.mixed_anova(df, dv="err", within="size", between="model", subject="sid",
                         correction=True)
    assert list(ours["Source"]) == ["model", "size", "size * model"]
    for mine, theirs in zip(["model", "size", "size * model"], ["model", "size", "Interaction"]):
        a, b = row(ours, mine), row(ref, theirs)
        np.testing.assert_allclose(a["SS"], b["SS"], **TOL)
        assert (a["DF"], a["DF_error"]) == (b["DF1"], b["DF2"])
        np.testing.assert_allclose(a["F"], b["F"], **TOL)
        np.testing.assert_allclose(a["p-unc"], b["p_unc"], **TOL)
        np.testing.assert_allclose(a["np2"], b["np2"], **TOL)
        if mine != "model":
            np.testing.assert_allclose(a["eps"], b["eps"], **TOL)
            np.testing.assert_allclose(a["p-GG-corr"], b["p_GG_corr"], **TOL)


def paper_like(seed: int, n: int = 12) -> pd.DataFrame:
    def effect(d):
        attenuated = (d["model"] == "attenuated").to_numpy()
        dnn = (d["method"] == "dnn").to_numpy()
        logsize = np.log(d["size"].to_numpy())
        # Errors fall with size, faster for the DNN; the attenuated model is harder.
        return 0.8 * attenuated + 0.3 * dnn - 0.15 * logsize - 0.1 * dnn * logsize * attenuated

    return split_plot(seed, n=n, effect=effect)


def test_two_between_between_stratum_equals_two_way_anova_on_subject_means():
    df = paper_like(5)
    ours = mixed_anova(df, dv="err", within="size", between=["method", "model"], subject="tp")
    # Each subject mean stands for len(SIZES) observations, so every between SS (effects
    # and subjects-within-cells error) is len(SIZES) times the SS of the ANOVA on subject
    # means, with the same DF: F and p are identical.
    means = df.groupby(["method", "model", "tp"], as_index=False)["err"].mean()
    fit = smf.ols("err ~ C(method) * C(model)", data=means).fit()
    ref = anova_lm(fit, typ=2)
    w = len(SIZES)
    for mine, theirs in [("method", "C(method)"), ("model", "C(model)"),
                         ("method * model", "C(method):C(model)")]:
        a, b = row(ours, mine), ref.loc[theirs]
        np.testing.assert_allclose(a["SS"], w * b["sum_sq"], **TOL)
        np.testing.assert_allclose(a["F"], b["F"], **TOL)
        np.testing.assert_allclose(a["p-unc"], b["PR(>F)"], **TOL)
        assert a["DF"] == b["df"] and a["DF_error"] == ref.loc["Residual", "df"]
        np.testing.assert_allclose(a["MS_error"] * a["DF_error"],
                                   w * ref.loc["Residual", "sum_sq"], **TOL)
    # pingouin's two-way ANOVA agrees as well.
    pref = pg.anova(data=means, dv="err", between=["method", "model"], detailed=True)
    np.testing.assert_allclose(row(ours, "method * model")["F"],
                               pref.loc[pref["Source"] == "method * model", "F"].item(), **TOL)


def test_two_between_within_stratum_equals_pingouin_with_combined_between_factor():
    df = with_unique_ids(paper_like(6), ["method", "model"])
    ours = mixed_anova(df, dv="err", within="size", between=["method", "model"], subject="tp")
    ref = pg.mixed_anova(df, dv="err", within="size", between="cell", subject="sid",
                         correction=True)
    a, b = row(ours, "size"), row(ref, "size")
    np.testing.assert_allclose([a["SS"], a["F"], a["p-unc"], a["eps"], a["p-GG-corr"]],
                               [b["SS"], b["F"], b["p_unc"], b["eps"], b["p_GG_corr"]], **TOL)
    assert (a["DF"], a["DF_error"]) == (b["DF1"], b["DF2"]) == (8, 8 * 4 * 11)
    # The 3-df cell factor and its interaction with size split into A, B, AxB parts.
    within_inter = ours[ours["Source"].isin(["size * method", "size * model",
                                             "size * method * model"])]
    inter = row(ref, "Interaction")
    np.testing.assert_allclose(within_inter["SS"].sum(), inter["SS"], **TOL)
    assert within_inter["DF"].sum() == inter["DF1"]
    between = ours[ours["Stratum"] == "between"]
    np.testing.assert_allclose(between["SS"].sum(), row(ref, "cell")["SS"], **TOL)
    np.testing.assert_allclose(a["MS_error"], inter["MS"] / inter["F"], **TOL)


def test_subject_ids_nested_in_cells():
    df = paper_like(7)
    reused = mixed_anova(df, dv="err", within="size", between=["method", "model"], subject="tp")
    unique = mixed_anova(with_unique_ids(df, ["method", "model"]), dv="err", within="size",
                         between=["method", "model"], subject="sid")
    pd.testing.assert_frame_equal(reused, unique, rtol=1e-12)
    shuffled = df.sample(frac=1.0, random_state=0).reset_index(drop=True)
    pd.testing.assert_frame_equal(
        mixed_anova(shuffled, dv="err", within="size", between=["method", "model"],
                    subject="tp"),
        reused, rtol=1e-10,
    )


def test_three_between_factors_partition_and_statsmodels():
    between = {"a": ["x", "y"], "b": ["p", "q", "r"], "c": ["u", "v"]}
    df = split_plot(8, n=4, between=between, sizes=[1, 2, 3],
                    effect=lambda d: 0.5 * (d["b"] == "q") * (d["size"] == 2))
    table = mixed_anova(df, dv="err", within="size", between=["a", "b", "c"], subject="tp")
    assert list(table["Source"]) == [
        "a", "b", "c", "a * b", "a * c", "b * c", "a * b * c",
        "size", "size * a", "size * b", "size * c",
        "size * a * b", "size * a * c", "size * b * c", "size * a * b * c",
    ]
    # Effects plus the two error terms account for the whole variation.
    total = ((df["err"] - df["err"].mean()) ** 2).sum()
    errors = (table.drop_duplicates("Stratum")["MS_error"]
              * table.drop_duplicates("Stratum")["DF_error"]).sum()
    np.testing.assert_allclose(table["SS"].sum() + errors, total, **TOL)
    assert table["DF"].sum() + table.drop_duplicates("Stratum")["DF_error"].sum() == len(df) - 1
    means = df.groupby(["a", "b", "c", "tp"], as_index=False)["err"].mean()
    ref = anova_lm(smf.ols("err ~ C(a) * C(b) * C(c)", data=means).fit(), typ=2)
    np.testing.assert_allclose(row(table, "a * b * c")["F"], ref.loc["C(a):C(b):C(c)", "F"],
                               **TOL)
    np.testing.assert_allclose(row(table, "b")["p-unc"], ref.loc["C(b)", "PR(>F)"], **TOL)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 5),
    w=st.integers(2, 4),
    scale=st.floats(0.01, 100.0),
    shift=st.floats(-1e3, 1e3),
)
def test_affine_invariance_and_partition(seed, n, w, scale, shift):
    df = split_plot(seed, n=n, sizes=list(range(w)))
    base = mixed_anova(df, dv="err", within="size", between=["method", "model"], subject="tp")
    moved = df.assign(err=df["err"] * scale + shift)
    other = mixed_anova(moved, dv="err", within="size", between=["method", "model"],
                        subject="tp")
    np.testing.assert_allclose(other["F"], base["F"], rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(other["SS"], base["SS"] * scale**2, rtol=1e-6, atol=1e-9)
    total = ((df["err"] - df["err"].mean()) ** 2).sum()
    strata = base.drop_duplicates("Stratum")
    np.testing.assert_allclose(base["SS"].sum() + (strata["MS_error"] * strata["DF_error"]).sum(),
                               total, rtol=1e-9)
    eps = base["eps"].dropna()
    assert ((eps >= 1 / (w - 1) - 1e-12) & (eps <= 1 + 1e-12)).all()


# --------------------------------------------------------------------------------------
# known effects
# --------------------------------------------------------------------------------------


def test_strong_between_effect_detected_and_null_not():
    df = split_plot(11, n=12, effect=lambda d: 2.0 * (d["model"] == "attenuated"))
    table = mixed_anova(df, dv="err", within="size", between=["method", "model"], subject="tp")
    assert row(table, "model")["p-unc"] < 1e-6
    # No other effect was planted; with this seed none is significant.
    others = table[table["Source"] != "model"]
    assert (others["p-unc"] > 0.01).all(), others[["Source", "p-unc"]]


def test_null_p_values_are_uniform():
    # Under H0 p must be U(0, 1): checks the DF and error terms, not just the SS.
    ps = []
    for seed in range(120):
        df = split_plot(1000 + seed, n=3, sizes=[0, 1, 2])
        t = mixed_anova(df, dv="err", within="size", between=["method", "model"],
                        subject="tp", correction=False)
        ps.append(t.set_index("Source")["p-unc"])
    ps = pd.DataFrame(ps)
    for source in ["model", "method * model", "size", "size * method * model"]:
        assert stats.kstest(ps[source], "uniform").pvalue > 0.001, source


def test_planted_interactions_detected():
    def two_way(d):  # DNN improves with size, kernel does not
        return 0.4 * (d["method"] == "dnn") * np.log(d["size"] / 10)

    table = mixed_anova(split_plot(12, n=12, effect=two_way), dv="err", within="size",
                        between=["method", "model"], subject="tp")
    assert row(table, "size * method")["p-unc"] < 1e-6
    assert row(table, "size * model")["p-unc"] > 0.01

    def three_way(d):  # only the DNN on the attenuated model benefits from size
        cell = (d["method"] == "dnn") & (d["model"] == "attenuated")
        return 0.8 * cell * np.log(d["size"] / 10)

    table = mixed_anova(split_plot(13, n=12, effect=three_way), dv="err", within="size",
                        between=["method", "model"], subject="tp")
    assert row(table, "size * method * model")["p-unc"] < 1e-6
    assert row(table, "size * method * model")["p-GG-corr"] < 1e-6


def test_output_columns_and_types():
    table = mixed_anova(paper_like(1), dv="err", within="size", between=["method", "model"],
                        subject="tp")
    assert tuple(table.columns) == (*ANOVA_COLUMNS, "eps", "p-GG-corr", "sphericity", "W-spher",
                                    "p-spher")
    assert table["DF"].dtype.kind == "i" and table["DF_error"].dtype.kind == "i"
    assert table.loc[table["Stratum"] == "between", "eps"].isna().all()
    no_corr = mixed_anova(paper_like(1), dv="err", within="size", between=["method", "model"],
                          subject="tp", correction=False)
    assert tuple(no_corr.columns) == ANOVA_COLUMNS
    two = split_plot(2, n=4, sizes=[1, 2])
    two_table = mixed_anova(two, dv="err", within="size", between=["method", "model"],
                            subject="tp")
    within = two_table[two_table["Stratum"] == "within"]
    assert (within["eps"] == 1.0).all()
    np.testing.assert_allclose(within["p-GG-corr"], within["p-unc"])


def test_zero_error_variance_gives_infinite_f():
    df = split_plot(0, n=3, sizes=[1, 2, 3])
    df["err"] = 1.0 * (df["model"] == "attenuated")
    table = mixed_anova(df, dv="err", within="size", between=["method", "model"],
                        subject="tp", correction=False)
    assert math.isinf(row(table, "model")["F"]) and row(table, "model")["p-unc"] == 0.0
    assert math.isnan(row(table, "method")["F"])


# --------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------


def call(df, **kw):
    args = dict(dv="err", within="size", between=["method", "model"], subject="tp")
    args.update(kw)
    return mixed_anova(df, **args)


def test_unequal_cell_names_the_cell():
    df = paper_like(2)
    df = df[~((df["method"] == "dnn") & (df["model"] == "ballistic") & (df["tp"] == 3))]
    with pytest.raises(ValidationError, match=r"method='dnn', model='ballistic'.*11 subject"):
        call(df)


def test_empty_cell_names_the_cell():
    df = paper_like(2)
    df = df[~((df["method"] == "kernel") & (df["model"] == "attenuated"))]
    with pytest.raises(ValidationError, match=r"method='kernel', model='attenuated' has no"):
        call(df)


def test_incomplete_subject_names_subject_and_level():
    df = paper_like(2)
    df = df.drop(df.index[(df["method"] == "dnn") & (df["model"] == "attenuated")
                          & (df["tp"] == 5) & (df["size"] == 500)])
    with pytest.raises(ValidationError, match=r"tp=5.*size=\[500\]"):
        call(df)


def test_duplicate_observation_rejected():
    df = paper_like(2)
    df = pd.concat([df, df.iloc[[0]]], ignore_index=True)
    with pytest.raises(ValidationError, match="more than one observation"):
        call(df)


@pytest.mark.parametrize("column", ["err", "method", "tp", "size"])
def test_missing_values_name_the_column(column):
    df = paper_like(2)
    df[column] = df[column].astype(object)
    df.loc[4, column] = None
    with pytest.raises(ValidationError, match=f"column '{column}' has 1 missing"):
        call(df)


def test_non_finite_dv_rejected():
    df = paper_like(2)
    df.loc[0, "err"] = np.inf
    with pytest.raises(ValidationError, match="non-finite"):
        call(df)


@pytest.mark.parametrize("bad", [lambda s: s.astype(str), lambda s: s > 0])
def test_non_numeric_dv_rejected(bad):
    df = paper_like(2)
    df["err"] = bad(df["err"])
    with pytest.raises(ValidationError, match="dv column 'err' must be numeric"):
        call(df)


@pytest.mark.parametrize("factor", ["method", "size"])
def test_single_level_factor_named(factor):
    df = paper_like(2)
    df = df[df[factor] == df[factor].iloc[0]]
    with pytest.raises(ValidationError, match=f"factor '{factor}' has 1 level"):
        call(df)


def test_other_bad_arguments():
    df = paper_like(2)
    with pytest.raises(ValidationError, match="not in the data frame"):
        call(df, between=["method", "nope"])
    with pytest.raises(ValidationError, match="more than one role"):
        call(df, between=["method", "size"])
    with pytest.raises(ValidationError, match="at least one"):
        call(df, between=[])
    with pytest.raises(ValidationError, match="DataFrame"):
        call(df.to_dict())
    one = df[df["tp"] == 0]
    with pytest.raises(ValidationError, match="single subject"):
        call(one)


# --------------------------------------------------------------------------------------
# repeated-measures ANOVA and pairwise comparisons (Table I design)
# --------------------------------------------------------------------------------------


def table_one(seed: int = 21, n: int = 12) -> pd.DataFrame:
    """12 physical test points x 3 training sources; physical much worse (as Table I)."""
    rng = np.random.default_rng(seed)
    means = {"physical": 4.0, "ballistic": 0.5, "attenuated": 2.4}
    point = rng.normal(0, 0.5, n)
    return pd.DataFrame(
        [
            {"point": i, "source": s, "err": m + point[i] + rng.normal(0, 0.6)}
            for i in range(n)
            for s, m in means.items()
        ]
    )


def test_rm_anova_matches_statsmodels_anovarm_and_pingouin():
    df = table_one()
    table = rm_anova(df, dv="err", within="source", subject="point")
    assert tuple(table.columns) == (*ANOVA_COLUMNS, "eps", "p-GG-corr", "sphericity",
                                    "W-spher", "p-spher")
    r = table.iloc[0]
    ref = AnovaRM(df, depvar="err", subject="point", within=["source"]).fit().anova_table
    np.testing.assert_allclose(r["F"], ref.loc["source", "F Value"], **TOL)
    np.testing.assert_allclose(r["p-unc"], ref.loc["source", "Pr > F"], **TOL)
    assert (r["DF"], r["DF_error"]) == (2, 22) == (ref.loc["source", "Num DF"],
                                                   ref.loc["source", "Den DF"])
    assert r["p-unc"] < 1e-6
    np.testing.assert_allclose(r["np2"], r["SS"] / (r["SS"] + r["MS_error"] * r["DF_error"]),
                               **TOL)
    wide = df.pivot(index="point", columns="source", values="err")
    np.testing.assert_allclose(r["eps"], pg.epsilon(wide), **TOL)
    np.testing.assert_allclose(r["p-GG-corr"],
                               stats.f.sf(r["F"], 2 * r["eps"], 22 * r["eps"]), **TOL)
    # Mauchly's test as pingouin computes it, on the same wide table
    spher = pg.sphericity(wide)
    np.testing.assert_allclose([r["W-spher"], r["p-spher"]], [spher.W, spher.pval], **TOL)
    assert bool(r["sphericity"]) == bool(spher.spher)


def test_rm_anova_two_levels_and_null():
    df = table_one()
    two = rm_anova(df[df["source"] != "physical"], dv="err", within="source", subject="point")
    assert two.iloc[0]["eps"] == 1.0 and math.isnan(two.iloc[0]["W-spher"])
    null = table_one(seed=5).assign(err=lambda d: np.random.default_rng(5).normal(size=len(d)))
    assert rm_anova(null, dv="err", within="source", subject="point").iloc[0]["p-unc"] > 0.01


def test_rm_anova_rejects_incomplete_subject():
    df = table_one().iloc[1:]  # point 0 loses its "physical" value
    with pytest.raises(ValidationError, match=r"point=0.*'physical'"):
        rm_anova(df, dv="err", within="source", subject="point")
    with pytest.raises(ValidationError, match="single column"):
        rm_anova(table_one(), dv="err", within=["source"], subject="point")


def test_pairwise_matches_scipy_paired_t_with_bonferroni():
    df = table_one()
    res = pairwise(df, dv="err", within="source", subject="point")
    assert len(res) == 3 and set(res["p-adjust"]) == {"bonf"}
    wide = df.pivot(index="point", columns="source", values="err")
    for _, r in res.iterrows():
        t, p = stats.ttest_rel(wide[r["A"]], wide[r["B"]])
        np.testing.assert_allclose([r["T"], r["p-unc"], r["p-corr"]],
                                   [t, p, min(1.0, 3 * p)], **TOL)
        assert r["Contrast"] == f"{r['A']}-{r['B']}" and r["dof"] == 11
        np.testing.assert_allclose(r["mean(A)"], wide[r["A"]].mean(), **TOL)
    phys = res[(res["A"] == "physical") | (res["B"] == "physical")]
    assert (phys["p-corr"] < 1e-3).all()
    single = pairwise(df[df["source"] != "physical"], dv="err", within="source",
                      subject="point", padjust="holm")
    assert len(single) == 1 and single["p-corr"].item() == single["p-unc"].item()
    with pytest.raises(ValidationError, match="padjust"):
        pairwise(df, dv="err", within="source", subject="point", padjust="bonferroni")


# --------------------------------------------------------------------------------------
# reporting
# --------------------------------------------------------------------------------------


def fake_table() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "Source": ["size", "model", "method", "size * method * model", "x", "y"],
            "DF": [1, 1, 1, 8, 2, 3],
            "DF_error": [496, 4340, 4340, 4340, 20, 30],
            "F": [147.24, 578.0, 533.0, 2.9, 10.7, 0.4321],
            "p-unc": [1e-12, 5e-4, 0.0099, 0.03, 0.2345, float("nan")],
            "eps": [float("nan"), float("nan"), float("nan"), 0.5, 0.5, float("nan")],
            "p-GG-corr": [float("nan"), float("nan"), float("nan"), 0.06, 0.3, float("nan")],
        }
    )


def test_format_anova_paper_style():
    assert format_anova(fake_table()) == [
        "F(1, 496) = 147.2, p < 0.0001",
        "F(1, 4340) = 578.0, p = 0.000500",
        "F(1, 4340) = 533.0, p = 0.00990",
        "F(8, 4340) = 2.90, p = 0.0300",
        "F(2, 20) = 10.7, p = 0.234",
        "F(3, 30) = 0.43, p = n/a",
    ]
    corrected = format_anova(fake_table(), corrected=True, label=True)
    assert corrected[0] == "size: F(1, 496) = 147.2, p < 0.0001"
    assert corrected[3] == "size * method * model: F(4, 2170) = 2.90, p = 0.0600"
    assert corrected[4] == "x: F(1, 10) = 10.7, p = 0.300"


def test_format_anova_on_real_tables_and_pingouin_names():
    t = mixed_anova(paper_like(3), dv="err", within="size", between=["method", "model"],
                    subject="tp")
    lines = format_anova(t)
    assert len(lines) == len(t) and lines[3].startswith("F(8, 352) = ")
    pg_table = pg.mixed_anova(with_unique_ids(paper_like(3), ["method", "model"]), dv="err",
                              within="size", between="cell", subject="sid")
    assert format_anova(pg_table)[1] == lines[3]
    assert format_anova(rm_anova(table_one(), dv="err", within="source",
                                 subject="point"))[0].startswith("F(2, 22) = ")
    with pytest.raises(ValidationError, match="DF_error"):
        format_anova(pd.DataFrame({"F": [1.0]}))


def test_anova_records_json_safe():
    t = mixed_anova(paper_like(3), dv="err", within="size", between=["method", "model"],
                    subject="tp")
    records = anova_records(t)
    text = json.dumps(records, allow_nan=False)
    back = json.loads(text)
    assert len(back) == len(t) and back[0]["eps"] is None
    assert isinstance(back[0]["DF"], int) and isinstance(back[3]["eps"], float)
    np.testing.assert_allclose(back[3]["F"], t["F"].iloc[3])
    inf_table = pd.DataFrame({"F": [np.inf], "ok": [np.bool_(True)], "n": [np.int64(3)]})
    assert anova_records(inf_table) == [{"F": None, "ok": True, "n": 3}]
    json.dumps(anova_records(rm_anova(table_one(), dv="err", within="source",
                                      subject="point")), allow_nan=False)
    json.dumps(anova_records(pairwise(table_one(), dv="err", within="source",
                                      subject="point")), allow_nan=False)
