"""``residuals --close``: on folders with an effect the nominal model lacks, the correction added for the
traced cause cuts the held-out error; on a folder without an effect the error is left as it is within its
noise. Effects: the package's correlated thickness, and two it was never told about, written into the
stations of a no-effect folder here (a threshold in the subgrade modulus, a power law of the asphalt
modulus). The reference for "how much can a correction remove" is the planted share: with an effect of
standard deviation s·σ on noise σ, the best correction leaves σ, a cut of 1 − 1/√(1 + s²) (45 % at s = 1.5),
so the 30 % asked for is reachable (at s = 1 the bound is 29 %, below it, so s = 1.5 here)."""

import json

import numpy as np
import pandas as pd
import pytest

from wlppm import cli, data
from wlppm.study import closing_the_loop as loops, residuals

SEED = 11
OBS = "basecourse_thickness"
#: effect standard deviation / the residual's standard deviation without it
SNR = 1.5


@pytest.fixture(scope="module")
def none_dir(tmp_path_factory):
    return loops.effect_dataset(tmp_path_factory.mktemp("none"), ["none"], SEED, parts=("construction",))


def _planted(src, out, form: str):
    """Copy of folder `src` with basecourse thickness + an effect of `form` (SNR × the residual's spread)."""
    import shutil

    shutil.copytree(src, out)
    st = pd.read_csv(out / "stations.csv")
    x = {"threshold": np.maximum(0.0, st.subgrade_modulus_MPa - st.subgrade_modulus_MPa.quantile(0.6)),
         "power_law": st.asphalt_modulus_MPa.astype(float) ** -2.0}[form]
    x = (x - x.mean()) / x.std()
    resid = st.basecourse_thickness_mm - st.groupby("wheel_path").basecourse_thickness_mm.transform("mean")
    st["basecourse_thickness_mm"] = (st.basecourse_thickness_mm + SNR * resid.std() * x).round(2)
    st.to_csv(out / "stations.csv", index=False)
    return out


def _close_json(folder, capsys) -> dict:
    assert cli.main(["residuals", str(folder), "--close", "--observable", OBS, "--json",
                     "--permutations", "499"]) == 0
    return json.loads(capsys.readouterr().out)[OBS]


@pytest.mark.parametrize("form", ["threshold", "power_law", "correlated_thickness"])
def test_close_cuts_the_held_out_error_of_an_effect(tmp_path, none_dir, form, capsys):
    if form == "correlated_thickness":
        folder = loops.effect_dataset(tmp_path / "f", [form], SEED, parts=("construction",))
    else:
        folder = _planted(none_dir, tmp_path / "f", form)
    doc = _close_json(folder, capsys)
    close = doc["close"]
    assert close["correction"] is not None, doc["summary"]
    assert close["after"] <= 0.7 * close["before"], close
    assert doc["n_candidates"] > 20 and doc["null_scheme"]["scheme"] == "rotation"


def test_close_leaves_a_no_effect_folder_within_noise(none_dir, capsys):
    doc = _close_json(none_dir, capsys)
    close = doc["close"]
    if close["correction"] is None:  # nothing significant: nothing is added
        assert close["after"] == close["before"]
    else:
        assert close["correction"]["within_noise"], close
    # forcing the first-ranked candidate in anyway: the held-out error changes only within its noise
    d = data.load(none_dir)
    rep = residuals.residual_report(d, OBS, n_permutations=199)
    rec, cor, _ = residuals.close_traced_correction(d, OBS, candidates=[rep["trace"].index[0]], report=rep)
    assert cor.within_noise, (rec, cor.mse_change_se)


def test_close_effect_loop_closes_an_unknown_effect_generically(tmp_path, none_dir):
    d = data.load(_planted(none_dir, tmp_path / "f", "threshold"))
    rec = loops.close_effect_loop(d, "an effect nobody declared", observable=OBS, n_permutations=199)
    assert rec.observable == OBS and rec.after < rec.before and rec.form


def test_about_base_is_the_base_model_of_each_scheme():
    """`about_base` against group means computed here, row by row: a panel traced under its documented scheme
    centred in each wheel path x epoch; a panel traced under an older null, and a rotation, less each wheel
    path's mean; the exchangeable null less the mean; rows the trace left out dropped."""
    index = pd.MultiIndex.from_product([["inner", "outer"], [0, 10, 20], [1, 2, 3, 4]],
                                       names=["wheel_path", "cycles", "station"])
    rng = np.random.default_rng(3)
    v = pd.Series(rng.normal(size=len(index)) + np.repeat([0.0, 5.0], 12), index=index)
    traced = pd.DataFrame(index=index[index.get_level_values("station") > 1])  # station 1: left out
    rep = lambda scheme, null: {"scheme": scheme, "null": null, "traced": traced}
    keep = v.loc[traced.index]

    def less_means(levels):
        out = keep.copy()
        for key in {tuple(k[index.names.index(l)] for l in levels) for k in keep.index}:
            rows = [i for i, k in enumerate(keep.index) if tuple(k[index.names.index(l)] for l in levels) == key]
            out.iloc[rows] = keep.iloc[rows] - keep.iloc[rows].mean()
        return out

    panel = rep({"demean": ("wheel_path", "cycles")}, "panel")
    np.testing.assert_allclose(residuals.about_base(v, panel), less_means(["wheel_path", "cycles"]), atol=1e-12)
    np.testing.assert_allclose(residuals.about_base(residuals.about_base(v, panel), panel),
                               residuals.about_base(v, panel), atol=1e-12)
    for report in (rep(None, "lap"), rep({"demean": None}, "rotation")):
        np.testing.assert_allclose(residuals.about_base(v, report), less_means(["wheel_path"]), atol=1e-12)
    np.testing.assert_allclose(residuals.about_base(v, rep(None, "exchangeable")), keep - keep.mean(), atol=1e-12)
