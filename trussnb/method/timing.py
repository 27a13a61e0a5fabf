"""When each measurement was taken: rolling-shutter row times and the
frames' own stamps.

A rolling-shutter camera (every phone, most action cameras) exposes its rows
one after another: row v of the frame stamped t is exposed at

    t_v = t + readout · v / H                                          (RS)

(H rows, ``readout`` the time to read out the whole frame; the frame's stamp
is its first row's instant, the convention of :mod:`trussnb.synth.field_render`
and of Android's ``SENSOR_TIMESTAMP``). A point tracked at image row v is
therefore a sample of the structure's motion taken readout · v / H after its
frame's stamp. Points on different rows of the same frame are samples at
different instants, which skews the phase of a mode shape across the image
(at 8 Hz, 3 ms is 9° of phase) and biases Eq. 10's sample-by-sample fit.

:func:`to_frame_clock` moves each point's series onto its frames' stamps by
a fractional delay in the frequency domain (the phase correction exp(iωδ),
exact for a band-limited series; the series is mirrored first so that its
ends do not wrap). The delay of a point is its mean row's; the row moves by
a pixel or so with the structure, ~1/1000 of the readout (µs), which is
left out.

The readout time comes from the camera's data sheet, or is measured once
for a camera: film a vertical edge that moves sideways at a known image
speed c [px/s] (a pendulum, a turntable); the edge is drawn slanted by
c · readout over the frame's H rows, so readout = (horizontal shift of the
edge between its top and bottom rows) / c (the method of the field world's
test, ``tests/unit/synth/test_field_render.py``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["row_delays", "fractional_delay", "to_frame_clock", "frame_clock_report",
           "to_uniform_clock"]


def row_delays(v_px: np.ndarray, readout_s: float, height: int) -> np.ndarray:
    """Delay [s] of a sample taken on image row ``v_px`` after its frame's stamp (Eq. RS).

    Parameters
    ----------
    v_px : array_like
        Image rows [px] (any shape; NaN stays NaN).
    readout_s : float
        Readout time of the whole frame [s]; 0: a global shutter.
    height : int
        Rows of the frame.

    Returns
    -------
    ndarray
        ``readout_s · v_px / height`` [s], the shape of ``v_px``.
    """
    if readout_s < 0:
        raise ValueError(f"the readout time must be non-negative, got {readout_s}")
    if height <= 0:
        raise ValueError(f"the frame height must be positive, got {height}")
    return readout_s * np.asarray(v_px, float) / float(height)


def fractional_delay(x: np.ndarray, delay_samples: float) -> np.ndarray:
    """The series ``x`` (time first) evaluated ``delay_samples`` samples *earlier*:
    y[k] = x(k − delay), by the phase correction in the frequency domain.

    The series is extended by its mirror image (even symmetry, so no jump at
    either end) before the FFT; a linear trend is removed first and put back.
    Exact for a band-limited series; near the ends, where the mirror
    stands in for the unknown continuation, the error is that of a
    reflection (the ends are the least trustworthy samples of any record).

    Parameters
    ----------
    x : ndarray, shape (n, ...)
        Uniformly sampled series (NaN-free along time).
    delay_samples : float
        Positive: the output is the input delayed.

    Returns
    -------
    ndarray, shape (n, ...)
        The delayed series (a copy of ``x`` for a zero delay or fewer than 4 samples).
    """
    x = np.asarray(x, float)
    n = len(x)
    if n < 4 or delay_samples == 0:
        return x.copy()
    k = np.arange(n, dtype=float).reshape((n,) + (1,) * (x.ndim - 1))
    a = (x[-1] - x[0]) / (n - 1)
    trend = x[0] + a * k
    r = x - trend
    ext = np.concatenate([r, r[::-1]], axis=0)
    f = np.fft.rfftfreq(2 * n)
    shift = np.exp(-2j * np.pi * f * delay_samples).reshape((-1,) + (1,) * (x.ndim - 1))
    y = np.fft.irfft(np.fft.rfft(ext, axis=0) * shift, n=2 * n, axis=0)[:n]
    return y + x[0] + a * (k - delay_samples)


def to_frame_clock(displacement_px: np.ndarray, reference_uv: np.ndarray, fs: float,
                   readout_s: float, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Tracked pixel displacements moved from their rows' instants to the frames' stamps.

    Parameters
    ----------
    displacement_px : ndarray, shape (time, point, 2)
        Tracked displacement [px] (NaN: a point without a measurement).
    reference_uv : ndarray, shape (point, 2)
        The points' frame-0 positions [px]; row = v + the v displacement.
    fs : float
        Frame rate [1/s].
    readout_s : float
        The camera's readout time [s] (0: returned unchanged).
    height : int
        Rows of the frame.

    Returns
    -------
    displacement : ndarray, shape (time, point, 2)
        On the frames' stamps [px].
    delay_s : ndarray, shape (point,)
        Each point's delay after its frame's stamp [s] (Eq. RS, its mean row).
    """
    d = np.asarray(displacement_px, float)
    uv0 = np.asarray(reference_uv, float)
    if d.ndim != 3 or d.shape[1:] != (len(uv0), 2):
        raise ValueError(f"displacement_px must be (time, {len(uv0)}, 2), got {d.shape}")
    with np.errstate(invalid="ignore"):
        rows = uv0[None, :, 1] + d[:, :, 1]
        mean_row = np.array([np.nanmean(rows[:, i]) if np.isfinite(rows[:, i]).any()
                             else uv0[i, 1] for i in range(len(uv0))])
    delay = row_delays(mean_row, readout_s, height)
    out = d.copy()
    if readout_s == 0:
        return out, delay
    for i in range(d.shape[1]):
        series = d[:, i]
        if not np.isfinite(series).all():
            continue  # a point without a full measurement is left as tracked (NaN stays)
        # y[k] = x(t_k + δ) was taken δ after the stamp, so x(t_k) = y(k − δ·fs):
        # the tracked series delayed by δ·fs samples
        out[:, i] = fractional_delay(series, delay[i] * fs)
    return out, delay


def frame_clock_report(times: np.ndarray) -> dict:
    """What the frames' stamps say about the clock.

    Parameters
    ----------
    times : ndarray, shape (n,)
        The frames' stamps [s], increasing, at least 3.

    Returns
    -------
    dict
        ``fs`` (1 / the median period) [1/s], ``frames_dropped`` (missing
        captures: a gap of k periods counts k − 1), ``jitter_s`` (std of the
        periods about their nominal multiples), ``uniform`` (no drop and a
        jitter below 1 % of the period).
    """
    t = np.asarray(times, float)
    if t.ndim != 1 or len(t) < 3 or np.any(np.diff(t) <= 0):
        raise ValueError("frame stamps must be increasing, at least 3")
    d = np.diff(t)
    period = float(np.median(d))
    k = np.maximum(np.rint(d / period), 1)
    jitter = float(np.std(d - k * period))
    dropped = int(np.sum(k - 1))
    return {"fs": 1.0 / period, "frames_dropped": dropped, "jitter_s": jitter,
            "uniform": dropped == 0 and jitter < 0.01 * period}


def to_uniform_clock(y: np.ndarray, times: np.ndarray, fs: float | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Series sampled at the frames' stamps, resampled onto a uniform clock (item 5).

    Modal identification (Welch's FDD) assumes a uniform rate; a phone's
    variable-frame-rate video is not one (jitter, dropped frames). Each
    channel is interpolated by a cubic spline through its stamps onto
    t0 + k / fs over the record (a dropped frame is bridged by the spline,
    its two neighbours apart by two periods).

    Parameters
    ----------
    y : ndarray, shape (time, ...)
        Finite along time.
    times : ndarray, shape (time,)
        Stamps [s], increasing.
    fs : float, optional
        The uniform rate (default: 1 / the median period).

    Returns
    -------
    y_uniform : ndarray, shape (n, ...)
    t_uniform : ndarray, shape (n,)
    """
    from scipy.interpolate import CubicSpline

    t = np.asarray(times, float)
    fs = frame_clock_report(t)["fs"] if fs is None else float(fs)
    n = int(np.floor((t[-1] - t[0]) * fs + 1e-9)) + 1
    tu = t[0] + np.arange(n) / fs
    return CubicSpline(t, np.asarray(y, float), axis=0)(tu), tu
