"""Spectra of periodic (whole-lap) series: estimation, spectral-model fits and inverse-FFT generation.

Convention, used throughout the package:

* wavenumber ``n`` in **cycles per metre** (ISO 8608's spatial frequency; Collop & Cebon's γ);
* **one-sided** power spectral density G(n), so that ``var(x) = Σ_{j=1}^{N/2} G(n_j) Δn`` with
  ``Δn = 1 / L`` (Parseval) — units of x² per (cycle/m): m³ for a profile in metres, mm²·m for a thickness
  in millimetres.

A whole lap of a circular track is exactly periodic, so its discrete Fourier basis is exact: no window and no
detrending are needed; the mean (j = 0) is excluded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

EULER_GAMMA = 0.5772156649015329


@dataclass(frozen=True)
class Spectrum:
    """A one-sided PSD at the Fourier wavenumbers of a periodic series."""

    wavenumber_cpm: np.ndarray  # cycles/m, j / L for j = 1..N//2
    psd: np.ndarray  # x² per (cycle/m)
    length_m: float

    @property
    def resolution_cpm(self) -> float:
        return 1.0 / self.length_m

    @property
    def variance(self) -> float:
        """Σ G Δn, equal to the series' variance (Parseval)."""
        return float(np.sum(self.psd) * self.resolution_cpm)


def _check_series(x, spacing_m):
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 4:
        raise ValueError(f"expected a 1-D series of at least 4 samples, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("the series contains NaN or infinite values")
    if not (np.isfinite(spacing_m) and spacing_m > 0):
        raise ValueError(f"spacing_m must be a positive length in metres, got {spacing_m!r}")
    return x


def periodogram(x, spacing_m: float) -> Spectrum:
    """One-sided PSD of one period of a periodic series sampled every `spacing_m` metres.

    G(n_j) = 2 |X_j|² Δ / N for 0 < j < N/2 and |X_j|² Δ / N at the Nyquist wavenumber (even N), with
    X = FFT(x); the variance of x is recovered exactly (Parseval).
    """
    x = _check_series(x, spacing_m)
    n = x.size
    coef = np.fft.rfft(x - x.mean())[1:]
    psd = 2.0 * np.abs(coef) ** 2 * spacing_m / n
    if n % 2 == 0:
        psd[-1] /= 2.0
    j = np.arange(1, n // 2 + 1)
    return Spectrum(j / (n * spacing_m), psd, n * spacing_m)


def generate(psd_function, n_points: int, spacing_m: float, rng: np.random.Generator, *,
             random_amplitude: bool = True, mean: float = 0.0) -> np.ndarray:
    """One period of a series with one-sided PSD `psd_function(n_cpm)` by inverse FFT (Collop & Cebon 1995).

    Each Fourier component gets a uniform random phase. With ``random_amplitude=False`` its amplitude is
    sqrt(2 G Δn), so the periodogram of the result equals G exactly at every wavenumber (the Collop–Cebon
    "random phase" method); with ``True`` (default) the amplitude is Rayleigh distributed with that rms, i.e. a
    stationary Gaussian process, whose periodogram scatters about G as a measured one does.
    """
    if n_points < 4:
        raise ValueError(f"n_points must be at least 4, got {n_points}")
    length = n_points * spacing_m
    j = np.arange(1, n_points // 2 + 1)
    target = np.asarray(psd_function(j / length), dtype=float)
    if target.shape != j.shape or np.any(~np.isfinite(target)) or np.any(target < 0):
        raise ValueError("psd_function must return finite, non-negative values at every wavenumber")
    power = target / length  # G Δn: the variance each component carries
    if random_amplitude:
        power = power * rng.exponential(size=j.size)  # |amplitude|² of a Rayleigh variate
    phase = rng.uniform(0, 2 * np.pi, size=j.size)
    coef = np.zeros(n_points // 2 + 1, dtype=complex)
    coef[1:] = n_points * np.sqrt(power / 2.0) * np.exp(1j * phase)
    if n_points % 2 == 0:
        # the Nyquist component is real, (−1)^k: all of its variance sits in one coefficient
        coef[-1] = n_points * np.sqrt(power[-1]) * (1.0 if np.cos(phase[-1]) >= 0 else -1.0)
    return mean + np.fft.irfft(coef, n=n_points)


def correlated_pair(x, psd_function, correlation: float, spacing_m: float, rng: np.random.Generator, *,
                    exact: bool = True, random_amplitude: bool = True, mean: float = 0.0) -> np.ndarray:
    """A series with PSD `psd_function` and correlation `correlation` with the given series `x`.

    y = mean + σ_y [ρ u_x + sqrt(1 − ρ²) v], u_x the standardised `x` and v a standardised independent series
    generated with `psd_function`. The expected spectrum of y
    is ρ² (σ_y/σ_x)² G_x + (1 − ρ²) G_y, i.e. G_y when both spectra share their shape; σ_y is the sd of the
    independent realisation (exactly that of `psd_function` when ``random_amplitude=False``). With
    ``exact=True`` v is orthogonalised against x in the sample, so the sample correlation equals ρ exactly.
    """
    x = _check_series(x, spacing_m)
    if not -1.0 <= correlation <= 1.0:
        raise ValueError(f"correlation must be in [-1, 1], got {correlation}")
    u = (x - x.mean()) / x.std()
    v = generate(psd_function, x.size, spacing_m, rng, random_amplitude=random_amplitude)
    sigma_y = v.std()  # the realisation's own sd: it scatters as a measured one would
    if exact:
        v = v - (v @ u) / (u @ u) * u
    v = v / v.std()
    return mean + sigma_y * (correlation * u + np.sqrt(1.0 - correlation**2) * v)


# ---------------------------------------------------------------------------------------------- models
def thickness_psd(n_cpm, F, n0_cpm, H):
    """Collop & Cebon (1995) layer-thickness spectrum S_h(n) = F / (1 + (n/n0)^H)."""
    return F / (1.0 + (np.asarray(n_cpm) / n0_cpm) ** H)


def power_law_psd(n_cpm, C, w):
    """Profile spectrum S_z(n) = C n^(−w) (Collop & Cebon: w = 2.5; ISO 8608: w = 2)."""
    return C * np.asarray(n_cpm, dtype=float) ** (-w)


@dataclass(frozen=True)
class SpectralFit:
    """Fitted constants of `model`, their standard errors and ``method``; call it to evaluate the fit."""

    model: object
    params: dict[str, float]
    stderr: dict[str, float]
    method: str
    n_ordinates: int
    log_scale: tuple[str, ...] = ()  # parameters fitted as logarithms: their intervals are log-normal

    def interval(self, name: str, z: float = 1.96) -> tuple[float, float]:
        """Normal-approximation interval of parameter `name` (z = 1.96: 95 %), on the scale it was fitted."""
        v, s = self.params[name], self.stderr[name]
        if name in self.log_scale:
            with np.errstate(over="ignore"):  # a relative error above ~700 has no upper bound: inf
                return v * np.exp(-z * s / v), v * np.exp(z * s / v)
        return v - z * s, v + z * s

    def __call__(self, n_cpm):
        return self.model(n_cpm, **self.params)


def _spectra(spectra) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(spectra, Spectrum):
        spectra = [spectra]
    n = np.concatenate([s.wavenumber_cpm for s in spectra])
    g = np.concatenate([s.psd for s in spectra])
    keep = g > 0
    if keep.sum() < 3:
        raise ValueError("need at least 3 positive spectral ordinates to fit a spectral model")
    return n[keep], g[keep]


def _whittle(log_model, n, g, theta0):
    """Whittle maximum likelihood: minimise Σ [log S + I/S]. Each periodogram ordinate of a Gaussian series is
    S·χ²₂/2, so the Fisher information is Jᵀ J with J = ∂ log S / ∂θ: cov(θ) = (Jᵀ J)⁻¹, inverted on its
    eigenvectors; a parameter on a flat direction (eigenvalue ≤ 1e-12 of the largest: a clipped exponent, a
    corner frequency below the band) has no finite bound and gets an infinite variance."""

    def nll(theta):
        ls = log_model(n, theta)
        return np.sum(ls + g * np.exp(-ls))

    res = optimize.minimize(nll, theta0, method="BFGS", options={"gtol": 1e-8})
    theta = res.x
    eps = 1e-6 * np.maximum(1.0, np.abs(theta))
    jac = np.column_stack([(log_model(n, theta + e) - log_model(n, theta - e)) / (2 * e[i])
                           for i, e in enumerate(np.diag(eps))])
    lam, vec = np.linalg.eigh(jac.T @ jac)
    flat = ~(lam > 1e-12 * max(lam.max(), 0.0))
    cov = (vec[:, ~flat] / lam[~flat]) @ vec[:, ~flat].T
    loose = np.abs(vec[:, flat]).max(axis=1, initial=0.0) > 1e-8
    cov[loose, :] = cov[:, loose] = np.nan
    cov[loose, loose] = np.inf
    return theta, cov


def fit_power_law(spectra, method: str = "whittle", w: float | None = None) -> SpectralFit:
    """Fit S_z = C n^−w to one or several `Spectrum` (pooled ordinates); with `w` given, only C is fitted
    (Whittle: Ĉ = mean(I_j n_j^w), standard error of log Ĉ = 1/√N).

    ``method="whittle"`` (default): maximum likelihood for periodogram ordinates. ``"loglog"``: ordinary
    least squares of log G on log n — the "regression fit" of the seed paper — with the χ²₂ bias of a log
    periodogram (−γ_Euler) removed from log C. Standard errors from the Fisher information (Whittle) or from
    the OLS residuals (loglog).
    """
    n, g = _spectra(spectra)
    x = np.log(n)
    if w is not None:
        c = float(np.mean(g * n**w))
        return SpectralFit(power_law_psd, {"C": c, "w": float(w)}, {"C": c / np.sqrt(len(g)), "w": 0.0},
                           f"{method}, w fixed", len(g), ("C",))
    if method == "loglog":
        a = np.column_stack([np.ones_like(x), -x])
        coef, *_ = np.linalg.lstsq(a, np.log(g), rcond=None)
        resid = np.log(g) - a @ coef
        s2 = resid @ resid / (len(g) - 2)
        cov = s2 * np.linalg.inv(a.T @ a)
        log_c = coef[0] + EULER_GAMMA
        w, se_w, se_logc = coef[1], np.sqrt(cov[1, 1]), np.sqrt(cov[0, 0])
    elif method == "whittle":
        a = np.column_stack([np.ones_like(x), -x])
        start, *_ = np.linalg.lstsq(a, np.log(g), rcond=None)
        theta, cov = _whittle(lambda nn, t: t[0] - t[1] * np.log(nn), n, g, start + [EULER_GAMMA, 0])
        log_c, w = theta
        se_logc, se_w = np.sqrt(np.diag(cov))
    else:
        raise ValueError(f"method must be 'whittle' or 'loglog', got {method!r}")
    c = float(np.exp(log_c))
    return SpectralFit(power_law_psd, {"C": c, "w": float(w)}, {"C": c * float(se_logc), "w": float(se_w)},
                       method, len(g), ("C",))


def fit_thickness_spectrum(spectra, H_bounds=(0.5, 8.0)) -> SpectralFit:
    """Whittle fit of S_h = F / (1 + (n/n0)^H) to one or several `Spectrum`; standard errors of F, n0, H
    from the Fisher information (delta method for F and n0, fitted on log scales)."""
    n, g = _spectra(spectra)

    def log_model(nn, t):
        h = np.clip(t[2], *H_bounds)
        return t[0] - np.log1p(np.exp(h * (np.log(nn) - t[1])))

    # start: F from the low-wavenumber level, n0 at the geometric centre of the band, H = 2
    start = np.array([np.log(np.mean(g[n <= np.median(n)])) + EULER_GAMMA, np.mean(np.log(n)), 2.0])
    # the likelihood has shallow ridges in (n0, H): start the local search from the best point of a coarse grid
    grid = [np.array([start[0], n0, h]) for n0 in start[1] + np.linspace(-1.5, 1.5, 7) for h in (1.0, 2.0, 4.0)]
    nll = [np.sum(log_model(n, t) + g * np.exp(-log_model(n, t))) for t in grid]
    theta, cov = _whittle(log_model, n, g, grid[int(np.argmin(nll))])
    se = np.sqrt(np.diag(cov))
    F, n0, H = float(np.exp(theta[0])), float(np.exp(theta[1])), float(theta[2])
    return SpectralFit(thickness_psd, {"F": F, "n0_cpm": n0, "H": H},
                       {"F": F * float(se[0]), "n0_cpm": n0 * float(se[1]), "H": float(se[2])}, "whittle", len(g),
                       ("F", "n0_cpm"))


def log_spectral_error(spectra, psd_function) -> float:
    """RMS of log10(G_measured / G_model) over the ordinates, after removing the χ²₂ bias of a log
    periodogram (E[log10 I/S] = −γ_Euler / ln 10): 0 for a model that matches on average."""
    n, g = _spectra(spectra)
    r = np.log10(g / psd_function(n)) + EULER_GAMMA / np.log(10)
    return float(np.sqrt(np.mean(r**2)))


# ---------------------------------------------------------------------------------------------- open series
@dataclass(frozen=True)
class WelchSpectrum(Spectrum):
    """A Welch PSD of an open series: ordinates at j / segment length, each with about `dof` degrees of
    freedom (a χ²_dof / dof scatter about the true PSD, not the χ²₂ of one periodogram ordinate)."""

    dof: float = 2.0
    n_segments: int = 1


def welch(x, spacing_m: float, segment_points: int | None = None, overlap: float = 0.5) -> WelchSpectrum:
    """One-sided PSD of an open (non-periodic) series by Welch's method (Welch 1967): segments of
    `segment_points` (default: a quarter of the series, rounded down to even), overlapping by `overlap`, each
    linearly detrended and Hann-windowed, periodograms averaged. Units as `periodogram` (x² per cycle/m); the
    window's power is normalised out, so Σ G Δn estimates the detrended variance. The zero wavenumber is
    dropped. ``dof`` is the equivalent degrees of freedom per ordinate for Hann windows at 50 % overlap,
    ν = 2K / (1 + 2 ρ²(K−1)/K) with ρ = 0.167 the overlap correlation (Welch 1967; Percival & Walden 1993, §6.17) [verify]."""
    from scipy import signal

    x = _check_series(x, spacing_m)
    seg = segment_points or max(8, (x.size // 4) // 2 * 2)
    if not 8 <= seg <= x.size:
        raise ValueError(f"segment_points must be between 8 and the series length {x.size}, got {seg}")
    if not 0.0 <= overlap < 1.0:
        raise ValueError(f"overlap must be in [0, 1), got {overlap}")
    step = seg - int(round(overlap * seg))
    n, g = signal.welch(x, fs=1.0 / spacing_m, window="hann", nperseg=seg, noverlap=seg - step,
                        detrend="linear", scaling="density", return_onesided=True)
    k = 1 + (x.size - seg) // step
    rho = 0.167 if abs(overlap - 0.5) < 1e-9 else 0.0  # overlap correlation of Hann windows at 50 %
    dof = 2.0 * k / (1.0 + 2.0 * rho**2 * (k - 1) / k)
    return WelchSpectrum(n[1:], g[1:], seg * spacing_m, dof=float(dof), n_segments=int(k))
