"""The method finds an effect the nominal model was not told about, and nothing where there is nothing.

For each effect with a known loop (`wlppm.study.closing_the_loop.EFFECT_LOOPS`): a data folder synthesised with
only that effect switched on; the nominal model (which does not declare it) is run; `trace` must rank a candidate that
carries the effect first, with a significant family-wise p-value; the fitted sub-model that adds the effect
must remove at least half of the error the effect added, measured against the independent reference of the
folder's no-effect twin (same seed, no effect: the nominal model's error there is the floor of noise and
approximation that no sub-model can remove). On the no-effect folder, nothing is significant. The first-ranked
candidate may be a carrier or a candidate the systematic set built from one (a transform, a product).
"""

import numpy as np
import pytest

from wlppm import data
from wlppm.study import closing_the_loop as loops, observables, residuals

SEED = 4242
ALPHA = 0.05
#: the stated requirement: the added sub-model removes at least this share of the excess error over the floor
EXCESS_REMOVED = 0.5
#: per effect: whether trace must reach significance, and whether the no-effect floor is the reference.
#: rig_mismatch: the deflection residual of one lap is narrow-band (body bounce, ~9 cycles a lap), so under the
#: lap-rotation null no candidate can be significant with a few dozen effective samples; the effect is closed
#: by identification (which uses the model's structure, not a test) and only its rank is checked.
#: correlated_thickness: the effect is a correlation, not a variance, so the no-effect twin's error equals the
#: error before; its after is checked against the closed form instead (below).
EXPECT = {
    "correlated_thickness": (True, False),
    "basecourse_compression": (True, True),
    "temperature_dependent_rut_rate": (True, True),
    "stress_dependent_granular": (True, True),
    "rig_mismatch": (False, True),
}


def _carried(rep: dict, carriers) -> bool:
    """The first-ranked candidate is a carrier or is built from one (a transform, a product with a covariate
    or an indicator: the systematic set's catalogue says what each candidate is built from)."""
    first = rep["trace"].index[0]
    cat = rep.get("catalogue")
    sources = set(cat.at[first, "sources"].split(", ")) if cat is not None and first in cat.index else {first}
    return first in carriers or bool(sources & set(carriers))


def _folder(tmp_path, effects):
    return data.load(loops.effect_dataset(tmp_path, effects, SEED))


@pytest.fixture(scope="module")
def no_effect(tmp_path_factory):
    """The no-effect twin of every one-effect folder below (same seed, every part) and its nominal reports."""
    d = _folder(tmp_path_factory.mktemp("none"), ["none"])
    observables_used = sorted({lp.observable for lp in loops.EFFECT_LOOPS.values()})
    return d, residuals.residual_reports(d, alpha=ALPHA, observables=observables_used)


def test_every_loop_has_an_expectation():
    assert set(EXPECT) == set(loops.EFFECT_LOOPS)
    assert all(loops.EFFECT_LOOPS[e].traceable == sig for e, (sig, _) in EXPECT.items())


@pytest.mark.parametrize("effect", sorted(loops.EFFECT_LOOPS))
def test_trace_finds_the_undeclared_effect_and_the_added_submodel_fixes_it(tmp_path, effect, no_effect):
    loop = loops.EFFECT_LOOPS[effect]
    significant, against_floor = EXPECT[effect]
    d = _folder(tmp_path, [effect])
    run = observables.nominal_run(d)
    rep = residuals.residual_report(d, loop.observable, run, alpha=ALPHA)
    t = rep["trace"]
    assert _carried(rep, loop.carriers), rep["summary"]
    if significant:
        # p < 0.01, or as small as the null can give (a null with few arrangements, e.g. a rotation of a short
        # line, cannot reach 0.01; rut_increment's spectral null can: 2^24 sign patterns)
        level = max(0.01, 1.25 * t.attrs["min_p_value"])
        assert t.iloc[0]["significant"] and t.iloc[0]["p_value"] < level, rep["summary"]
    rec = loops.close_effect_loop(d, effect, run)
    assert rec.after < rec.before, rec
    if against_floor:
        floor = no_effect[1][loop.observable]["errors"].at["nominal", "rmse"]
        assert rec.before > floor, (rec, floor)  # the effect did add error
        assert rec.before - rec.after >= EXCESS_REMOVED * (rec.before - floor), (rec, floor)


def test_correlated_thickness_factor_matches_the_closed_form(tmp_path):
    """With the conditional mean b̄ + ρ σ_b/σ_a (a − ā), the RMS basecourse error falls from σ_b to
    σ_b sqrt(1 − ρ²) on each path (ρ the sample correlation)."""
    d = _folder(tmp_path, ["correlated_thickness"])
    rec = loops.close_effect_loop(d, "correlated_thickness")
    before2 = after2 = 0.0
    for wp in d.wheel_paths:
        st = d.stations_of(wp)
        sb = st.basecourse_thickness_mm.std(ddof=0)
        rho = np.corrcoef(st.asphalt_thickness_mm, st.basecourse_thickness_mm)[0, 1]
        before2 += sb**2  # the nominal thickness is the mean (exactly, by construction of the synthesis)
        after2 += sb**2 * (1 - rho**2)
    assert rec.before == pytest.approx(np.sqrt(before2 / 2), rel=1e-3)
    assert rec.after == pytest.approx(np.sqrt(after2 / 2), rel=1e-3)


def test_nothing_significant_without_an_effect(no_effect):
    """Issue 10's criterion for a folder without an effect: nothing reported at p < 0.01 counted over every
    observable (each trace's family-wise p-value, Bonferroni over the observables traced). One folder is one
    draw of a level-0.01 test; the rate over many folders is in test_blind_trace and test_residual_nulls."""
    for obs, rep in no_effect[1].items():
        assert "skipped" not in rep, rep
        t = rep["trace"]
        assert not (t["selected"] & (t["p_value_all_observables"] < 0.01)).any(), (obs, rep["summary"])
