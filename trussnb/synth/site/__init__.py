"""Camera effects of a real bridge site, for the field world's renderer.

Pure functions (and two classes) of plain arrays, seeded and vectorised; no
function here reads a file, the params or another part of the synthetic
world, so :mod:`trussnb.synth.render` can import this package (it imports
nothing of ``trussnb`` outside itself). One private module per effect; this
``__init__`` is the API. Angles in rad, times in s, lengths in m,
image quantities in px and DN (8-bit grey levels, 0–255).

=============================  ==============================================
:func:`ego_rotation`           tripod rotation: wind-driven 1/f jitter in a
                               band, linear drift and a random walk
:func:`illumination_gain`      cloud passes times auto-exposure (AE) steps
:class:`SensorNoise`           EMVA 1288 sensor model: shot, read, PRNU,
                               DSNU and column noise, 8-bit quantisation
:func:`frame_times`            a phone's variable-frame-rate capture times:
                               jitter and dropped frames (:class:`FrameTimes`)
:func:`painted_steel_texture`  near-uniform paint; bolts, welds, rust spots
                               and an optional marker where a truss has them
                               (its settings: :class:`PaintedSteel`)
:func:`site_background`        abutments, ground, a sign: static corners for
                               camera-motion compensation
:func:`lens_distortion_presets`, :func:`distort_normalised`,
:func:`undistort_normalised`   Brown–Conrady lens distortion (OpenCV order)
:func:`checkerboard_views`     the checkerboard a user films to calibrate a lens
=============================  ==============================================

Determinism. Every random quantity is drawn from ``numpy.random.SeedSequence``
entropy ``[seed, stream, chunk]``: a stream per effect and per axis, and time
split into fixed chunks (of a fixed grid from t = 0), so the value at a time
never depends on which other times were asked for, nor on the length of the
record (to floating-point rounding, ~1e-16 relative, where an FFT
convolution is involved). Seeds are non-negative integers.

Where a default is an engineering judgement rather than a published value,
its docstring says so.
"""
from __future__ import annotations

from trussnb.synth.site._background import _soft_background  # noqa: F401  (the tests draw it)
from trussnb.synth.site._background import site_background
from trussnb.synth.site._ego import EGO_FS_HZ  # noqa: F401  (a public constant)
from trussnb.synth.site._ego import ego_rotation
from trussnb.synth.site._illumination import illumination_gain
from trussnb.synth.site._lens import (checkerboard_views, distort_normalised,
                                      lens_distortion_presets, undistort_normalised)
from trussnb.synth.site._sensor import SensorNoise
from trussnb.synth.site._texture import PaintedSteel, painted_steel_texture
from trussnb.synth.site._timing import FrameTimes, frame_times

__all__ = ["ego_rotation", "illumination_gain", "SensorNoise", "frame_times", "FrameTimes",
           "painted_steel_texture", "PaintedSteel", "site_background", "lens_distortion_presets",
           "distort_normalised", "undistort_normalised", "checkerboard_views"]
