"""Frame timing of a phone's variable-frame-rate video: capture jitter and dropped
frames (:func:`frame_times`, :class:`FrameTimes`)."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from trussnb.synth.site._seeding import _S_FRAMES, _rng

__all__ = ["FrameTimes", "frame_times"]

_FRAME_CHUNK = 4096      # nominal captures per seeded chunk of frame_times


class FrameTimes(NamedTuple):
    """What :func:`frame_times` returns: ``times, dropped = frame_times(...)``."""

    times: np.ndarray     #: capture time of every stored frame [s], increasing
    dropped: np.ndarray   #: nominal capture indices that were dropped (below the last stored)

    @property
    def index(self) -> np.ndarray:
        """Nominal capture index k of every stored frame (its time ≈ k / fps)."""
        n = len(self.times) + len(self.dropped)
        return np.delete(np.arange(n), self.dropped)


def frame_times(n_frames: int, fps: float, *, seed: int, jitter_std_s: float = 5.0e-4,
                drop_rate: float = 2.0e-3) -> FrameTimes:
    """Capture times of the frames a phone's variable-frame-rate (VFR) video holds.

    Nominal capture k happens at k / fps plus a white timing jitter
    (Gaussian of std ``jitter_std_s``, truncated at ±0.45 / fps so the
    order never changes); each capture is dropped with probability
    ``drop_rate`` (independently), and the video holds the first
    ``n_frames`` captures that were not dropped — so after a drop every
    later frame is one period later than its position in the file
    suggests. Chunk-seeded: a longer video starts with the same frames.

    Parameters
    ----------
    n_frames : int
        Frames stored in the video.
    fps : float
        Nominal frame rate [1/s].
    seed : int
        Non-negative.
    jitter_std_s : float
        Timing jitter [s]. Default 0.5 ms.
    drop_rate : float
        Probability that a capture is dropped. Default 0.002.

    Returns
    -------
    FrameTimes
        ``times`` (n_frames,) [s] and ``dropped``, the nominal indices that
        were dropped (a named 2-tuple; ``.index`` gives the nominal index of
        every stored frame).

    Notes
    -----
    Sources. Latimer (2014), "SocialSync: sub-frame synchronization in a
    smartphone camera network", MSc thesis, Rice University
    (hdl.handle.net/1911/87803), characterises the statistics of Android
    frame delivery and estimates capture timestamps to within a
    millisecond; Ansari, Wadhwa, Garg & Chen (2019), "Wireless software
    synchronization of multiple distributed cameras", IEEE ICCP, synchronise
    phones' captures to < 250 µs from the sensor timestamps, which bounds
    their noise well below a millisecond. A VFR container
    stores such timestamps. The 0.5 ms jitter (inside the 0.3–1 ms of
    these reports) and the 0.2 % drop rate (a busy encoder's occasional
    drop) are an **engineering judgement**.
    """
    n_frames = int(n_frames)
    if n_frames <= 0:
        return FrameTimes(np.zeros(0), np.zeros(0, np.int64))
    if not 0 <= drop_rate < 1:
        raise ValueError(f"drop_rate must be in [0, 1), got {drop_rate}")
    period = 1.0 / float(fps)
    keep_idx, jit, drops = [], [], []
    n_kept, c = 0, 0
    while n_kept < n_frames:
        rng = _rng(seed, _S_FRAMES, c)
        dropped = rng.random(_FRAME_CHUNK) < drop_rate
        j = np.clip(jitter_std_s * rng.standard_normal(_FRAME_CHUNK), -0.45 * period,
                    0.45 * period)
        k = c * _FRAME_CHUNK + np.arange(_FRAME_CHUNK)
        keep_idx.append(k[~dropped])
        jit.append(j[~dropped])
        drops.append(k[dropped])
        n_kept += int((~dropped).sum())
        c += 1
    idx = np.concatenate(keep_idx)[:n_frames]
    times = idx * period + np.concatenate(jit)[:n_frames]
    dropped = np.concatenate(drops)
    return FrameTimes(times, dropped[dropped < idx[-1]])
