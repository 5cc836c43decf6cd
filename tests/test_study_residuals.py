"""The residuals command (`wlppm.study.residuals`, ``python -m wlppm residuals``) on a folder with one planted
effect."""

import json

import numpy as np
import pytest
from damage_standins import write_construction_folder

from wlppm import data
from wlppm.cli import main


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
    assert main(["residuals", str(folder)]) == 0
    out = capsys.readouterr().out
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
