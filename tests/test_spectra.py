"""Periodic PSD estimation, inverse-FFT generation and spectral fits against closed forms and known inputs."""

import warnings

import numpy as np
import pytest

from wlppm import spectra as sp


def test_periodogram_of_a_sinusoid_and_parseval():
    # a sinusoid of amplitude a at the j-th Fourier wavenumber carries variance a²/2 in one ordinate
    n, dx, j, a = 232, 0.25, 7, 3.0
    x = 5.0 + a * np.cos(2 * np.pi * j * np.arange(n) / n + 0.4)
    s = sp.periodogram(x, dx)
    assert s.wavenumber_cpm[j - 1] == pytest.approx(j / (n * dx))
    assert s.psd[j - 1] * s.resolution_cpm == pytest.approx(a**2 / 2, rel=1e-12)
    assert np.delete(s.psd, j - 1).max() < 1e-20
    y = np.random.default_rng(0).standard_normal(57)  # odd length too
    assert sp.periodogram(y, 1.04).variance == pytest.approx(y.var(), rel=1e-12)
    z = np.random.default_rng(1).standard_normal(58)
    assert sp.periodogram(z, 0.96).variance == pytest.approx(z.var(), rel=1e-12)  # with a Nyquist term


@pytest.mark.parametrize("n", [58, 57, 232])
def test_fixed_amplitude_generation_reproduces_the_spectrum_exactly(n):
    psd = lambda k: sp.thickness_psd(k, 40.0, 0.15, 2.5)
    x = sp.generate(psd, n, 1.0, np.random.default_rng(3), random_amplitude=False, mean=85)
    s = sp.periodogram(x, 1.0)
    np.testing.assert_allclose(s.psd, psd(s.wavenumber_cpm), rtol=1e-10)
    assert x.mean() == pytest.approx(85)


def test_random_amplitude_generation_is_unbiased():
    # the mean periodogram over many realisations tends to G: χ²₂ ordinates, sd of the mean = G / sqrt(M)
    psd = lambda k: sp.power_law_psd(k, 2e-7, 1.4)
    rng = np.random.default_rng(4)
    m = 2000
    mean = np.mean([sp.periodogram(sp.generate(psd, 232, 0.24, rng), 0.24).psd for _ in range(m)], axis=0)
    ratio = mean / psd(sp.periodogram(np.zeros(232) + np.arange(232), 0.24).wavenumber_cpm)
    assert np.all(np.abs(ratio[:-1] - 1) < 5 / np.sqrt(m))


def test_correlated_pair_exact_and_expected_correlation():
    rng = np.random.default_rng(5)
    psd = lambda k: sp.thickness_psd(k, 100.0, 0.12, 2.0)
    a = sp.generate(psd, 58, 0.96, rng, mean=85)
    b = sp.correlated_pair(a, psd, -0.8, 0.96, rng, exact=True, mean=200)
    assert np.corrcoef(a, b)[0, 1] == pytest.approx(-0.8, abs=1e-12)
    assert b.mean() == pytest.approx(200)
    r = [np.corrcoef(a, sp.correlated_pair(a, psd, 0.5, 0.96, rng, exact=False))[0, 1] for _ in range(800)]
    assert np.mean(r) == pytest.approx(0.5, abs=0.02)
    with pytest.raises(ValueError, match="correlation"):
        sp.correlated_pair(a, psd, 1.5, 0.96, rng)


@pytest.mark.parametrize("method", ["whittle", "loglog"])
def test_power_law_fit_recovers_w_within_its_interval(method):
    rng = np.random.default_rng(6)
    psd = lambda k: sp.power_law_psd(k, 3e-7, 1.4)
    fits = [sp.fit_power_law(sp.periodogram(sp.generate(psd, 232, 0.25, rng), 0.25), method=method)
            for _ in range(300)]
    w = np.array([f.params["w"] for f in fits])
    lo, hi = np.array([f.interval("w") for f in fits]).T
    assert abs(w.mean() - 1.4) < 3 * w.std() / np.sqrt(len(w))  # unbiased
    coverage = np.mean((lo <= 1.4) & (1.4 <= hi))
    assert 0.90 <= coverage <= 0.99  # 95 % intervals, binomial sd 1.3 %
    c = np.array([f.params["C"] for f in fits])
    assert np.median(c) == pytest.approx(3e-7, rel=0.1)


def test_thickness_fit_recovers_known_constants():
    rng = np.random.default_rng(7)
    truth = {"F": 50.0, "n0_cpm": 0.1, "H": 2.0}
    psd = lambda k: sp.thickness_psd(k, **truth)
    fits = [sp.fit_thickness_spectrum(sp.periodogram(sp.generate(psd, 1024, 0.25, rng), 0.25)) for _ in range(60)]
    for name, value in truth.items():
        est = np.array([f.params[name] for f in fits])
        se = np.median([f.stderr[name] for f in fits])
        assert abs(np.median(est) - value) < 0.5 * se + 0.05 * value
        assert est.std() == pytest.approx(se, rel=0.35)  # the Fisher standard error matches the scatter


def test_thickness_fit_standard_errors_are_the_fisher_information_and_infinite_on_a_flat_direction():
    """On a noise-free spectrum the fit returns the constants, and its standard errors are those of the
    analytic Fisher information (Jᵀ J)⁻¹, J = ∂ log S / ∂(log F, log n0, H) = (1, H u/(1+u), −log(n/n0) u/(1+u)),
    u = (n/n0)^H. A spectrum steeper than the bound on H (H = 20 > 8) leaves H on the clip, a flat direction of
    the likelihood: its standard error is infinite, F and n0 keep finite ones, and nothing warns."""
    n = np.arange(1, 59) / 116.0
    F, n0, H = 100.0, 0.1, 3.0
    fit = sp.fit_thickness_spectrum(sp.Spectrum(n, sp.thickness_psd(n, F, n0, H), 116.0))
    assert fit.params == pytest.approx({"F": F, "n0_cpm": n0, "H": H}, rel=1e-5)
    u = (n / n0) ** H
    J = np.column_stack([np.ones_like(n), H * u / (1 + u), -np.log(n / n0) * u / (1 + u)])
    se = np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    assert [fit.stderr["F"], fit.stderr["n0_cpm"], fit.stderr["H"]] == pytest.approx([F * se[0], n0 * se[1], se[2]],
                                                                                     rel=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        steep = sp.fit_thickness_spectrum(sp.Spectrum(n, sp.thickness_psd(n, F, n0, 20.0), 116.0))
    assert steep.params["H"] == pytest.approx(8.0, abs=1e-3) and steep.stderr["H"] == np.inf
    assert np.isfinite(steep.stderr["F"]) and np.isfinite(steep.stderr["n0_cpm"])


def test_log_spectral_error_is_zero_on_average_for_the_true_model():
    rng = np.random.default_rng(8)
    psd = lambda k: sp.power_law_psd(k, 1e-6, 2.0)
    specs = [sp.periodogram(sp.generate(psd, 232, 0.25, rng), 0.25) for _ in range(50)]
    err_true = sp.log_spectral_error(specs, psd)
    err_wrong = sp.log_spectral_error(specs, lambda k: sp.power_law_psd(k, 4e-6, 2.0))  # 4x: log10 4 = 0.6 off
    # log10 of a χ²₂/2 variate has sd π/(√6 ln 10) = 0.557: the true model's rms is that, a wrong one more
    assert err_true == pytest.approx(np.pi / np.sqrt(6) / np.log(10), rel=0.05)
    assert err_wrong == pytest.approx(np.hypot(err_true, np.log10(4)), rel=0.05)


@pytest.mark.parametrize("bad", [np.array([1.0, 2.0]), np.array([[1.0, 2.0, 3.0, 4.0]]),
                                 np.array([1.0, np.nan, 2.0, 3.0, 4.0])])
def test_bad_series(bad):
    with pytest.raises(ValueError):
        sp.periodogram(bad, 0.25)


def test_bad_spacing_and_psd():
    with pytest.raises(ValueError, match="spacing_m"):
        sp.periodogram(np.arange(10.0), 0.0)
    with pytest.raises(ValueError, match="non-negative"):
        sp.generate(lambda k: -k, 16, 1.0, np.random.default_rng(0))


def test_power_law_fit_with_fixed_exponent_is_the_closed_form_ml():
    rng = np.random.default_rng(9)
    psd = lambda k: sp.power_law_psd(k, 5e-7, 2.0)
    specs = [sp.periodogram(sp.generate(psd, 232, 0.25, rng), 0.25) for _ in range(40)]
    fit = sp.fit_power_law(specs, w=2.0)
    assert fit.params["C"] == pytest.approx(5e-7, rel=4 * fit.stderr["C"] / fit.params["C"])
    free = sp.fit_power_law(specs)  # the free fit's likelihood optimum at w = 2 gives the same C
    assert free.params["w"] == pytest.approx(2.0, abs=3 * free.stderr["w"])
