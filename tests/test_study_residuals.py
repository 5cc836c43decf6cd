"""The residuals command (`wlppm.study.residuals`, ``python -m wlppm residuals``) on a folder with one planted
effect."""

import json

import numpy as np
import pandas as pd
import pytest
from damage_standins import write_construction_folder

from wlppm import data
from wlppm.cli import main
from scipy import stats

from wlppm.study.residuals import (SECOND_STAGE_RESOLUTION, family_wise, format_over_observables,
                                  named_over_observables, second_stage_trace)
from wlppm.validation import trace


def test_residuals_command_json_and_bad_folder(tmp_path, capsys):
    folder = write_construction_folder(tmp_path / "ct", seed=3, effects=["correlated_thickness"], temperature=False)
    assert main(["residuals", str(folder), "--observable", "basecourse_thickness", "--json", "--permutations", "499"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rep = doc["basecourse_thickness"]
    first = rep["trace"][0]  # the carrier or a transform of it (the systematic set has 1/x, log x, x^-2)
    assert "asphalt_thickness_mm" in first["built_from"].split(", ") and first["significant"], first
    assert rep["n_candidates"] > 20 and rep["null_scheme"]["scheme"] == "rotation"
    st = data.load(folder).stations
    assert rep["errors"][0]["rmse"] == pytest.approx(np.sqrt(np.mean((st.basecourse_thickness_mm - 200.0) ** 2)))
    over = doc["over_observables"]  # one observable traced: the correction is the identity
    assert over["n_observables"] == 1 and over["named"][0]["candidate"] == first["candidate"]
    assert over["named"][0]["p_value_all_observables"] == pytest.approx(first["p_value"])
    assert doc["family"]["second_stage"] is None  # 499 draws resolve 0.05 / 1 ten times over
    # at alpha 0.01 99 draws cannot (p >= 0.01): the observable is traced again with 10 / 0.01 - 1 = 999 draws
    assert main(["residuals", str(folder), "--observable", "basecourse_thickness", "--json", "--permutations", "99",
                 "--alpha", "0.01"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["family"]["second_stage"]["observables"] == ["basecourse_thickness"]
    assert doc["basecourse_thickness"]["first_stage"] == {"n_permutations": 99, "seed": 0, "p_value": 0.01}
    assert doc["basecourse_thickness"]["trace"][0]["p_value"] == pytest.approx(0.001)
    assert main(["residuals", str(folder), "--observable", "basecourse_thickness", "--permutations", "99",
                 "--alpha", "0.01"]) == 0
    assert "second stage: p = 0.01 after 99 draws, so traced again with 999 fresh draws" in capsys.readouterr().out
    assert main(["residuals", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "== over every observable traced (Bonferroni over" in out
    assert "== basecourse_thickness" in out and "skipped:" in out and "significant candidate(s)" in out
    n = len(st)
    assert f"rows: n = {n}: every station" in out and "bias = mean(prediction - data)" in out
    ranked = out.split("candidates ranked")[1].split("excluded: ")
    assert "aliases" not in ranked[0] and "\nwheel_path=outer " not in ranked[0]  # compact: no all-NaN row
    assert "wheel_path=inner (constant within each group" in ranked[1]
    assert main(["residuals", str(folder), "--observable", "basecourse_thickness", "--wide", "--permutations", "99"]) == 0
    wide = capsys.readouterr().out
    assert "aliases" in wide and "coefficient" in wide
    assert main(["residuals", str(tmp_path / "missing")]) == 2
    assert "data folder not found" in capsys.readouterr().err


def _traced(p_values: dict) -> dict:
    t = pd.DataFrame({"p_value": list(p_values.values())}, index=pd.Index(list(p_values), name="candidate"))
    t["significant"] = t["p_value"] <= 0.05
    return {"trace": t, "n_candidates": len(t)}


def test_named_over_observables_is_bonferroni_over_the_observables_traced():
    """Over m = 2 observables at alpha 0.05 a cause is named if 2 p <= 0.05: 0.02 is (0.04), 0.03 is not (0.06),
    and a skipped observable does not count; with nothing named the smallest corrected p is still given."""
    reports = {"rut_depth": _traced({"chainage_m": 0.02, "asphalt_thickness_mm": 0.3}),
               "strains": _traced({"gauge=basecourse_vertical": 0.03}), "suspension_deflection": {"skipped": "x"}}
    family_wise(reports, 0.05)
    over = named_over_observables(reports)
    assert over["n_observables"] == 2 and [x["candidate"] for x in over["named"]] == ["chainage_m"]
    assert over["named"][0]["p_value_all_observables"] == pytest.approx(0.04)
    assert over["smallest"]["p_value_all_observables"] == pytest.approx(0.04)
    assert "named: rut_depth: chainage_m (p = 0.02 in its observable, 0.04 over the 2)" in format_over_observables(over)
    reports["rut_depth"] = _traced({"chainage_m": 0.04})
    family_wise(reports, 0.05)
    none = named_over_observables(reports)
    assert none["named"] == [] and none["smallest"]["p_value_all_observables"] == pytest.approx(0.06)
    assert "nothing named over the 2 observables at alpha 0.05; the smallest: strains" in format_over_observables(none)
    with pytest.raises(ValueError, match="residual_reports"):
        named_over_observables({"strains": _traced({"x": 0.1})})


def _noise_reports(rng, m: int, n: int = 40, k: int = 6, effect: float = 0.0, alpha: float = 0.05, draws: int = 199):
    """m observables of pure noise (n rows, k iid candidates, exchangeable rows), the first with `effect` times
    its first candidate added; each traced with `draws` draws; and the `retrace` of `second_stage_trace`."""
    cases = {}
    for i in range(m):
        X = pd.DataFrame(rng.normal(size=(n, k)), columns=[f"x{j}" for j in range(k)])
        cases[f"obs{i}"] = (pd.Series(rng.normal(size=n) + (effect * X["x0"] if i == 0 else 0.0)), X)
    def retrace(name, seed, n_permutations):
        t = trace(*cases[name], seed=seed, n_permutations=n_permutations, alpha=alpha, influence=False)
        return {"trace": t, "n_candidates": t.attrs["n_candidates"]}
    return {name: retrace(name, 0, draws) for name in cases}, retrace


def test_second_stage_keeps_the_level_over_the_observables():
    """On pure noise, 4 observables, alpha 0.05, 199 first-stage draws (so 5 % of the observables are drawn
    again, 799 draws): a cause is named over the 4 in at most alpha of the runs (Bonferroni's bound; 300 runs,
    the bound's binomial 99.9 % quantile), and each observable's reported p is at most alpha/4 in at most that
    share of observables."""
    rng, alpha, m, runs = np.random.default_rng(11), 0.05, 4, 300
    named, small, staged = 0, 0, 0
    for i in range(runs):
        reports, retrace = _noise_reports(rng, m, alpha=alpha)
        out = second_stage_trace(reports, retrace, alpha=alpha, n_permutations=199, seed=i)
        assert out["n_permutations"] == int(np.ceil(SECOND_STAGE_RESOLUTION * m / alpha)) - 1 == 799
        staged += len(out["observables"])
        family_wise(reports, alpha)
        named += bool(named_over_observables(reports)["named"])
        small += sum(float(r["trace"]["p_value"].min()) <= alpha / m for r in reports.values())
    assert 0.01 * runs * m < staged < 0.1 * runs * m  # the screen passes about alpha of the observables
    assert named <= stats.binom.ppf(0.999, runs, alpha)
    assert small <= stats.binom.ppf(0.999, runs * m, alpha / m)


def test_second_stage_resolves_what_the_first_stage_cannot():
    """20 observables at alpha 0.01 after 999 draws: no Monte Carlo p is below 1/1000, so none is below
    0.01/20 and nothing can be named, however strong the effect (a correlation of 0.95 in the first
    observable: F-test p < 1e-15). The second stage draws 10 × 20 / 0.01 − 1 = 19999 for the observables
    with p ≤ 0.01 and names the effect with p = 1/20000 in its observable (the observed statistic above every
    draw), 0.001 over the 20."""
    alpha, m = 0.01, 20
    reports, retrace = _noise_reports(np.random.default_rng(5), m, effect=3.0, alpha=alpha, draws=999)
    assert retrace("obs0", 0, 9)["trace"].index[0] == "x0"  # the first candidate carries the effect
    family_wise(reports, alpha)
    first = named_over_observables(reports)
    assert first["named"] == [] and first["smallest"]["p_value_all_observables"] == pytest.approx(m / 1000)
    out = second_stage_trace(reports, retrace, alpha=alpha, n_permutations=999, seed=0)
    assert out["n_permutations"] == 19999 and "obs0" in out["observables"]
    assert reports["obs0"]["first_stage"] == {"n_permutations": 999, "seed": 0, "p_value": pytest.approx(0.001)}
    family_wise(reports, alpha)
    over = named_over_observables(reports)
    assert [(x["observable"], x["candidate"]) for x in over["named"]] == [("obs0", "x0")]
    assert over["named"][0]["p_value"] == pytest.approx(1 / 20000)
    assert over["named"][0]["p_value_all_observables"] == pytest.approx(m / 20000)
    assert second_stage_trace(reports, retrace, alpha=alpha, n_permutations=19999, seed=0) is None  # drawn enough
