"""Covariance-driven stochastic subspace identification (SSI-cov) and the automatic
picking of its stable poles into modes.

The method (Peeters & De Roeck 1999, §3; Van Overschee & De Moor 1996, ch. 3), on a
record y (N samples, l channels) at the rate fs:

1. *Output correlations* R_k = 1/(N − k) Σ_t y(t + k) y(t)ᵀ, k = 0 … 2i − 1
   (Peeters & De Roeck 1999, Eq. 9), by FFT (zero-padded, no wrap-around).
2. *Block Toeplitz matrix* T₁|ᵢ (li × li), block (p, q) = R_{i+p−q} (their
   Eq. 10). For the stochastic state-space model x(t+1) = A x(t) + w, y = C x + v,
   R_k = C A^(k−1) G, so T₁|ᵢ = Oᵢ Γᵢ: the observability matrix
   Oᵢ = [C; CA; …; CA^(i−1)] times the reversed controllability matrix (Eq. 11).
3. *SVD* T₁|ᵢ = U S Vᵀ; at model order n, Oₙ = Uₙ Sₙ^½ (Eq. 12); C is its first l
   rows and A solves the shift equation O↑ A = O↓ in least squares (Eq. 13).
   Every order comes from one QR factorisation U↑ = Q R (the fast multi-order
   scheme of Döhler & Mevel 2012): Aₙ = Sₙ^−½ Rₙ⁻¹ (QᵀU↓)ₙ Sₙ^½, and since the
   similarity does not change eigenvalues, the poles are those of
   Xₙ = Rₙ⁻¹ (QᵀU↓)ₙ (an n × n triangular solve) and the shapes Uₙ[:l] ψ.
4. *Poles*: μ an eigenvalue of Xₙ with Im μ > 0 (one of each conjugate pair),
   λ = fs ln μ, f = |λ| / 2π, ζ = −Re λ / |λ| (their Eq. 14); shape φ = C ψ.
   A positive real eigenvalue (drift, over-damped noise) is dropped. A *negative*
   real one, μ = −ρ, is a mode at the Nyquist frequency: a sampled mode whose damped
   frequency lies at or within a bandwidth of fs / 2 has its conjugate pair
   r e^(±iθ), θ → π, estimated as one or two real eigenvalues near −r; it is the
   pole λ = fs (ln ρ + iπ), f = fs √(1 + (ln ρ / π)²) / 2, ζ = −ln ρ / √(ln² ρ + π²),
   its shape real, and it goes through the same stabilisation and physical filter
   as any pole (an over-damped one, ρ ≲ 0.5, fails ζ < 0.2). On the SPEC truss's
   120-Hz records the 59.98-Hz mode beside V3 is such poles at 97–100 % of its
   cluster's orders (``docs/modal_identification.md``). The upper end of
   ``f_range``, where it is fs / 2 or beyond, is no limit (a damped pole there has
   f just above fs / 2).
5. *Stabilisation* (the stabilisation diagram): a pole of order n is stable when
   a pole of order n − step lies within :data:`STABILITY` — 1 % in frequency, 5 %
   in damping, MAC ≥ 0.98 (the usual criteria: Peeters & De Roeck 2001;
   Reynders, Houbrechts & De Roeck 2012).
6. *Physical filter*: 0 < ζ < 0.2 and the modal phase collinearity
   MPC = |φᵀφ|² / (φᴴφ)² ≥ 0.7 (Pappa, Elliott & Schenk 1993): a classically
   damped structure's shape is real up to one phase; noise poles' are not.
7. *Clustering* (Magalhães, Cunha & Caetano 2009; Reynders et al. 2012): the
   stable physical poles, distance d = |f₁ − f₂| / max(f₁, f₂) + (1 − MAC), average
   linkage cut at 0.03 (:data:`CLUSTERING`). A cluster is a mode when its poles come from at least
   ``min_fraction`` of the orders (one pole per order: the one nearest the
   cluster's median frequency); its frequency and damping are the medians, its
   shape the mean of the phase-aligned shapes. Two modes of one cluster cannot
   occur; two clusters of one mode (within 0.5 % and MAC ≥ 0.9) are merged.

Why this is written here on numpy/scipy and not taken from pyOMA2 (``pyoma-2``,
pinned; ``benchmarks/bench_ssi.py`` measures both on one record): pyOMA2's
``SSI`` (method ``cov_R``) builds the same Toeplitz matrix, and its ``SSI_fast``
the same QR multi-order scheme, but computes the correlations by 2i matrix
products, every order's poles in a Python loop with its mode-shape bookkeeping,
and offers no automatic clustering in its run: its ``Clustering`` (e.g.
``quick="hier_avg"``) takes 2.7 s on 8 channels × 13 000 samples (``bench_ssi.py
--clustering``: this module's whole run, clustering included, 0.08 s; pyOMA2's run
without modes 0.23 s), and its soft criteria label poles without grouping them. pyOMA2 remains the
reference the tests and the benchmark compare against.

Determinism: FFTs (pocketfft, one worker), LAPACK and BLAS held to one thread inside
:func:`ssi_poles` (:mod:`threadpoolctl`; OpenBLAS's threaded products round with the
thread count, :mod:`trussnb._reproducible`), average-linkage clustering
(:mod:`scipy.cluster`) on a fixed order of poles: the same numbers whatever the
thread count (tested with one and two BLAS threads).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft
from scipy import linalg as sla
from scipy.cluster import hierarchy
from scipy.spatial.distance import squareform

from trussnb.method.modal_basics import ModalIDError
from trussnb.method.modal_id._shapes import _real_shape

from threadpoolctl import threadpool_limits as _limits

__all__ = ["STABILITY", "PHYSICAL", "CLUSTERING", "SSIPoles", "SSIMode", "SSIResult",
           "ssi_poles", "cluster_modes", "ssi_cov", "block_rows_for"]

#: Stabilisation criteria between consecutive orders: relative frequency and damping
#: differences and the least MAC (Peeters & De Roeck 2001).
STABILITY = {"frequency": 0.01, "damping": 0.05, "mac": 0.98}
#: The physical filter: damping ratio range [1] and the least modal phase collinearity.
PHYSICAL = {"damping": (0.0, 0.2), "mpc": 0.7}
#: Clustering: the linkage cut (relative frequency + 1 − MAC) and the least fraction
#: of the model orders a mode's poles come from, chosen on tune records only (the
#: deck of ``benchmarks/bench_auto_modes.py``, seeds 1–10, and 20 random cases of
#: :func:`trussnb.synth.oma_records.random_modal_case`, seeds 1000–1019; never its
#: report seeds): cuts 0.02–0.1 and fractions 0.15–0.3 found 169–176 of the 180
#: modes with no spurious one; 0.03 keeps two modes of one shape 3 % apart apart.
CLUSTERING = {"max_distance": 0.03, "min_fraction": 0.2}
#: Largest Toeplitz side l·i chosen by default (its SVD is the costly step). On the
#: tune records (8 channels, 2–17 Hz at 100 Hz) 10 to 60 block rows gave the same
#: errors (they are the records' own: 0.1–0.3 % in frequency, 8–25 % in damping, rms).
_MAX_ROWS = 256


@dataclass(frozen=True)
class SSIPoles:
    """Every pole of an SSI-cov run over its model orders (the stabilisation diagram).

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    order : ndarray of int, shape (n_poles,)
        The model order of each pole.
    frequency : ndarray, shape (n_poles,)
        Undamped natural frequency |λ| / 2π [Hz].
    damping : ndarray, shape (n_poles,)
        Damping ratio −Re λ / |λ| [1].
    shape : ndarray of complex, shape (n_poles, ch)
        Mode shape C ψ [1], unit norm, its largest entry real and positive.
    mpc : ndarray, shape (n_poles,)
        Modal phase collinearity [1].
    stable : ndarray of bool, shape (n_poles,)
        Stable against the order before (:data:`STABILITY`).
    physical : ndarray of bool, shape (n_poles,)
        Passes the physical filter and lies in the frequency range.
    orders : ndarray of int
        The model orders computed.
    singular_values : ndarray
        Singular values of the block Toeplitz matrix [(unit of y)²].
    block_rows : int
        Block rows i of the Toeplitz matrix.
    fs : float
        Sampling rate [Hz].
    """

    order: np.ndarray
    frequency: np.ndarray
    damping: np.ndarray
    shape: np.ndarray
    mpc: np.ndarray
    stable: np.ndarray
    physical: np.ndarray
    orders: np.ndarray
    singular_values: np.ndarray
    block_rows: int
    fs: float


@dataclass(frozen=True)
class SSIMode:
    """One mode: a cluster of stable poles.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    frequency : float
        Median natural frequency of the cluster [Hz].
    damping : float
        Median damping ratio [1].
    shape : ndarray, shape (ch,)
        Real mode shape [1], unit norm, largest entry positive.
    shape_complex : ndarray of complex, shape (ch,)
        The mean phase-aligned complex shape [1], unit norm.
    mpc : float
        Its modal phase collinearity [1].
    n_poles : int
        Poles in the cluster (one per model order).
    frequency_spread : float
        Interquartile range of the cluster's frequencies over the median [1].
    damping_spread : float
        Interquartile range of its damping ratios over the median [1].
    members : ndarray of int
        The poles' indices into :class:`SSIPoles`.
    """

    frequency: float
    damping: float
    shape: np.ndarray
    shape_complex: np.ndarray
    mpc: float
    n_poles: int
    frequency_spread: float
    damping_spread: float
    members: np.ndarray


@dataclass(frozen=True)
class SSIResult:
    """An SSI-cov identification: its poles and the modes picked from them.

    Each parameter is kept as the attribute of the same name.

    Parameters
    ----------
    poles : SSIPoles
        Every pole over the orders.
    modes : list of SSIMode
        The modes, in ascending frequency.
    labels : ndarray of int, shape (n_poles,)
        Each pole's mode (index into ``modes``), −1 for none.
    """

    poles: SSIPoles
    modes: list
    labels: np.ndarray


def block_rows_for(fs: float, n_ch: int, f_min: float, max_order: int) -> int:
    """Default block rows i of the Toeplitz matrix.

    The correlations reach the lag 2i − 1: i ≥ fs / (2 f_min) covers half a
    period of the lowest frequency sought; at least max_order / l + 2 (the
    order cannot exceed the rows of O↑); at most :data:`_MAX_ROWS` / l rows in
    all (the SVD's cost), unless the order needs more.

    Parameters
    ----------
    fs : float
        Sampling rate [Hz].
    n_ch : int
        Channels l.
    f_min : float
        Lowest frequency sought [Hz], > 0.
    max_order : int
        Largest model order.

    Returns
    -------
    i : int
        Block rows.
    """
    need = int(np.ceil(max_order / n_ch)) + 2
    want = int(np.ceil(fs / (2.0 * f_min)))
    return int(max(need, min(want, _MAX_ROWS // n_ch)))


def _correlations(y: np.ndarray, n_lags: int) -> np.ndarray:
    """R_k = 1/(N − k) Σ_t y(t + k) y(t)ᵀ, k = 0 … n_lags − 1, shape (n_lags, l, l)."""
    n, n_ch = y.shape
    nfft = sfft.next_fast_len(n + n_lags, real=True)
    F = sfft.rfft(y, nfft, axis=0)
    R = np.empty((n_lags, n_ch, n_ch))
    for a in range(n_ch):          # one channel's row at a time: memory n × l, not n × l²
        R[:, a, :] = sfft.irfft(F[:, a:a + 1] * F.conj(), nfft, axis=0)[:n_lags]
    return R / (n - np.arange(n_lags))[:, None, None]


def _toeplitz(R: np.ndarray, i: int) -> np.ndarray:
    """T₁|ᵢ: block (p, q) = R_{i+p−q}, p, q = 0 … i − 1 (Peeters & De Roeck 1999, Eq. 10)."""
    n_ch = R.shape[1]
    p = np.arange(i)
    return R[i + p[:, None] - p[None, :]].transpose(0, 2, 1, 3).reshape(i * n_ch, i * n_ch)


def _unit_shapes(phi: np.ndarray) -> np.ndarray:
    """Rows scaled to unit norm, each rotated so its largest entry is real and positive."""
    k = np.argmax(np.abs(phi), axis=1)
    ph = phi[np.arange(len(phi)), k]
    phi = phi * (np.conj(ph) / np.abs(ph))[:, None]
    return phi / np.linalg.norm(phi, axis=1, keepdims=True)


def _mpc(phi: np.ndarray) -> np.ndarray:
    """Modal phase collinearity |φᵀφ|² / (φᴴφ)² of each row (Pappa et al. 1993)."""
    return np.abs(np.sum(phi * phi, 1)) ** 2 / np.sum(np.abs(phi) ** 2, 1) ** 2


def ssi_poles(y: np.ndarray, fs: float, *, block_rows: int | None = None,
              max_order: int | None = None, order_step: int = 2,
              f_range: tuple[float, float] | None = None,
              stability: dict | None = None, physical: dict | None = None) -> SSIPoles:
    """The poles of an SSI-cov identification over model orders (steps 1–6 of the
    module docstring).

    Parameters
    ----------
    y : array_like, shape (n_time, ch)
        The record, any unit; the mean of each channel is removed.
    fs : float
        Sampling rate [Hz].
    block_rows : int, optional
        Block rows i; None: :func:`block_rows_for` with the lower end of
        ``f_range`` (or 20 lines of an FFT of the whole record, fs·20/N).
    max_order : int, optional
        Largest model order n (even); None: 80, at most l·(i − 1).
    order_step : int, optional
        Step between the orders (2: one complex pair at a time).
    f_range : tuple of float, optional
        (lo, hi) [Hz] of the poles that may be physical; default (0, fs/2). A ``hi``
        of fs / 2 or more is no upper limit (a pole at the Nyquist frequency has f
        above fs / 2: step 4 of the module docstring).
    stability : dict, optional
        Overrides of :data:`STABILITY`.
    physical : dict, optional
        Overrides of :data:`PHYSICAL`.

    Returns
    -------
    poles : SSIPoles
        Every pole of every order, labelled stable and physical.

    Raises
    ------
    ModalIDError
        Fewer than 2 channels, a record too short for the block rows (fewer than
        10 · 2i samples), NaN samples, or an order below 2.
    """
    y = np.asarray(y, float)
    if y.ndim != 2 or y.shape[1] < 2:
        raise ModalIDError(f"SSI needs a record (time, channel) of at least 2 channels, got "
                           f"shape {y.shape}")
    if not np.isfinite(y).all():
        raise ModalIDError("the record has NaN or infinite samples")
    n, n_ch = y.shape
    st = {**STABILITY, **(stability or {})}
    ph = {**PHYSICAL, **(physical or {})}
    lo, hi = (0.0, fs / 2) if f_range is None else (float(f_range[0]), float(f_range[1]))
    n_max = 80 if max_order is None else int(max_order)
    if block_rows is None:
        f_min = lo if lo > 0 else 20.0 * fs / n
        block_rows = block_rows_for(fs, n_ch, f_min, n_max)
    i = int(block_rows)
    n_max = min(n_max, n_ch * (i - 1))
    if n_max < 2 or order_step < 1:
        raise ModalIDError(f"need a largest order >= 2 and a step >= 1, got {n_max}, "
                           f"{order_step}")
    if n < 20 * i:
        raise ModalIDError(f"the record has {n} samples: too short for {i} block rows "
                           f"(at least {20 * i})")
    with _limits(limits=1, user_api="blas"):
        return _poles(y - y.mean(0), fs, i, n_max, order_step, lo, hi, st, ph)


def _poles(y, fs, i, n_max, order_step, lo, hi, st, ph) -> SSIPoles:
    """Steps 1–6 of the module docstring on a zero-mean record (see :func:`ssi_poles`)."""
    n_ch = y.shape[1]
    R = _correlations(y, 2 * i)
    T = _toeplitz(R, i)
    U, s, _ = np.linalg.svd(T)
    Ou, Od = U[:-n_ch, :n_max], U[n_ch:, :n_max]
    Q, Rq = np.linalg.qr(Ou)
    M = Q.T @ Od
    C = U[:n_ch, :n_max]
    orders = np.arange(order_step, n_max + 1, order_step)
    orders = orders[orders >= 2]
    rows = []
    for k in orders:
        X = sla.solve_triangular(Rq[:k, :k], M[:k, :k])
        mu, psi = np.linalg.eig(X)
        mu, psi = mu.astype(complex), psi.astype(complex)    # eig is real if every μ is
        near_real = np.abs(mu.imag) <= 1e-12 * np.abs(mu)
        nyquist = near_real & (mu.real < 0)           # a mode at fs / 2 (step 4)
        keep = (mu.imag > 0) & ~near_real | nyquist
        if not keep.any():
            continue
        mu, psi, nyquist = mu[keep], psi[:, keep], nyquist[keep]
        lam = np.where(nyquist, np.log(np.abs(mu)) + 1j * np.pi, np.log(mu)) * fs
        order = np.argsort(np.abs(lam))
        lam, psi = lam[order], psi[:, order]
        rows.append((np.full(len(lam), k), lam, (C[:, :k] @ psi).T))
    order = np.concatenate([r[0] for r in rows])
    lam = np.concatenate([r[1] for r in rows])
    phi = _unit_shapes(np.concatenate([r[2] for r in rows]))
    freq = np.abs(lam) / (2 * np.pi)
    zeta = -lam.real / np.abs(lam)
    mpc = _mpc(phi)
    stable = np.zeros(len(freq), bool)
    starts = np.searchsorted(order, orders)
    ends = np.searchsorted(order, orders, side="right")
    for a in range(1, len(orders)):
        cur = slice(starts[a], ends[a])
        prev = slice(starts[a - 1], ends[a - 1])
        if cur.start == cur.stop or prev.start == prev.stop:
            continue
        f1, f0 = freq[cur][:, None], freq[prev][None, :]
        z1, z0 = zeta[cur][:, None], zeta[prev][None, :]
        m = np.abs(phi[cur].conj() @ phi[prev].T) ** 2
        ok = ((np.abs(f1 - f0) <= st["frequency"] * f1)
              & (np.abs(z1 - z0) <= st["damping"] * np.abs(z1))
              & (m >= st["mac"]))
        stable[cur] = ok.any(1)
    zlo, zhi = ph["damping"]
    # every discrete pole's damped frequency is at most fs / 2, but f = |λ| / 2π of a
    # damped one there (a Nyquist pole above all) lies above it: an upper limit at
    # fs / 2 or beyond is no limit
    below = (freq < hi) | (hi >= fs / 2)
    physical_ = (zeta > zlo) & (zeta < zhi) & (mpc >= ph["mpc"]) & (freq > lo) & below
    return SSIPoles(order, freq, zeta, phi, mpc, stable, physical_, orders, s, i, float(fs))


def cluster_modes(poles: SSIPoles, *, max_distance: float = CLUSTERING["max_distance"],
                  min_fraction: float = CLUSTERING["min_fraction"]) -> tuple[list, np.ndarray]:
    """The modes among the stable physical poles (step 7 of the module docstring).

    Parameters
    ----------
    poles : SSIPoles
        From :func:`ssi_poles`.
    max_distance : float, optional
        The average-linkage cut of d = |Δf| / max f + (1 − MAC) [1].
    min_fraction : float, optional
        Least fraction of the model orders a mode's poles come from [1] (and at
        least 3 poles).

    Returns
    -------
    modes : list of SSIMode
        In ascending frequency.
    labels : ndarray of int, shape (n_poles,)
        Each pole's mode (index into ``modes``), −1 for none.
    """
    labels = np.full(len(poles.frequency), -1)
    cand = np.flatnonzero(poles.stable & poles.physical)
    if len(cand) < 3:
        return [], labels
    f = poles.frequency[cand]
    phi = poles.shape[cand]
    mac = np.abs(phi.conj() @ phi.T) ** 2
    D = np.abs(f[:, None] - f[None, :]) / np.maximum(f[:, None], f[None, :]) + (1 - mac)
    np.fill_diagonal(D, 0.0)
    D = np.maximum(D, D.T)               # exact symmetry for squareform
    Z = hierarchy.linkage(squareform(D, checks=False), method="average")
    lab = hierarchy.fcluster(Z, max_distance, criterion="distance")
    need = max(3, int(np.ceil(min_fraction * len(poles.orders))))
    found = []
    for c in np.unique(lab):
        mem = cand[lab == c]
        fm = np.median(poles.frequency[mem])
        # one pole per order: the one nearest the cluster's median frequency
        best = {}
        for j in mem[np.argsort(np.abs(poles.frequency[mem] - fm), kind="stable")]:
            best.setdefault(int(poles.order[j]), j)
        mem = np.sort(np.fromiter(best.values(), int))
        if len(mem) < need:
            continue
        found.append(_mode_of(poles, mem))
    found.sort(key=lambda m: m.frequency)
    merged: list[SSIMode] = []
    for m in found:                       # two clusters of one mode
        if merged:
            p = merged[-1]
            same = (abs(m.frequency - p.frequency) <= 0.005 * m.frequency
                    and abs(np.vdot(m.shape_complex, p.shape_complex)) ** 2 >= 0.9)
            if same:                      # the better-supported cluster stands for both
                merged[-1] = max(p, m, key=lambda x: x.n_poles)
                continue
        merged.append(m)
    zlo, zhi = PHYSICAL["damping"]
    modes = [m for m in merged if zlo < m.damping < zhi]
    for k, m in enumerate(modes):
        labels[m.members] = k
    return modes, labels


def _mode_of(poles: SSIPoles, mem: np.ndarray) -> SSIMode:
    """The mode of a cluster's poles: medians, and the mean phase-aligned shape."""
    f, z = poles.frequency[mem], poles.damping[mem]
    fm, zm = float(np.median(f)), float(np.median(z))
    phi = poles.shape[mem]
    ref = phi[np.argmin(np.abs(f - fm))]
    rot = phi.conj() @ ref                              # align each to the reference
    mean = np.sum(phi * (rot / np.abs(rot))[:, None], 0)
    mean = _unit_shapes(mean[None, :])[0]
    q = lambda x: float(np.subtract(*np.percentile(x, [75, 25])))   # noqa: E731
    return SSIMode(fm, zm, _real_shape(mean), mean, float(_mpc(mean[None, :])[0]), len(mem),
                   q(f) / fm, q(z) / zm if zm > 0 else float("inf"), np.asarray(mem))


def ssi_cov(y: np.ndarray, fs: float, *, block_rows: int | None = None,
            max_order: int | None = None, order_step: int = 2,
            f_range: tuple[float, float] | None = None, stability: dict | None = None,
            physical: dict | None = None, clustering: dict | None = None) -> SSIResult:
    """SSI-cov and its automatic modes (:func:`ssi_poles`, then :func:`cluster_modes`).

    Parameters
    ----------
    y : array_like, shape (n_time, ch)
        The record, any unit.
    fs : float
        Sampling rate [Hz].
    block_rows, max_order, order_step, f_range, stability, physical
        As :func:`ssi_poles`.
    clustering : dict, optional
        Overrides of :data:`CLUSTERING` (``max_distance``, ``min_fraction``).

    Returns
    -------
    result : SSIResult
        The poles, the modes and each pole's mode.

    Raises
    ------
    ModalIDError
        As :func:`ssi_poles`.

    Examples
    --------
    Two modes 2 % apart, 1 % damping, at three channels (shapes orthogonal):

    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> from trussnb.method.modal_id import ssi_cov
    >>> fs, n = 50.0, 20000
    >>> rng = np.random.default_rng(0)
    >>> def mode(f, zeta=0.01):
    ...     w = 2 * np.pi * f / fs
    ...     r = np.exp(-zeta * w)
    ...     return lfilter([1.0], [1.0, -2 * r * np.cos(w), r * r], rng.standard_normal(n))
    >>> y = np.outer(mode(5.0), [1.0, 1.0, 1.0]) + np.outer(mode(5.1), [1.0, 0.0, -1.0])
    >>> [round(m.frequency, 2) for m in ssi_cov(y, fs, f_range=(1, 20)).modes]
    [5.0, 5.1]
    """
    poles = ssi_poles(y, fs, block_rows=block_rows, max_order=max_order,
                      order_step=order_step, f_range=f_range, stability=stability,
                      physical=physical)
    with _limits(limits=1, user_api="blas"):
        modes, labels = cluster_modes(poles, **(clustering or {}))
    return SSIResult(poles, modes, labels)
