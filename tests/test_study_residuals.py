"""The residuals command (`wlppm.study.residuals`, ``python -m wlppm residuals``) on a folder with one planted
effect."""

import json

import numpy as np
import pandas as pd
import pytest
from damage_standins import write_construction_folder

from wlppm import data
from wlppm.cli import main
from wlppm.study.residuals import family_wise, format_over_observables, named_over_observables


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
    assert main(["residuals", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "== over every observable traced (Bonferroni over" in out
    assert "== basecourse_thickness" in out and "skipped:" in out and "significant candidate(s)" in out
    n = len(st)
    assert f"rows: n = {n}: every station" in out and "bias = mean(prediction - measured)" in out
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
