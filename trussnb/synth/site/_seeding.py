"""Seeded random streams of the site effects.

Every random quantity is drawn from ``numpy.random.SeedSequence`` entropy
``[seed, stream, chunk]``: one stream identifier per effect (and per axis),
time split into fixed chunks, so that the value at a time never depends on
which other times were asked for. The stream identifiers live here, in one
place, so that no two effects share one.
"""
from __future__ import annotations

import numpy as np

__all__: list[str] = []

# SeedSequence stream identifiers (one per random quantity)
_S_JITTER, _S_WALK, _S_DRIFT, _S_CLOUD, _S_FRAMES, _S_FPN, _S_BANK = 11, 12, 13, 21, 31, 41, 42


def _zigzag(c: int) -> int:
    """A chunk index (any integer) as a non-negative SeedSequence word."""
    return 2 * c if c >= 0 else -2 * c - 1


def _rng(seed: int, stream: int, chunk: int = 0) -> np.random.Generator:
    if int(seed) < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed}")
    return np.random.default_rng([int(seed), stream, _zigzag(int(chunk))])


def _chunked_normal(seed: int, stream: int, i0: int, i1: int, chunk: int) -> np.ndarray:
    """Standard normals for the integer grid indices i0 .. i1-1, drawn chunk by chunk
    (the value at an index is the same whatever range is asked for)."""
    c0, c1 = i0 // chunk, (i1 - 1) // chunk
    parts = [_rng(seed, stream, c).standard_normal(chunk) for c in range(c0, c1 + 1)]
    w = np.concatenate(parts)
    off = i0 - c0 * chunk
    return w[off:off + (i1 - i0)]
