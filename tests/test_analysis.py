"""Tests of the pre-learning manifold analysis (dmpmanifold.analysis) on data with known answers."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpmanifold.tasks.throw.columns import MAP_INPUTS, MAP_OUTPUTS, PARAMETER_COLUMNS
from dmpmanifold.analysis import analyze, minimum_rows, save_analysis
from dmpmanifold.analysis import figures
from dmpmanifold.analysis.manifold import _uniformity
from dmpmanifold.cli import analyze as cli_analyze
from dmpmanifold.errors import ValidationError


# --------------------------------------------------------------------------------------------
# synthetic data sets
# --------------------------------------------------------------------------------------------

THROW_ROLES = dict(columns=PARAMETER_COLUMNS, outputs=MAP_OUTPUTS, inputs=MAP_INPUTS)

def curved_sheet(n: int = 800, span: int = 3, seed: int = 2) -> pd.DataFrame:
    """A 2-D sheet bent through 3/4 of a cylinder, linearly spread over 5 columns.

    Its linear span is ``span`` (3, or 4 with a second bend across the sheet), its intrinsic
    dimension 2.
    """
    rng = np.random.default_rng(seed)
    t, u = rng.uniform(0.0, 1.0, (2, n))
    theta = 1.5 * np.pi * t
    coords = [np.cos(theta), np.sin(theta), 1.5 * u]
    if span == 4:
        coords.append(0.6 * np.sin(2 * np.pi * u))
    x = np.column_stack(coords) @ rng.normal(size=(span, 5))  # (n, 5), rank = span
    return pd.DataFrame(x, columns=["a", "b", "c", "d", "e"])


def block_table(n: int = 600, seed: int = 4) -> pd.DataFrame:
    """Two independent blocks of three strongly correlated columns and one independent column.

    The blocks have the same strength, so PCA's first two eigenvalues are nearly equal and
    its components mix the blocks arbitrarily: the grouping must not depend on that.
    """
    rng = np.random.default_rng(seed)
    za, zb, zc = rng.normal(size=(3, n))
    noise = rng.normal(scale=0.3, size=(6, n))
    return pd.DataFrame(
        {
            "a1": za + noise[0], "a2": 2.0 * za + noise[1], "a3": -za + noise[2],
            "b1": zb + noise[3], "b2": zb + noise[4], "b3": 3.0 - zb + noise[5],
            "c": zc,
        }
    )


def throw_table(n: int = 1000, seed: int = 5) -> pd.DataFrame:
    """Shaped like the paper's data: meta (R, beta, h) uniform in its box -> task (r, alpha).

    A toy throw: the release speed grows with R, the flight lengthens with sqrt(h), so
    r = R * f(h) plus a speed term; alpha follows beta with a small height-dependent twist.
    """
    rng = np.random.default_rng(seed)
    big_r = rng.uniform(0.5, 0.7, n)
    beta = rng.uniform(-45.0, 45.0, n)
    h = rng.uniform(0.4, 1.4, n)
    speed = 0.2 + 1.5 * (big_r - 0.5)  # m/s
    r = big_r * (1.0 + 0.3 * np.sqrt(h)) + speed * np.sqrt(2.0 * h / 9.81)
    alpha = beta + 3.0 * (h - 0.9) * np.sin(np.radians(beta)) + 0.5 * (h - 0.9)
    return pd.DataFrame({"R_m": big_r, "beta_deg": beta, "h_m": h, "r_m": r, "alpha_deg": alpha})


@pytest.fixture(scope="module")
def throw_result():
    return analyze(throw_table(), **THROW_ROLES)


# --------------------------------------------------------------------------------------------
# dimensions
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("span", [3, 4])
def test_curved_sheet_is_two_dimensional_and_pca_bounded_by_span(span):
    res = analyze(curved_sheet(span=span))
    assert 2 <= res.n_components_95 <= span
    assert res.n_components_99 <= span
    assert res.intrinsic_dimension == 2
    assert res.local_dimension_fractions().get(2, 0.0) > 0.6
    # the paper's rule: LLE gets as many components as PCA needed for 95 %
    assert res.lle_n_components == res.n_components_95
    assert res.lle_embedding.shape == (800, res.n_components_95)
    # a rank-`span` table has (numerically) nothing beyond its span
    assert res.cumulative_variance_ratio[span - 1] == pytest.approx(1.0, abs=1e-9)


def test_full_dimensional_cloud_is_not_reported_low_dimensional():
    rng = np.random.default_rng(0)
    res = analyze(pd.DataFrame(rng.uniform(size=(600, 5)), columns=list("pqrst")))
    assert res.n_components_95 == 5
    # local PCA on 13 points reads a 5-D cloud as 4-5 (biased low near D), never 2
    assert res.intrinsic_dimension >= 4


def test_throw_table_dimensions(throw_result):
    res = throw_result
    # three free meta parameters: a 3-D manifold in 5 columns
    assert res.intrinsic_dimension == 3
    assert res.n_components_95 == 3
    assert res.columns == ("R_m", "beta_deg", "h_m", "r_m", "alpha_deg")


# --------------------------------------------------------------------------------------------
# grouping and equations
# --------------------------------------------------------------------------------------------
def test_block_structure_is_grouped_despite_nearly_equal_eigenvalues():
    res = analyze(block_table())
    ratio = res.explained_variance_ratio
    assert abs(ratio[0] - ratio[1]) < 0.05  # the degenerate case the grouping must survive
    assert {frozenset(g) for g in res.groups} == {
        frozenset({"a1", "a2", "a3"}),
        frozenset({"b1", "b2", "b3"}),
        frozenset({"c"}),
    }
    i, j = res.columns.index("a1"), res.columns.index("b1")
    assert res.coupling[i, j] < 0.2
    assert res.coupling[i, res.columns.index("a3")] > 0.9
    # no R_m/beta_deg/... columns: no default equations
    assert res.equations == {}


def test_block_equations_with_chosen_roles():
    res = analyze(block_table(), outputs="a1,b1", inputs=["a2", "b3", "c"])
    # each output takes its block's input, and the unclaimed input c enters both
    assert res.equations == {"a1": ["a2", "c"], "b1": ["b3", "c"]}
    assert res.equation_details["a1"]["omitted"] == ["b3"]
    assert res.equation_details["b1"]["shared"] == ["c"]


def test_throw_table_gives_the_papers_equations(throw_result):
    res = throw_result
    assert [list(g) for g in res.groups] == [["R_m", "r_m"], ["beta_deg", "alpha_deg"], ["h_m"]]
    assert res.equations == {"R_m": ["r_m", "h_m"], "beta_deg": ["alpha_deg", "h_m"]}
    det = res.equation_details["R_m"]
    assert det["primary"] == ["r_m"] and det["shared"] == ["h_m"] and det["omitted"] == ["alpha_deg"]
    assert det["coupling"]["r_m"] > 0.8 > det["coupling"]["alpha_deg"]
    # the kernel map's form: indices into its input columns, one list per output
    assert res.input_groups(["r_m", "alpha_deg", "h_m"]) == [[0, 2], [1, 2]]
    with pytest.raises(ValidationError, match="needs input"):
        res.input_groups(["r_m", "alpha_deg"])
    with pytest.raises(ValidationError, match="no suggested equation"):
        res.input_groups(output_columns=["h_m"])


def test_throw_table_of_paper_size_gives_same_equations():
    res = analyze(throw_table(n=125, seed=11), **THROW_ROLES)
    assert res.equations == {"R_m": ["r_m", "h_m"], "beta_deg": ["alpha_deg", "h_m"]}


def test_output_without_grouped_input_gets_most_coupled_one():
    df = throw_table(n=400)
    res = analyze(df, outputs=["R_m", "beta_deg", "h_m"], inputs=["r_m", "alpha_deg"], coupling_threshold=0.95)
    assert ("h_m",) in res.groups and ("R_m",) in res.groups  # R-r coupling (~0.9) is below 0.95
    for out in ("R_m", "h_m"):
        det = res.equation_details[out]
        assert det["primary"] == ["r_m"] and "most coupled" in det["note"]
        assert res.equations[out][0] == "r_m"
    assert res.equations["beta_deg"][0] == "alpha_deg"
    # independent columns: nothing groups, every input is shared, the closest comes first
    rng = np.random.default_rng(8)
    ind = pd.DataFrame(rng.normal(size=(300, 3)), columns=["y", "x1", "x2"])
    res2 = analyze(ind, outputs=["y"], inputs=["x1", "x2"])
    assert all(len(g) == 1 for g in res2.groups)
    assert set(res2.equations["y"]) == {"x1", "x2"}
    cpl = res2.equation_details["y"]["coupling"]
    assert res2.equations["y"][0] == max(cpl, key=cpl.get)


# --------------------------------------------------------------------------------------------
# numbers: PCA, standardisation, dispersion, determinism
# --------------------------------------------------------------------------------------------
def test_pca_numbers_are_consistent(throw_result):
    res = throw_result
    assert res.explained_variance_ratio.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(res.cumulative_variance_ratio, np.cumsum(res.explained_variance_ratio), atol=1e-12)
    cum = res.cumulative_variance_ratio
    assert cum[res.n_components_95 - 1] >= 0.95 and (res.n_components_95 == 1 or cum[res.n_components_95 - 2] < 0.95)
    assert cum[res.n_components_99 - 1] >= 0.99 and res.n_components_99 >= res.n_components_95
    np.testing.assert_allclose(res.loadings @ res.loadings.T, np.eye(5), atol=1e-10)  # orthonormal
    # sign convention: each component's largest weight is positive
    assert np.all(res.loadings[np.arange(5), np.argmax(np.abs(res.loadings), axis=1)] > 0)
    # scores are the standardised data in principal coordinates
    z = (res.values - res.mean) / res.scale
    np.testing.assert_allclose(res.pca_scores, z @ res.loadings.T, atol=1e-10)
    np.testing.assert_allclose(res.pca_scores.var(axis=0, ddof=1), res.explained_variance, rtol=1e-8)
    assert np.all((res.communality >= 0) & (res.communality <= 1 + 1e-12))
    np.testing.assert_allclose(np.diag(res.coupling), 1.0)
    np.testing.assert_allclose(res.coupling, res.coupling.T)


def test_analysis_is_invariant_to_units_and_offsets():
    df = throw_table(n=400)
    scaled = df.assign(R_m=df.R_m * 1000.0 + 7.0, beta_deg=np.radians(df.beta_deg))
    a, b = analyze(df), analyze(scaled)
    np.testing.assert_allclose(a.explained_variance_ratio, b.explained_variance_ratio, atol=1e-10)
    np.testing.assert_allclose(a.loadings, b.loadings, atol=1e-8)
    assert a.groups == b.groups and a.equations == b.equations


def test_same_seed_same_numbers_and_results_are_read_only():
    df = curved_sheet(n=500)
    a, b = analyze(df, random_state=3), analyze(df, random_state=3)
    assert json.dumps(a.to_dict()) == json.dumps(b.to_dict())
    np.testing.assert_array_equal(a.lle_embedding, b.lle_embedding)
    np.testing.assert_array_equal(a.lle_plot_embedding, b.lle_plot_embedding)
    with pytest.raises(ValueError):
        a.lle_embedding[0, 0] = 1.0
    assert "n_components_95=" in repr(a) and len(repr(a)) < 400


def test_uniformity_scores_read_as_documented():
    rng = np.random.default_rng(1)
    assert _uniformity(rng.uniform(size=2000), 10) > 0.99
    bell = _uniformity(rng.normal(size=2000), 10)
    assert 0.7 < bell < 0.95
    # most points crowded at one end, a few spread out: far less uniform
    crowded = np.concatenate([rng.normal(0, 0.02, 1900), rng.uniform(0, 1, 100)])
    assert _uniformity(crowded, 10) < 0.5
    assert _uniformity(np.full(50, 3.0), 10) == 0.0


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=200), st.integers(2, 30))
def test_uniformity_is_between_zero_and_one(values, bins):
    u = _uniformity(np.asarray(values), bins)
    assert 0.0 <= u <= 1.0 + 1e-12


def test_dispersion_of_a_crowded_manifold_is_lower():
    rng = np.random.default_rng(6)
    n = 600
    even = rng.uniform(0, 1, (n, 2))
    crowded = np.column_stack([rng.beta(0.4, 4.0, n), rng.beta(0.4, 4.0, n)])  # piled up near 0
    make = lambda p: pd.DataFrame({"p": p[:, 0], "q": p[:, 1], "s": p[:, 0] + p[:, 1] ** 2})
    a, b = analyze(make(even)), analyze(make(crowded))
    assert b.pca_dispersion.mean_uniformity < a.pca_dispersion.mean_uniformity - 0.1
    assert b.lle_dispersion.mean_uniformity < a.lle_dispersion.mean_uniformity
    c = a.complexity()
    assert c["pca_mean_uniformity"] == pytest.approx(a.pca_dispersion.mean_uniformity)
    assert len(a.pca_dispersion.axes) == a.n_components_95
    assert len(a.lle_dispersion.axes) == a.lle_n_components


def test_lle_dimension_and_plot_embedding():
    df = curved_sheet(n=400)
    res = analyze(df, n_components_lle=2)
    assert res.lle_embedding.shape == (400, 2)
    assert res.lle_plot_is_extra and res.lle_plot_embedding.shape == (400, 3)
    assert res.settings["n_components_lle"] == 2
    res4 = analyze(df, n_components_lle=4)
    assert not res4.lle_plot_is_extra
    np.testing.assert_array_equal(res4.lle_plot_embedding, res4.lle_embedding[:, :3])


def test_default_columns_and_numeric_fallback():
    df = throw_table(n=200).assign(note="x", release_time_s=0.5 + np.arange(200) * 1e-3)
    # the analysis knows no task: every numeric column by default, the throw's roles when given
    assert analyze(df).columns == ("R_m", "beta_deg", "h_m", "r_m", "alpha_deg", "release_time_s")
    assert analyze(df).equations == {}
    assert analyze(df, **THROW_ROLES).columns == ("R_m", "beta_deg", "h_m", "r_m", "alpha_deg")
    generic = block_table(n=200).assign(name="k")
    assert analyze(generic).columns == ("a1", "a2", "a3", "b1", "b2", "b3", "c")
    assert analyze(df, columns="R_m, r_m ,h_m").columns == ("R_m", "r_m", "h_m")


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "change, kwargs, message",
    [
        (lambda d: d.head(12), {}, "too few rows"),
        (lambda d: d.assign(h_m=0.9), {}, "h_m is constant"),
        (lambda d: d.assign(r_m=d.r_m.where(d.index != 7)), {}, "r_m has 1 NaN"),
        (lambda d: d.assign(r_m=d.r_m.replace(d.r_m.iloc[3], np.inf)), {}, "r_m has 1 NaN or infinite"),
        (lambda d: d.assign(beta_deg=d.beta_deg.astype(str)), {"columns": list(PARAMETER_COLUMNS)}, "beta_deg is not numeric"),
        (lambda d: d.assign(r_m=d.r_m.astype(object).where(d.index != 4, "abc")), {"columns": list(PARAMETER_COLUMNS)},
         r"r_m is not numeric \(dtype object\): 'abc' at data row 5 \(the 5th after the header\)"),
        (lambda d: d, {"columns": ["R_m", "zeta"]}, "unknown column"),
        (lambda d: d, {"columns": ["R_m", "R_m"]}, "more than once"),
        (lambda d: d, {"columns": ["R_m"]}, "at least 2"),
        (lambda d: d, {"outputs": ["R_m", "q"]}, "not among the analysed columns"),
        (lambda d: d, {"outputs": ["R_m"], "inputs": ["R_m", "r_m"]}, "both an output and an input"),
        (lambda d: d, {"n_components_lle": 6}, "exceeds the number of columns"),
        (lambda d: d, {"lle_neighbors": 3}, "must exceed the LLE dimension"),
        (lambda d: d, {"lle_neighbors": 1.5}, "lle_neighbors"),
        (lambda d: d, {"random_state": -1}, "random_state"),
        (lambda d: d, {"coupling_threshold": 1.0}, "coupling_threshold"),
    ],
)
def test_bad_input_names_the_problem(change, kwargs, message):
    df = change(throw_table(n=100))
    with pytest.raises(ValidationError, match=message):
        analyze(df, **kwargs)


def test_bad_table_type_and_row_minimum():
    with pytest.raises(ValidationError, match="DataFrame"):
        analyze(np.zeros((20, 3)))
    assert minimum_rows(5, 12) == 13 and minimum_rows(20, 12) == 21
    df = throw_table(n=13)
    assert analyze(df).n_samples == 13  # exactly the minimum is accepted


# --------------------------------------------------------------------------------------------
# output: summary.json, figures, CLI
# --------------------------------------------------------------------------------------------
def test_to_dict_is_json_safe_and_matches_the_result(throw_result):
    res = throw_result
    d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert d["pca"]["n_components_95"] == res.n_components_95
    np.testing.assert_allclose(d["pca"]["cumulative_variance_ratio"], np.cumsum(d["pca"]["explained_variance_ratio"]), atol=1e-12)
    assert d["pca"]["loadings"]["PC1"]["R_m"] == pytest.approx(res.loadings[0, 0])
    assert d["grouping"]["equations"] == res.equations
    assert d["intrinsic_dimension"]["estimate"] == res.intrinsic_dimension
    assert sum(d["intrinsic_dimension"]["fraction_by_dimension"].values()) == pytest.approx(1.0)
    assert d["dispersion"]["lle"]["uniformity"] == pytest.approx(list(res.lle_dispersion.uniformity))
    assert d["complexity"]["n_components_99"] == res.n_components_99


def test_save_analysis_writes_summary_points_and_figures(tmp_path, throw_result):
    paths = save_analysis(throw_result, tmp_path / "out", label="ballistic")
    assert set(paths) == {"summary", "points", "explained_variance", "loadings", "embeddings"}
    for key in ("explained_variance", "loadings", "embeddings"):
        data = paths[key].read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    summary = json.loads(paths["summary"].read_text())
    assert summary["label"] == "ballistic"
    assert summary["files"]["loadings"] == "fig5_loadings.png"
    assert summary["pca"]["explained_variance_ratio"] == pytest.approx(list(throw_result.explained_variance_ratio))
    points = pd.read_csv(paths["points"])
    assert len(points) == throw_result.n_samples
    np.testing.assert_allclose(points["PC1"], throw_result.pca_scores[:, 0], rtol=1e-8, atol=1e-9)
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]  # no temp files left


def test_figures_label_and_handle_low_dimensions():
    res = analyze(throw_table(n=300))
    fig4 = figures.plot_explained_variance(res, "ballistic")
    assert "ballistic" in fig4.axes[0].get_title()
    assert fig4.axes[0].get_ylabel() == "variance explained [%]"
    fig5 = figures.plot_loadings(res, "ballistic")
    assert [t.get_text() for t in fig5.axes[0].get_yticklabels()] == ["R [m]", "β [deg]", "h [m]", "r [m]", "α [deg]"]
    fig6 = figures.plot_embeddings(res, "ballistic", color_by="h_m")
    assert fig6.axes[0].name == "3d" and fig6.axes[1].name == "3d"
    assert fig6.axes[-1].get_ylabel() == "h [m]"  # colour bar
    with pytest.raises(ValidationError, match="color_by"):
        figures.plot_embeddings(res, color_by="nope")
    # a sheet analysed with d = 2: the LLE panel is a display-only 3-D embedding, said so
    sheet = analyze(curved_sheet(n=300), n_components_lle=2)
    assert "display only" in figures.plot_embeddings(sheet).axes[1].get_title()
    # two columns: everything is 2-D
    two = analyze(pd.DataFrame({"p": np.linspace(0, 1, 50), "q": np.sin(np.linspace(0, 3, 50))}))
    fig = figures.plot_embeddings(two)
    assert fig.axes[0].name == "rectilinear" and fig.axes[1].name == "rectilinear"
    assert figures.display_name("release_speed_mps") == "release_speed [m/s]"
    assert figures.display_name("c") == "c"


def _cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="dmpmanifold")
    cli_analyze.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_prints_table_and_writes_files(tmp_path, capsys):
    data = tmp_path / "throws.csv"
    data.write_text('# dmpmanifold-dataset {"flight": "ballistic"}\n' + throw_table(n=300).to_csv(index=False))
    out = tmp_path / "analysis"
    rc = _cli(["analyze", "--data", str(data), "--out", str(out), "--seed", "1"])
    text = capsys.readouterr().out
    assert rc == 0
    assert "component" in text and "cumulative %" in text and "PC5" in text
    assert "R_m <- r_m, h_m" in text and "beta_deg <- alpha_deg, h_m" in text
    assert "[ballistic]" in text  # label from the file's metadata
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["random_state"] == 1 and summary["label"] == "ballistic"
    assert (out / "fig6_embeddings.png").stat().st_size > 20_000


def test_cli_json_columns_and_parquet(tmp_path, capsys):
    data = tmp_path / "throws.parquet"
    throw_table(n=200).to_parquet(data)
    rc = _cli(
        ["analyze", "--data", str(data), "--out", str(tmp_path / "o"), "--columns", "R_m,h_m,r_m",
         "--lle-neighbors", "10", "--label", "toy", "--json"]
    )
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["columns"] == ["R_m", "h_m", "r_m"]
    assert printed["lle"]["n_neighbors"] == 10 and printed["label"] == "toy"
    assert printed["grouping"]["equations"] == {"R_m": ["r_m", "h_m"]}


def test_cli_errors_reach_the_user(tmp_path, monkeypatch, capsys):
    bad = tmp_path / "bad.csv"
    throw_table(n=40).assign(h_m=1.0).to_csv(bad, index=False)
    with pytest.raises(ValidationError, match="h_m is constant"):
        _cli(["analyze", "--data", str(bad), "--out", str(tmp_path / "o")])
    with pytest.raises(FileNotFoundError):
        _cli(["analyze", "--data", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "o")])
    # through the package's CLI (as it will be wired): one line on stderr, exit status 2
    from dmpmanifold import cli

    monkeypatch.setattr(cli, "SUBCOMMANDS", tuple(dict.fromkeys((*cli.SUBCOMMANDS, "analyze"))))
    assert cli.main(["analyze", "--data", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "h_m is constant" in capsys.readouterr().err
    good = tmp_path / "good.csv"
    throw_table(n=60).to_csv(good, index=False)
    assert cli.main(["analyze", "--data", str(good), "--out", str(tmp_path / "o")]) == 0
    assert "cumulative %" in capsys.readouterr().out
