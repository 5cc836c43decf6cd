"""wlppm.validation.candidates.build_candidates: every candidate against its hand-computed definition, the
duplicate rule, the transform conditions and the count."""

import numpy as np
import pandas as pd
import pytest

from wlppm.validation.candidates import build_candidates


@pytest.fixture
def tables():
    rng = np.random.default_rng(0)
    n = 40
    props = pd.DataFrame({"asphalt_thickness_mm": rng.uniform(60, 140, n), "offset_mm": rng.normal(0, 5, n)})
    props["twice_asphalt"] = 2 * props["asphalt_thickness_mm"] + 1  # an exact duplicate (r = 1)
    terms = pd.DataFrame({"rut_asphalt_mm": rng.uniform(0, 2, n), "rut_base_mm": rng.uniform(0, 3, n)})
    cov = pd.DataFrame({"temperature_C": rng.normal(20, 5, n)})
    ind = pd.DataFrame({"gauge": np.where(np.arange(n) % 3 == 0, "longitudinal", "transverse")})
    return props, terms, cov, ind


def test_every_candidate_by_its_definition(tables):
    props, terms, cov, ind = tables
    c = build_candidates(props, terms, cov, ind, transforms={"asphalt_thickness_mm": ["inverse", "log"],
                                                             "offset_mm": "log"})
    a, t = props["asphalt_thickness_mm"], cov["temperature_C"]
    np.testing.assert_allclose(c["rut_base_mm*temperature_C"], terms["rut_base_mm"] * (t - t.mean()))
    lon = (ind["gauge"] == "longitudinal").astype(float)
    np.testing.assert_allclose(c["gauge=longitudinal"], lon)
    np.testing.assert_allclose(c["gauge=longitudinal*asphalt_thickness_mm"], lon * (a - a[lon == 1].mean()))
    assert c.loc[lon == 1, "gauge=longitudinal*asphalt_thickness_mm"].sum() == pytest.approx(0, abs=1e-9)
    np.testing.assert_allclose(c["1/asphalt_thickness_mm"], 1 / a)
    np.testing.assert_allclose(c["log(asphalt_thickness_mm)"], np.log(a))
    assert "log(offset_mm)" not in c and "log of offset_mm: not applied (not positive)" in c.attrs["notes"]
    cat = c.attrs["catalogue"]
    assert cat.loc["twice_asphalt", "note"].startswith("dropped: near duplicate of asphalt_thickness_mm (r = 1.0000)")
    # the complementary level is the first level times -1 plus 1: a duplicate
    assert "gauge=transverse" not in c and cat.loc["gauge=transverse", "note"].startswith("dropped: near duplicate")
    # 3 properties less the duplicate, 2 terms, 1 covariate, 2 term x covariate products, 1 indicator (the
    # other level is its complement), 2 levels x 3 properties interactions less the 2 of the duplicate,
    # 2 transforms
    assert c.attrs["n_candidates"] == c.shape[1] == 2 + 2 + 1 + 2 + 1 + 4 + 2
    assert (cat["note"] == "").sum() == c.shape[1]


def test_near_duplicate_threshold_and_default_transforms(tables):
    props, *_ = tables
    rng = np.random.default_rng(1)
    p = props[["asphalt_thickness_mm"]].assign(nearly=lambda d: d.asphalt_thickness_mm + 1e-3 * rng.normal(size=len(d)),
                                               apart=lambda d: d.asphalt_thickness_mm + 5 * rng.normal(size=len(d)))
    c = build_candidates(p, default_transforms=("sqrt",))
    assert "nearly" not in c and "apart" in c
    # sqrt of a 60-140 mm range is linear enough to correlate above 0.999 with the thickness: dropped too
    r = np.corrcoef(p.asphalt_thickness_mm, np.sqrt(p.asphalt_thickness_mm))[0, 1]
    assert ("sqrt(asphalt_thickness_mm)" in c) == (r <= 0.999)
    assert "sqrt(apart)" in c.attrs["catalogue"].index


@pytest.mark.parametrize("kwargs, match", [
    ({}, "at least one table"),
    ({"properties": pd.DataFrame({"a": [1.0, 2.0]}), "terms": pd.DataFrame({"t": [1.0, 2.0]}, index=[5, 6])},
     "index differs"),
    ({"properties": pd.DataFrame({"a": [1.0, 2.0]}), "transforms": {"b": "log"}}, "not a column"),
    ({"properties": pd.DataFrame({"a": [1.0, 2.0]}), "transforms": {"a": "cube"}}, "expected one of"),
    ({"properties": [1.0, 2.0]}, "expected a DataFrame"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        build_candidates(**kwargs)


def test_shapes_and_products_by_their_definitions():
    """Hinges and steps at the quartiles, the Hermite bend and S, and the product of two standardised
    properties, each against its formula written out here."""
    rng = np.random.default_rng(3)
    props = pd.DataFrame({"a_mm": rng.uniform(60, 140, 50), "b_MPa": rng.lognormal(5, 0.3, 50)})
    c = build_candidates(props, shapes=["a_mm"], products=["a_mm", "b_MPa"])
    a, b = props["a_mm"], props["b_MPa"]
    q1 = np.quantile(a, 0.25)
    np.testing.assert_allclose(c[f"hinge(a_mm > {q1:.4g})"], np.clip(a - q1, 0, None))
    np.testing.assert_allclose(c[f"hinge(a_mm < {q1:.4g})"], np.clip(q1 - a, 0, None))
    np.testing.assert_allclose(c[f"step(a_mm > {np.median(a):.4g})"], (a > np.median(a)).astype(float))
    z = (a - a.mean()) / a.std(ddof=0)
    np.testing.assert_allclose(c["a_mm^2 (Hermite)"], z**2 - 1)
    np.testing.assert_allclose(c["a_mm^3 (Hermite)"], z**3 - 3 * z)
    zb = (b - b.mean()) / b.std(ddof=0)
    np.testing.assert_allclose(c["a_mm*b_MPa"], z * zb)
    assert not any("b_MPa >" in k for k in c.columns)  # shapes only where asked
    # 2 properties + 2 Hermite + 3 quartiles x (2 hinges + 1 step) + 1 product
    assert c.attrs["n_candidates"] == 2 + 2 + 9 + 1


def test_a_shape_on_one_group_alone_by_its_definition():
    """indicator x shape: zero off the group, the shape less its mean over the group on it; only for the
    carriers asked for; an unknown indicator or a carrier without shapes is an error."""
    rng = np.random.default_rng(4)
    props = pd.DataFrame({"a_mm": rng.uniform(60, 140, 40), "b_MPa": rng.uniform(1, 2, 40)})
    path = pd.DataFrame({"wheel_path": np.repeat(["in", "out"], 20)})
    c = build_candidates(props, indicators=path, shapes=["a_mm", "b_MPa"],
                         indicator_shapes={"wheel_path=out": ["a_mm"]})
    a, on = props["a_mm"], (path["wheel_path"] == "out").to_numpy()
    med = np.median(a)
    step = (a > med).astype(float)
    np.testing.assert_allclose(c[f"wheel_path=out*step(a_mm > {med:.4g})"], np.where(on, step - step[on].mean(), 0))
    assert not any(k.startswith("wheel_path=in*") and "(" in k for k in c.columns)
    assert not any(k.startswith("wheel_path=out*") and "b_MPa" in k and "(" in k for k in c.columns)
    with pytest.raises(ValueError, match="not one of the indicators"):
        build_candidates(props, indicators=path, shapes=["a_mm"], indicator_shapes={"lane=1": ["a_mm"]})
    with pytest.raises(ValueError, match="not in shapes"):
        build_candidates(props, indicators=path, shapes=["a_mm"], indicator_shapes={"wheel_path=out": ["b_MPa"]})


def test_a_property_times_a_covariate_in_time_by_its_definition():
    """property x covariate: the property times the covariate less its mean, only for the covariates asked for."""
    rng = np.random.default_rng(5)
    props = pd.DataFrame({"a_mm": rng.uniform(60, 140, 30)})
    covs = pd.DataFrame({"epoch_T_C": rng.uniform(5, 30, 30), "force_kN": rng.uniform(40, 50, 30)})
    c = build_candidates(props, covariates=covs, property_covariates=["epoch_T_C"])
    t = covs["epoch_T_C"]
    np.testing.assert_allclose(c["a_mm*epoch_T_C"], props["a_mm"] * (t - t.mean()))
    assert "a_mm*force_kN" not in c.columns
    with pytest.raises(ValueError, match="not a column of covariates"):
        build_candidates(props, covariates=covs, property_covariates=["cycles"])


def test_duplicate_rule_matches_pairwise_correlations_with_missing_rows():
    """The vectorised duplicate rule against np.corrcoef on the rows where both columns are finite."""
    rng = np.random.default_rng(5)
    x = rng.normal(size=30)
    props = pd.DataFrame({"x": x, "near": x + 1e-4 * rng.normal(size=30), "other": rng.normal(size=30)})
    props.loc[[2, 7], "near"] = np.nan
    props.loc[[4], "x"] = np.nan
    c = build_candidates(props, duplicate_r=0.999)
    both = props[["x", "near"]].dropna()
    r = np.corrcoef(both["x"], both["near"])[0, 1]
    assert abs(r) > 0.999 and "near" not in c and "other" in c
    assert c.attrs["catalogue"].loc["near", "note"] == f"dropped: near duplicate of x (r = {r:.4f})"


def test_shapes_of_a_covariate_by_their_definition(tables):
    """A covariate (the temperature of a time series' rows) gets the shapes a property gets; a shape of a
    column that is in neither table is an error."""
    props, terms, cov, _ = tables
    c = build_candidates(props, terms, cov, shapes=["temperature_C"])
    t = cov["temperature_C"]
    q3 = np.quantile(t, 0.75)
    np.testing.assert_allclose(c[f"hinge(temperature_C > {q3:.4g})"], np.clip(t - q3, 0, None))
    np.testing.assert_allclose(c[f"step(temperature_C > {np.median(t):.4g})"], (t > np.median(t)).astype(float))
    assert c.attrs["catalogue"].at[f"hinge(temperature_C > {q3:.4g})", "sources"] == "temperature_C"
    assert not any("asphalt_thickness_mm >" in k for k in c.columns)
    with pytest.raises(ValueError, match="not a column of properties or covariates"):
        build_candidates(props, terms, cov, shapes=["humidity_pct"])
