"""Each observable's documented null (`wlppm.study.tracing_plan.NULL_SCHEMES`) holds its level on pure-noise
residuals with the dependence measured rows have (`residual_noise`: a smooth hidden field round the lap, a
smooth hidden series in time, gauge-type spreads, panels with both), on the systematic candidate set of the
folder's own layout; and the correction over observables (Bonferroni) keeps the chance that anything is
reported over all of them within alpha. The reference is the binomial distribution of the count of false
positives at the nominal level, not any output of the code."""

import numpy as np
import pytest
from scipy import stats

from residual_noise import noise_residual, null_p_values, stand_in_run
from wlppm import data
from wlppm.study.observables import OBSERVABLES
from wlppm.study.tracing_plan import NULL_SCHEMES, systematic_candidates, trace_observable

ALPHAS = (0.05, 0.01)
#: pure-noise residuals per observable (the panels cost ~20 times more per trace)
RUNS = {ob: (60 if ob.endswith("_panel") else 100) for ob in OBSERVABLES}


def _upper(runs: int, alpha: float) -> int:
    """Largest count of false positives in `runs` that a level-alpha test still gives with probability 0.995
    (one-sided binomial bound: more would say the null lets too much through)."""
    return int(stats.binom.ppf(0.995, runs, alpha))


@pytest.fixture(scope="module")
def p_values():
    p = null_p_values(data.load("data/captif"), list(OBSERVABLES), RUNS)
    rates = {f"rate at {a}": (p <= a + 1e-12).sum() / p.notna().sum() for a in ALPHAS}
    print("\nfalse-positive rates of the documented nulls on dependent noise:")
    print(p.notna().sum().rename("runs").to_frame().assign(**rates).to_string())
    return p


def test_every_observable_has_a_documented_null():
    assert set(NULL_SCHEMES) == set(OBSERVABLES)
    assert all(s.why for s in NULL_SCHEMES.values())


@pytest.mark.slow
@pytest.mark.parametrize("observable", sorted(OBSERVABLES))
def test_documented_null_holds_its_level_on_dependent_noise(p_values, observable):
    p = p_values[observable].dropna()
    for a in ALPHAS:
        hits = int((p <= a + 1e-12).sum())
        assert hits <= _upper(len(p), a), (observable, a, hits, len(p))


@pytest.mark.slow
def test_nothing_reported_over_all_observables_on_noise_folders(p_values):
    """A noise folder (one run = one residual per observable) reports something anywhere at Bonferroni
    level alpha over the m observables in at most a share alpha of the folders (within binomial error)."""
    both = p_values.dropna()
    m = both.shape[1]
    for a in ALPHAS:
        hits = int(((m * both.min(axis=1)) <= a + 1e-12).sum())
        assert hits <= _upper(len(both), a), (a, hits, len(both))


def test_a_time_series_gets_the_shapes_of_its_covariates():
    """The rut increments (rows = intervals in time, not centred per epoch) get the shapes of each covariate with
    more than three values (the interval's temperature: a rate of rutting is far from linear in it); a panel,
    centred per wheel path and epoch, gets none. A hinge of the temperature planted in smooth noise is then named
    through a shape of the temperature, not through a straight line of it."""
    d = data.load("data/captif")
    run = stand_in_run(d)
    basic = OBSERVABLES["rut_increment"](d, run)[2]
    cand = systematic_candidates(basic, "rut_increment")
    names = list(cand.columns)
    assert any(c.startswith("hinge(mean_asphalt_temperature_C") for c in names)
    assert any(c.startswith("step(mean_asphalt_temperature_C") for c in names)
    assert not any("(interval_Mcycles" in c for c in names)  # two values: no shape
    panel = OBSERVABLES["rut_depth_panel"](d, run)[2]
    assert not any(c.startswith(("hinge(epoch_", "step(epoch_", "hinge(log10_cycles"))
                   for c in systematic_candidates(panel, "rut_depth_panel").columns)
    temp = basic["mean_asphalt_temperature_C"]
    at = float(np.quantile(temp, 0.6))
    effect = np.maximum(0.0, temp - at)
    noise = noise_residual("rut_increment", basic.index, np.random.default_rng(5))
    y = noise + 3.0 * noise.std() * effect / effect.std()
    t, _, _ = trace_observable(y, cand, "rut_increment", systematic=False, seed=1, n_permutations=999, alpha=0.01,
                               influence=False)
    first = str(t.index[0])
    assert first.startswith(("hinge(mean_asphalt_temperature_C", "step(mean_asphalt_temperature_C")), first
    assert t["p_value"].iloc[0] <= 0.01 and t["selected"].iloc[0]
