"""Permutation nulls for `trace` that respect the dependence between rows.

A permutation test is exact when the rows are exchangeable under the null hypothesis. Rows measured along a
line, round a lap or over time are not: a smooth residual and a smooth candidate correlate by chance far more
often than shuffled rows suggest. Each scheme here rearranges the residual so that its own dependence is kept
and only its alignment with the candidates is broken:

``exchangeable``  uniform permutations (within each group when there are groups).
``within``        the same, groups required (e.g. per wheel path: a difference between groups is not tested).
``rotation``      each group is a closed lap with its rows in order; an independent random rotation per group.
                  Exact under exchangeability (the rotations are a subgroup of the permutations) and under any
                  stationary process round the lap (a toroidal-shift test).
``phase``         each group is a closed lap with its rows in order: random phases of its discrete Fourier
                  coefficients (the mean, and the Nyquist coefficient of an even lap up to its sign, kept), an
                  independent set per group. The surrogate keeps the lap's periodogram, so its circular
                  autocorrelation exactly; a rotation is the special case of phases linear in the frequency.
                  Exact for a stationary Gaussian field round the lap, whose Fourier coefficients are
                  independent with uniform phases (Theiler et al. 1992): a rotation has only as many
                  arrangements as rows, so a candidate that lives on one lap cannot reach p < 1/rows under it;
                  random phases can. Rows must carry the same noise variance round the lap.
``block``         each group is an ordered open line (epochs, intervals, distance): a circular block
                  permutation: the line is wrapped into a circle, cut at a random offset into blocks of
                  `block_length` rows, and the blocks are put in a random order (Politis & Romano 1992's
                  circular blocks, used here for a permutation rather than a bootstrap). Dependence within a
                  block is kept; with one block (block length ≥ rows) it is a rotation, with blocks of one row
                  an exchangeable permutation.
``spectral``      each group is an ordered open line: random sign flips of the coefficients of its orthonormal
                  DCT-II (the even extension's Fourier series), the mean (coefficient 0) kept. The surrogate has
                  the line's own power spectrum, so a smooth residual stays exactly as smooth and only its
                  alignment with the candidates is random: phase-randomised surrogates (Theiler, Eubank, Longtin,
                  Galdrikian & Farmer 1992, Physica D 58, 77-94) in the cosine basis, which has no wrap-around
                  jump at the ends of an open line (the end-point artefact of Fourier surrogates, Schreiber &
                  Schmitz 2000, Physica D 142, 346-382). The DCT-II is asymptotically the eigenbasis of a
                  stationary covariance (Ahmed, Natarajan & Rao 1974; exactly so for a Gaussian series with the
                  reflected boundary), whose coefficients are then independent and symmetric about zero, so every
                  sign pattern is equally likely under the null: the test is exact there (the randomisation
                  hypothesis, Hoeffding 1952) and, unlike a block scheme, needs no block length and reaches small
                  p-values on short lines (2^(n−1) patterns). Rows must carry the same noise variance along the
                  line: a flip spreads one noisy row over the line (leave out a start-up row that is noisier).
                  The price of keeping the spectrum: an effect's own power is in it, so a smooth cause that
                  dominates a short line is weighed against rearrangements as smooth as itself and its
                  p-value stays modest (a linear trend explaining 75 % of 25 rows: p ≈ 0.2; a temperature
                  effect at a signal-to-noise ratio of 1 or 2 on CAPTIF's 25 intervals: p = 0.01-0.4): on one
                  short smooth line a smooth cause and a smooth hidden series cannot be told apart.
``panel``         unit × time rows (station × epoch, section × year): each draw moves whole units (each
                  unit's series intact; exchangeable, rotated round a lap or block-permuted along a line, within
                  their group) and rearranges the time axis by one circular block permutation applied to every
                  unit alike (``time_scheme="block"``), or by one set of DCT sign flips applied to every unit's
                  series alike (``time_scheme="spectral"``: the flips act on the vector of the units'
                  coefficients at each frequency, so the correlation between units at one time is kept, as in
                  multivariate surrogates, Prichard & Theiler 1994, Phys. Rev. Lett. 73, 951). A smooth hidden
                  field over the units and a smooth hidden series in time are both kept, and so is any
                  correlation between units at one time.
``cluster``       rows in clusters that share a hidden value (the gauges of one station, the lanes of one
                  section): each draw permutes whole clusters among the clusters of equal size in their group
                  and shuffles the rows within each cluster. Under the null the clusters are exchangeable and so
                  are the rows of one cluster (studentised where their classes differ in spread), so the
                  test is exact there; a hidden value per cluster moves with its cluster, so a candidate that is
                  constant within clusters is tested against the clusters (a cluster-level, or "between",
                  stratum: as many independent values as clusters, not rows), and a candidate that varies within
                  clusters against the within-cluster shuffles (the "within" stratum, free of the hidden value).
                  Westfall & Young's max-statistic over both at once keeps the family-wise level (a split-plot
                  design's two error strata; Anderson & ter Braak 2003, J. Stat. Comput. Simul. 73, 85-113, on
                  permuting whole plots and within plots).

The block length, unless given, comes from the residual's autocorrelation (`block_length`): the shortest
block that keeps the shortfall of the null variance within 5 %, with the autocorrelation estimated by the
flat-top lag window and the automatic lag choice of Politis & White (2004), Econometric Reviews 23(1) 53-70.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.fft import dct, idct

SCHEMES = ("exchangeable", "within", "rotation", "phase", "block", "spectral", "panel", "cluster")
UNIT_SCHEMES = ("exchangeable", "rotation", "block")
TIME_SCHEMES = ("block", "spectral")

#: series shorter than this are rotated whole: their autocorrelation is too uncertain to rule dependence out
#: (the band ±2 √(log10 n / n) of `block_length` is ±0.37 at n = 50)
MIN_SERIES_FOR_ACF = 50
#: largest relative shortfall of the null variance a block length may cause (see `block_length`)
BLOCK_BIAS = 0.05
#: fewest blocks a block permutation may have; with fewer the null rests on too few pieces and a rotation is used
MIN_BLOCKS = 10


# --------------------------------------------------------------------------------------------------------------
# block length


def _flat_top(t: np.ndarray) -> np.ndarray:
    """Politis & Romano (1995) trapezoidal flat-top lag window: 1 for |t| ≤ 1/2, 2(1 − |t|) to |t| = 1."""
    a = np.abs(t)
    return np.where(a < 0.5, 1.0, np.where(a <= 1.0, 2.0 * (1.0 - a), 0.0))


def autocovariance(x: np.ndarray, codes: np.ndarray, max_lag: int) -> np.ndarray:
    """Autocovariance at lags 0..max_lag pooled over the groups of `codes` (rows in order within each group,
    groups contiguous), each group centred on its own mean: Σ_g Σ_t x_t x_{t+k} / Σ_g n_g."""
    x = np.asarray(x, float)
    out = np.zeros(max_lag + 1)
    xc = x.copy()
    for g in np.unique(codes):
        m = codes == g
        xc[m] -= xc[m].mean()
    for k in range(max_lag + 1):
        same = codes[k:] == codes[: x.size - k]
        out[k] = np.sum(xc[k:][same] * xc[: x.size - k][same]) / x.size
    return out


def block_length(x, codes=None, bias: float = BLOCK_BIAS) -> tuple[int, str]:
    """Automatic block length for ordered rows, from the autocorrelation of `x` pooled over the groups.

    A circular block permutation keeps the covariance of pairs of rows inside a block and loses it for pairs a
    boundary splits, a share min(|k|/b, 1) of the pairs at lag k. The null variance of a candidate's cross
    product with the residual then falls short by the bias of the block estimate of the long-run variance,
    −G/(b g) relatively, with G = Σ_k |k| R(k) and g = Σ_k R(k) (Künsch 1989; the bias term of the block
    variance estimators in Politis & White 2004, §2, the same for every block scheme), when the candidate is
    smoother than the residual (the worst case). The rule takes the smallest b that keeps that bias within `bias` (5 %):
    b = ⌈Ĝ / (bias · ĝ)⌉, with Ĝ and ĝ estimated as Politis & White (2004, §3.2, Remark 2.3) do: flat-top
    lag window λ up to M = min(2 m̂, ⌈√n⌉ + K_N), m̂ the smallest lag after which K_N = max(5, √log10 n)
    consecutive autocorrelations lie inside ±2 √(log10 n / n); |R̂(k)| in Ĝ, so that a negative lag does not
    shorten the blocks. (PW's own MSE-optimal length, b = (2Ĝ²/D̂)^{1/3} n^{1/3} with D̂ = (4/3) ĝ², balances
    this bias against the variance of a bootstrap estimate; it is shorter, and on 150 rows of AR(1) noise with
    φ = 0.8 let 11 % through at alpha = 0.05 and 2.7 % at 0.01 in our checks: a test needs the bias bound.)
    With fewer than `MIN_BLOCKS` blocks the permutation null rests on too few pieces (three blocks of a smooth
    series let 6 % through at alpha = 0.01), so the line is rotated whole, as are series shorter than
    `MIN_SERIES_FOR_ACF` rows. n is the median group length. Returns (length, a sentence saying why).
    """
    x = np.asarray(x, float)
    codes = np.zeros(x.size, int) if codes is None else np.asarray(codes)
    n = int(np.median(np.bincount(np.unique(codes, return_inverse=True)[1])))
    if n < MIN_SERIES_FOR_ACF:
        return n, f"one block of {n} rows, a rotation (fewer than {MIN_SERIES_FOR_ACF} rows to estimate an autocorrelation)"
    k_n = max(5, math.ceil(math.sqrt(math.log10(n))))
    m_max = min(math.ceil(math.sqrt(n)) + k_n, n - 1)
    acv = autocovariance(x, codes, m_max)
    if acv[0] <= 0:
        return 1, "constant residual: blocks of one row"
    inside = np.abs(acv[1:] / acv[0]) < 2.0 * math.sqrt(math.log10(n) / n)
    m_hat = next((m for m in range(m_max - k_n + 1) if inside[m:m + k_n].all()), None)
    if m_hat is None:
        significant = np.flatnonzero(~inside)
        m_hat = int(significant[-1]) + 1 if significant.size else 0
    big_m = min(2 * m_hat, m_max)
    if big_m == 0:
        return 1, "no significant autocorrelation (Politis-White m = 0): blocks of one row"
    k = np.arange(-big_m, big_m + 1)
    lam, r = _flat_top(k / big_m), acv[np.abs(k)]
    g_hat, g0 = float(np.sum(lam * np.abs(k) * np.abs(r))), float(np.sum(lam * r))
    length = n if g0 <= 0 else max(1, math.ceil(g_hat / (bias * g0)))
    why = f"bias bound {bias:.0%}: G/g = {g_hat / g0 if g0 > 0 else float('inf'):.3g} rows, m = {m_hat}, M = {big_m}"
    if length * MIN_BLOCKS > n:
        return n, f"one block of {n} rows, a rotation (fewer than {MIN_BLOCKS} blocks of {length}; {why})"
    return length, f"blocks of {length} of {n} rows ({why})"


# --------------------------------------------------------------------------------------------------------------
# draws


def _group_starts(codes: np.ndarray):
    """For integer `codes` non-decreasing from 0: first row and size of each group."""
    sizes = np.bincount(codes)
    return np.concatenate([[0], np.cumsum(sizes)[:-1]]), sizes


def block_draws(rng: np.random.Generator, b: int, codes: np.ndarray, block: np.ndarray) -> np.ndarray:
    """(b, n) source rows of `b` circular block permutations within contiguous groups.

    `codes`: integer group of each row (0, 1, …, non-decreasing); `block`: block length of each group. Each
    group's rows are read as a circle from a random offset, cut into blocks of its length (the last shorter)
    and the blocks are laid out in a random order. Sorting the rows by (group, rank of their block, position
    from the offset) gives the new order in one argsort."""
    starts, sizes = _group_starts(codes)
    n, n_groups = codes.size, sizes.size
    block = np.minimum(np.maximum(np.asarray(block, int), 1), sizes)
    if np.all(block == 1):  # exchangeable within groups: shuffle each group's slice
        out = np.array(np.broadcast_to(np.arange(n), (b, n)))
        for s0, size in zip(starts, sizes):
            out[:, s0:s0 + size] = rng.permuted(out[:, s0:s0 + size], axis=1)
        return out
    n_blocks = -(-sizes // block)
    local = np.arange(n) - starts[codes]
    offset = (rng.random((b, n_groups)) * sizes).astype(np.int64)
    if np.all(block == sizes):  # one block per group: a rotation
        return starts[codes][None, :] + (local[None, :] + offset[:, codes]) % sizes[codes]
    pos = (local[None, :] - offset[:, codes]) % sizes[codes]
    blk = pos // block[codes]
    nb_max = int(n_blocks.max())
    keys = rng.random((b, n_groups, nb_max))
    keys[:, np.arange(nb_max)[None, :] >= n_blocks[:, None]] = 2.0  # padding blocks sort last
    rank = np.argsort(np.argsort(keys, axis=2), axis=2)
    r = rank[np.arange(b)[:, None], codes[None, :], blk]
    key = (codes[None, :].astype(np.int64) * nb_max + r) * n + pos
    return np.argsort(key, axis=1)


class SpectralDraws:
    """`b` spectral rearrangements of a residual: source rows ``rows`` (b, n) (whole units moved, or the
    identity) and then random signs ``signs`` (b, n) of the orthonormal DCT-II coefficients of each line (the
    rows ``starts[i] : starts[i] + sizes[i]``; coefficient k of a line at its row k, coefficient 0 kept +1).
    ``apply(e)`` gives the (b, n) rearranged residuals; each is an orthogonal transform of `e`, so its sum of
    squares is eᵀe, as for a permutation."""

    def __init__(self, rows: np.ndarray, signs: np.ndarray, starts: np.ndarray, sizes: np.ndarray):
        self.rows, self.signs, self.starts, self.sizes = rows, signs, np.asarray(starts), np.asarray(sizes)
        self.shape = rows.shape

    def apply(self, e: np.ndarray) -> np.ndarray:
        E = np.asarray(e, float)[self.rows]
        b, n = E.shape
        if np.all(self.sizes == self.sizes[0]) and np.array_equal(self.starts, np.arange(0, n, self.sizes[0])):
            shape = (b, self.sizes.size, int(self.sizes[0]))  # equal contiguous lines: one batched transform
            C = dct(E.reshape(shape), type=2, norm="ortho", axis=2)
            return idct(self.signs.reshape(shape) * C, type=2, norm="ortho", axis=2).reshape(b, n)
        out = np.empty_like(E)
        for s0, m in zip(self.starts, self.sizes):
            seg = slice(int(s0), int(s0 + m))
            out[:, seg] = idct(self.signs[:, seg] * dct(E[:, seg], type=2, norm="ortho", axis=1), type=2,
                               norm="ortho", axis=1)
        return out


class PhaseDraws:
    """`b` random-phase rearrangements of closed laps (the ``phase`` scheme): the discrete Fourier coefficient
    k of each lap (rows ``starts[i] : starts[i] + sizes[i]``) turned by the angle 2π ``u[:, start + k]`` (u in
    [0, 1), shape (b, n)), the mean kept and the Nyquist coefficient of an even lap multiplied by ±1 (sign of
    u − 1/2). Each is an orthogonal transform of the lap (Parseval), so the sum of squares is kept, as for a
    permutation."""

    def __init__(self, u: np.ndarray, starts: np.ndarray, sizes: np.ndarray):
        self.u, self.starts, self.sizes = u, np.asarray(starts), np.asarray(sizes)
        self.shape = u.shape

    def apply(self, e: np.ndarray) -> np.ndarray:
        e = np.asarray(e, float)
        out = np.empty(self.shape)
        for s0, m in zip(self.starts.astype(int), self.sizes.astype(int)):
            C = np.fft.rfft(e[s0:s0 + m])[None, :]
            turn = np.exp(2j * np.pi * self.u[:, s0:s0 + C.shape[1]])
            turn[:, 0] = 1.0
            if m % 2 == 0:
                turn[:, -1] = np.where(self.u[:, s0 + C.shape[1] - 1] < 0.5, -1.0, 1.0)
            out[:, s0:s0 + m] = np.fft.irfft(C * turn, n=m, axis=1)
        return out


def rearranged(e: np.ndarray, draws) -> np.ndarray:
    """The (b, n) rearranged residuals of a chunk of draws: source rows (a permutation scheme),
    `SpectralDraws` or `PhaseDraws`."""
    return draws.apply(e) if isinstance(draws, (SpectralDraws, PhaseDraws)) else e[draws]


def _random_signs(rng: np.random.Generator, b: int, sizes: np.ndarray) -> np.ndarray:
    """(b, Σ sizes) random ±1 per coefficient of each line, coefficient 0 (the line's mean) kept +1."""
    signs = rng.choice(np.array([-1.0, 1.0]), size=(b, int(np.sum(sizes))))
    signs[:, np.concatenate([[0], np.cumsum(sizes)[:-1]])] = 1.0
    return signs


def _every_sign(sizes) -> np.ndarray:
    """Every sign pattern of the coefficients of lines of `sizes` (coefficient 0 of each kept +1)."""
    per_line = [np.array([(1.0,) + combo for combo in itertools.product((1.0, -1.0), repeat=int(m) - 1)])
                for m in sizes]
    return np.array([np.concatenate(c) for c in itertools.product(*per_line)])


def _enumerate_groups(codes: np.ndarray, per_group) -> np.ndarray:
    """Every combination of per-group arrangements (`per_group(size)` lists one group's local orders) as
    (N, n) source rows."""
    starts, sizes = _group_starts(codes)
    options = [np.asarray(per_group(int(s))) + s0 for s0, s in zip(starts, sizes)]
    return np.array([np.concatenate(combo) for combo in itertools.product(*options)])


@dataclass(frozen=True)
class Null:
    """A permutation null on rows laid out by group (and for a panel by unit, then time).

    ``codes``: base-model group of each row (0, 1, …, contiguous); ``block``: block length per group (1 =
    exchangeable, the group size = rotation); for a panel ``panel = (unit_codes, unit_block, n_times,
    time_block)`` with rows ordered unit-major (row = unit · n_times + time). ``spectral``: the lines (each
    group, or for a panel the time axis) get DCT sign flips instead of blocks (`SpectralDraws`). ``clusters``:
    cluster of each row (0, 1, …, contiguous, each within one group) for the ``cluster`` scheme."""

    scheme: str
    codes: np.ndarray
    block: np.ndarray
    description: str
    panel: tuple | None = None
    spectral: bool = False
    clusters: np.ndarray | None = None
    phases: bool = False

    @property
    def log10_size(self) -> float:
        """log10 of the number of distinct arrangements the scheme can draw (an upper bound for blocks)."""
        def blocks(sizes, block):
            nb = -(-sizes // np.minimum(np.maximum(block, 1), sizes))
            # a rotation of a one-block group has n offsets; otherwise offsets × orders of the blocks
            return float(sum(math.log10(s) if k == 1 else min(math.lgamma(s + 1), math.log(s) + math.lgamma(k + 1)) / math.log(10)
                             for s, k in zip(sizes, nb)))
        flips = lambda sizes: float(np.sum(np.asarray(sizes) - 1)) * math.log10(2.0)
        if self.phases:  # a continuum of arrangements
            return math.inf
        if self.clusters is not None:
            sizes, strata = _cluster_strata(self.codes, self.clusters)
            fact = lambda m: math.lgamma(m + 1) / math.log(10)
            return float(sum(fact(m) for m in np.bincount(strata)) + sum(fact(m) for m in sizes))
        if self.panel is None:
            sizes = np.bincount(self.codes)
            return flips(sizes) if self.spectral else blocks(sizes, self.block)
        unit_codes, unit_block, n_times, time_block = self.panel
        return blocks(np.bincount(unit_codes), unit_block) + (
            flips([n_times]) if self.spectral else blocks(np.array([n_times]), np.array([time_block])))

    def _lines(self):
        """(starts, sizes) of the lines the spectral flips act on: each group, or each unit of a panel."""
        if self.panel is None:
            return _group_starts(self.codes)
        n_units, n_times = self.panel[0].size, self.panel[2]
        return np.arange(n_units) * n_times, np.full(n_units, n_times)

    def draws(self, rng: np.random.Generator, b: int):
        """(b, n) source rows of `b` random arrangements (`SpectralDraws` for a spectral scheme)."""
        if self.clusters is not None:
            return cluster_draws(rng, b, self.codes, self.clusters)
        if self.phases:
            return PhaseDraws(rng.random((b, self.codes.size)), *_group_starts(self.codes))
        if self.panel is None:
            if self.spectral:
                starts, sizes = self._lines()
                rows = np.array(np.broadcast_to(np.arange(self.codes.size), (b, self.codes.size)))
                return SpectralDraws(rows, _random_signs(rng, b, sizes), starts, sizes)
            return block_draws(rng, b, self.codes, self.block)
        unit_codes, unit_block, n_times, time_block = self.panel
        units = block_draws(rng, b, unit_codes, unit_block)
        if self.spectral:  # whole units moved, then one sign pattern for every unit's series
            rows = (units[:, :, None] * n_times + np.arange(n_times)[None, None, :]).reshape(b, -1)
            signs = np.tile(_random_signs(rng, b, np.array([n_times])), (1, unit_codes.size))
            return SpectralDraws(rows, signs, *self._lines())
        times = block_draws(rng, b, np.zeros(n_times, int), np.array([time_block]))
        return (units[:, :, None] * n_times + times[:, None, :]).reshape(b, -1)

    def enumerate(self, limit: int):
        """Every arrangement as (N, n) source rows when the scheme is a rotation or an exchangeable permutation
        (within groups) with at most `limit` of them, or every sign pattern of a spectral scheme whose units
        do not move; else None (then p-values are Monte Carlo)."""
        if self.clusters is not None or self.log10_size > math.log10(max(limit, 1)):
            return None
        if self.spectral:
            if self.panel is not None and np.any(np.bincount(self.panel[0]) > 1):
                return None
            starts, sizes = self._lines()
            if self.panel is None:
                signs = _every_sign(sizes)
            else:
                signs = np.tile(_every_sign([self.panel[2]]), (1, sizes.size))
            rows = np.array(np.broadcast_to(np.arange(self.codes.size), signs.shape))
            return SpectralDraws(rows, signs, starts, sizes)
        if self.panel is not None:
            return None
        sizes = np.bincount(self.codes)
        block = np.minimum(np.maximum(self.block, 1), sizes)
        if np.all(block == sizes):
            return _enumerate_groups(self.codes, lambda s: [np.roll(np.arange(s), -k) for k in range(s)])
        if np.all(block == 1):
            return _enumerate_groups(self.codes, lambda s: list(itertools.permutations(range(s))))
        return None


def _cluster_strata(codes: np.ndarray, clusters: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Size of each cluster and its stratum (clusters of one group and one size may trade places)."""
    sizes = np.bincount(clusters)
    group = np.zeros(sizes.size, int)
    group[clusters] = codes
    return sizes, pd.factorize(group * (sizes.max() + 1) + sizes)[0]


def cluster_draws(rng: np.random.Generator, b: int, codes: np.ndarray, clusters: np.ndarray) -> np.ndarray:
    """(b, n) source rows of `b` cluster permutations (the ``cluster`` scheme): every cluster takes the place
    of a random cluster of its stratum (`_cluster_strata`), its rows in a random order. `clusters`: integer
    cluster of each row, contiguous."""
    sizes, strata = _cluster_strata(codes, clusters)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    source = np.empty((b, sizes.size), int)  # the cluster whose rows go to each cluster's place
    for s in range(strata.max() + 1):
        members = np.flatnonzero(strata == s)
        source[:, members] = rng.permuted(np.broadcast_to(members, (b, members.size)), axis=1)
    # a random order of each cluster's own rows: sort the rows by cluster, then by a random key
    shuffled = np.argsort(clusters[None, :] + rng.random((b, clusters.size)), axis=1)
    local = shuffled - starts[clusters][None, :]
    return starts[source[:, clusters]] + local


def _group_blocks(scheme: str, sizes: np.ndarray, residual, codes, length) -> tuple[np.ndarray, str]:
    """Block length of each group under `scheme` (1 = exchangeable, the group size = rotation) and why."""
    if scheme in ("exchangeable", "within"):
        return np.ones(sizes.size, int), "exchangeable" + (" within each group" if sizes.size > 1 else "")
    if scheme == "rotation":
        return sizes.copy(), "an independent random rotation of each lap"
    if length is None:
        length, why = block_length(residual, codes)
    else:
        length, why = int(length), f"block length {int(length)} rows (given)"
    return np.full(sizes.size, length), "circular block permutation of each ordered line, " + why


SPECTRAL_TEXT = "random sign flips of the DCT-II coefficients (mean kept)"


def make_null(scheme: str, codes: np.ndarray, residual: np.ndarray, *, length=None, panel=None,
              unit_scheme: str = "exchangeable", time_scheme: str = "block", clusters=None) -> Null:
    """The null of `scheme` for rows laid out by group (`codes`, contiguous, rows in order along each group's
    line or lap); `residual` (same layout) sets the automatic block length.

    ``panel``: `panel = (unit_groups, n_times)`: rows ordered unit-major (row = unit · n_times + time), balanced;
    `unit_groups` the group of each unit. Units move within their group by `unit_scheme`; the time axis by one
    circular block permutation whose length is the larger of the Politis-White lengths of the common series
    (the mean over units) and of the units' own series (less the common one), so both a hidden series shared by
    all units and each unit's own persistence are kept; with ``time_scheme="spectral"`` by one set of DCT sign
    flips for every unit instead (no block length). `length`: None (automatic), an int, or for a panel a pair
    (units, epochs). ``clusters``: the cluster of each row for ``scheme="cluster"`` (contiguous codes)."""
    if scheme not in SCHEMES:
        raise ValueError(f"null={scheme!r}: expected one of {', '.join(SCHEMES)}")
    if time_scheme not in TIME_SCHEMES:
        raise ValueError(f"time_scheme={time_scheme!r}: expected one of {', '.join(TIME_SCHEMES)}")
    codes = np.asarray(codes, int)
    sizes = np.bincount(codes)
    if isinstance(length, str) and length == "auto":
        length = None
    if scheme == "spectral":
        return Null(scheme, codes, sizes.copy(), f"{SPECTRAL_TEXT} of each ordered line", spectral=True)
    if scheme == "phase":
        return Null(scheme, codes, sizes.copy(), "random phases of the Fourier coefficients (mean and periodogram "
                    "kept) of each wheel path's lap, independently", phases=True)
    if scheme == "cluster":
        if clusters is None:
            raise ValueError("null='cluster' needs the cluster of each row (units=)")
        clusters = np.asarray(clusters, int)
        n_clusters = int(clusters.max()) + 1
        return Null(scheme, codes, np.ones(sizes.size, int),
                    f"{n_clusters} clusters of {clusters.size} rows permuted whole within their group (among "
                    f"clusters of equal size), rows shuffled within each cluster", clusters=clusters)
    if scheme != "panel":
        block, why = _group_blocks(scheme, sizes, residual, codes, length)
        return Null(scheme, codes, block, why)
    if unit_scheme not in UNIT_SCHEMES:
        raise ValueError(f"unit_scheme={unit_scheme!r}: expected one of {', '.join(UNIT_SCHEMES)}")
    unit_groups, n_times = np.asarray(panel[0], int), int(panel[1])
    n_units = unit_groups.size
    grid = np.asarray(residual, float).reshape(n_units, n_times)
    l_units, l_time = length if isinstance(length, (tuple, list)) else (length, length)
    spectral = time_scheme == "spectral"
    if spectral:
        l_time, why_t = n_times, f"epochs: one set of {SPECTRAL_TEXT} of every unit's series of {n_times}"
    elif l_time is None:
        common = grid.mean(axis=0)
        l_common = block_length(common)[0]
        l_own = block_length((grid - common).ravel(), np.repeat(np.arange(n_units), n_times))[0]
        l_time = max(l_common, l_own)
        why_t = (f"epochs: circular blocks of {l_time} of {n_times} (common series {l_common}, "
                 f"units' own series {l_own})")
    else:
        why_t = f"epochs: circular blocks of {int(l_time)} of {n_times} (given)"
    u_block, why_u = _group_blocks(unit_scheme, np.bincount(unit_groups), grid.mean(axis=1), unit_groups, l_units)
    text = f"panel of {n_units} units x {n_times} epochs; whole units {why_u}; {why_t}"
    return Null("panel", codes, np.ones(sizes.size, int), text, panel=(unit_groups, u_block, n_times, int(l_time)),
                spectral=spectral)
