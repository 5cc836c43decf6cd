"""The closing chapter's study (`wlppm.study.closing_the_loop`): the table of every chapter's loop and the
no-effect twin of a one-effect folder."""

import dataclasses
import sys
import types

import numpy as np
import pandas as pd
import pytest

from wlppm import data
from wlppm.study import closing_the_loop as study
from wlppm.validation import LoopClosure


def test_book_loops_resolves_module_function_entries_and_reports_failures(monkeypatch):
    rec = LoopClosure("ch", "obs", "rmse", "mm", 4.0, 1.0, "e", "a", "b")
    fake = types.ModuleType("fake_loops")
    fake.close_loop = lambda d: rec
    fake.other_loop = lambda d: dataclasses.replace(rec, chapter="other", after=d)
    fake.bad_loop = lambda d: 3.0
    monkeypatch.setitem(sys.modules, "fake_loops", fake)
    t = study.book_loops(2.0, ["fake_loops", "fake_loops:other_loop", "fake_loops:bad_loop",
                                    "fake_loops:missing", "no_such_module_xyz"]).set_index("module")
    assert t.loc["fake_loops", "improvement_factor"] == 4.0 and t.loc["fake_loops", "status"] == "ok"
    assert t.loc["fake_loops:other_loop", "chapter"] == "other" and t.loc["fake_loops:other_loop", "after"] == 2.0
    assert t.loc["fake_loops:bad_loop", "status"] == "TypeError: bad_loop returned float, not a LoopClosure"
    assert t.loc["fake_loops:missing", "status"].startswith("AttributeError")
    assert t.loc["no_such_module_xyz", "status"].startswith("ModuleNotFoundError")
    assert "wlppm.study.profile" in study.CLOSE_LOOPS


def test_null_check_floor_is_the_nominal_error_on_the_no_effect_twin(tmp_path):
    d = data.load(study.effect_dataset(tmp_path / "ct", ["correlated_thickness"], 3))
    nc = study.null_check(d, "basecourse_thickness", tmp_path / "twin", n_permutations=99)
    twin = data.load(tmp_path / "twin")
    assert twin.metadata["synthetic"]["seed"] == 3 and not twin.metadata["synthetic"]["effects"]
    assert twin.rutting is None  # only the parts the effect's folder has
    b = twin.stations.basecourse_thickness_mm
    assert nc.floor == pytest.approx(np.sqrt(np.mean((b - 200.0) ** 2)))  # the nominal model: 200 mm everywhere
    assert nc.p_value == nc.table.at["basecourse_thickness", "p_value"] and set(nc.table.status) == {"ok"}
    with pytest.raises(ValueError, match="could not be computed on the no-effect twin"):
        study.null_check(d, "strains", tmp_path / "twin2", n_permutations=9)


def _trials(kind_hits) -> pd.DataFrame:
    """Hand-made blind trials: (kind, trace passes, told the carrier passes, told the planted effect passes)."""
    return pd.DataFrame([{"kind": k, "decoy": False, "success_over_observables": m, "oracle_carrier_hit": c,
                          "oracle_planted_hit": p} for k, m, c, p in kind_hits])


def test_further_forms_text_counts_by_hand():
    further = _trials([("thickness_station", True, True, True), ("strain_station", False, False, True),
                       ("strain_gauge", False, True, True), ("suspension_path", True, True, True)])
    seen = _trials([("thickness_station", True, True, True), ("strain_station", False, False, False),
                    ("strain_gauge", False, False, True), ("suspension_path", False, True, True)])
    text = study.further_forms_text(further, seen)
    assert text.startswith("On these forms the trace passes 2/4 (7% to 93%), told the carrier 3/4 (19% to 99%) and "
                           "told the planted effect 4/4 (40% to 100%). On the same kinds and seeds with the four "
                           "forms above: 1/4 (1% to 81%), 2/4 (7% to 93%) and 3/4 (19% to 99%).")
    assert "passes 1 folder more than on the forms" in text and "the strain kinds hold 2 of its 2 misses" in text
    assert "as many folders as" in study.further_forms_text(further, further)
    assert "it misses none here" in study.further_forms_text(further.assign(success_over_observables=True), seen)
    assert "2 folders fewer than" in study.further_forms_text(seen.assign(success_over_observables=False), further)
