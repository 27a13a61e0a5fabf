"""Contact reference sensors of the field world: LVDTs or accelerometers on their own clock.

In the field world the undamaged case's reference displacements (Eq. 10's
geometry optimisation) come from a few contact sensors a user has, not from
the exact truth. :func:`record_reference` turns the truth (densely sampled, on
the true clock, which is the video's) into what such a data logger stores:

1. **the quantity** — displacement [m] (LVDT) or acceleration [m/s²]
   (accelerometer, the truth's second derivative) of one component of a node;
2. **the sensor's electronics** — an anti-alias low-pass (analog Butterworth,
   default 2nd order at 150 Hz, an assumed LVDT conditioning bandwidth),
   applied in continuous time: the truth is interpolated by a quintic spline
   onto a fine grid (≥ 16 × the sensor's rate and cut-off) and filtered there
   by the filter's exact first-order-hold discretisation, warmed up on the
   record's odd extension before its start (the first ~3 samples, ≈ 4 / ω_c,
   still carry a start-up error of the order of τ² · ẍ, τ the group delay);
3. **the clock** — the logger samples at ``k / rate_hz`` on *its* clock, which
   runs against the true clock as

       t_sensor = (t_true + clock_offset_s) · (1 + clock_drift_ppm · 1e-6)

   so a sample stamped ``t_sensor`` was taken at the true instant
   ``t_sensor / (1 + drift) − offset`` (:func:`true_instants`). A **positive
   offset means the sensor's record is late**: an event at true time t is
   stamped t + offset, the sign of stage 04's
   :func:`trussnb.method.conversion.reference_clock_offset`. One logger: every
   sensor shares the clock. A positive drift: the sensor's clock runs fast;
4. **noise** — white Gaussian, of RMS ``noise`` on the stored samples (after
   the filter), independent per sensor, seeded;
5. **the ADC** (optional) — quantisation to ``adc_bits`` over ±``full_scale``
   (clipped there).

The record comes back on the sensor's own time axis (``sensor_time``), as a
logger's file would; the true instants of its samples are not stored (they
are the truth: :func:`true_instants` gives them from the layout).

Defaults and their sources
--------------------------
* three vertical LVDTs under the near bottom chord at stations 4, 7, 10,
  500 Hz, 5 µm RMS noise, offset 12 ms, drift 20 ppm: the field world's
  ``reference.*`` (params/worlds/field.yaml). These are engineering
  judgements, not a data sheet's: 5 µm is 0.05 % of a ±10 mm LVDT's span;
  the 150 Hz cut-off stands for a conditioner's demodulation filter; 20 ppm is
  the frequency tolerance of a common (uncompensated) crystal oscillator; the
  ±20 ms bound on the offset is the schema's (``reference.clock_offset_s``),
  a logger and a video aligned by hand to about two frames at 120 fps.
* accelerometers: a noise density of 50 µg/√Hz, the class of low-noise MEMS
  accelerometers between the ADXL355 (22.5 µg/√Hz) and the ADXL356/357
  (75–80 µg/√Hz, Analog Devices data sheets); on samples at ``rate_hz`` white
  noise of that density has RMS ``density · g · √(rate_hz / 2)``
  (:func:`accelerometer_noise_rms`: 7.7 mm/s² at 500 Hz). The ADC default
  full scale is ±2 g (the ADXL355's smallest range) for accelerometers and
  ±10 mm for LVDTs.

Limitation: an accelerometer's acceleration is the second derivative of the
quintic spline through the truth's samples, accurate well below the truth's
own Nyquist frequency only (sample the truth ≥ 8 × the highest frequency
that matters).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.signal as sg
import xarray as xr
from scipy.interpolate import make_interp_spline

from trussnb.io import conventions as cv
from trussnb.model.structure import N_BAYS, node_number

__all__ = ["SensorLayout", "record_reference", "true_instants", "accelerometer_noise_rms",
           "DEFAULT_STATIONS", "LVDT_NOISE_M", "ACCEL_NOISE_DENSITY_G", "MAX_CLOCK_OFFSET_S",
           "STANDARD_GRAVITY"]

DEFAULT_STATIONS = (4, 7, 10)      #: near bottom chord stations with an LVDT
LVDT_NOISE_M = 5.0e-6              #: LVDT noise [m RMS] (engineering judgement, see above)
ACCEL_NOISE_DENSITY_G = 50.0e-6    #: accelerometer noise density [g/√Hz] (MEMS class)
MAX_CLOCK_OFFSET_S = 0.020         #: largest |offset| without ``allow_large_offset``
STANDARD_GRAVITY = 9.80665         #: [m/s²]
_FULL_SCALE = {"lvdt": 0.010, "accelerometer": 2.0 * STANDARD_GRAVITY}   # ± range
_PREFIX = {"lvdt": "LVDT", "accelerometer": "ACC"}
_AXIS = {"x": 0, "y": 1, "z": 2}
_FINE = 16                         # fine-grid rate / max(sensor rate, cut-off)


def accelerometer_noise_rms(density_g_per_rthz: float, rate_hz: float) -> float:
    """RMS [m/s²] of white noise of a density [g/√Hz] on samples at ``rate_hz``:
    ``density · g · √(rate_hz / 2)`` (the density over the band to Nyquist).

    Parameters
    ----------
    density_g_per_rthz : float
        Noise density [g/√Hz].
    rate_hz : float
        Sampling rate [Hz].

    Returns
    -------
    float
        The noise's RMS [m/s²].
    """
    return float(density_g_per_rthz) * STANDARD_GRAVITY * np.sqrt(float(rate_hz) / 2.0)


def _default_nodes() -> tuple[int, ...]:
    return tuple(node_number("bottom", "near", s) for s in DEFAULT_STATIONS)


@dataclass(frozen=True)
class SensorLayout:
    """Contact sensors of one data logger: where, what, how fast, how noisy, which clock.

    Parameters
    ----------
    kind : {"lvdt", "accelerometer"}
        LVDTs measure displacement [m]; accelerometers acceleration [m/s²].
    nodes : tuple of int
        Node numbers with a sensor (default: near bottom chord, stations 4, 7, 10:
        nodes 5, 8, 11).
    direction : str or tuple of str
        Measured component per sensor, "x", "y" or "z" (one for all; default "z").
    rate_hz : float
        Sampling rate on the sensor's clock [Hz] (default 500).
    noise : float, optional
        RMS of the white noise on the samples [m, or m/s² for accelerometers];
        default :data:`LVDT_NOISE_M` (5 µm) or
        ``accelerometer_noise_rms(ACCEL_NOISE_DENSITY_G, rate_hz)``.
    clock_offset_s : float
        The sensor's clock offset [s] (positive: its record is late; see the
        module docstring). Default 0.012; |offset| ≤ 0.020 unless
        ``allow_large_offset``.
    clock_drift_ppm : float
        The sensor's clock rate error [ppm] (positive: its clock runs fast);
        default 20, |drift| ≤ 1000.
    antialias_hz : float or None
        The electronics' low-pass cut-off (-3 dB) [Hz]; None: no filter.
    antialias_order : int
        Its Butterworth order (default 2).
    adc_bits : int or None
        ADC resolution; None (default): no quantisation.
    full_scale : float, optional
        ADC range ± [m or m/s²] (default ±10 mm, ±2 g).
    allow_large_offset : bool
        Allow |clock_offset_s| > 20 ms.

    Raises
    ------
    ValueError
        For an unknown kind or direction, no or repeated sensors, a rate ≤ 0,
        a negative noise, an offset beyond ±20 ms (unless allowed), a drift
        beyond ±1000 ppm, a cut-off ≤ 0, or an ADC of < 1 or > 32 bits.
    """

    kind: str = "lvdt"
    nodes: tuple = field(default_factory=_default_nodes)
    direction: str | tuple = "z"
    rate_hz: float = 500.0
    noise: float | None = None
    clock_offset_s: float = 0.012
    clock_drift_ppm: float = 20.0
    antialias_hz: float | None = 150.0
    antialias_order: int = 2
    adc_bits: int | None = None
    full_scale: float | None = None
    allow_large_offset: bool = False

    def __post_init__(self):
        if self.kind not in _PREFIX:
            raise ValueError(f"sensor kind {self.kind!r}: choose 'lvdt' or 'accelerometer' "
                             f"(an 'exact' reference has no sensors)")
        nodes = tuple(int(n) for n in np.atleast_1d(self.nodes))
        if not nodes:
            raise ValueError("a sensor layout needs at least one node")
        object.__setattr__(self, "nodes", nodes)
        d = ((self.direction,) * len(nodes) if isinstance(self.direction, str)
             else tuple(self.direction))
        if len(d) != len(nodes) or any(x not in _AXIS for x in d):
            raise ValueError(f"direction must be 'x', 'y' or 'z', one for all or one per "
                             f"sensor ({len(nodes)}), got {self.direction!r}")
        object.__setattr__(self, "direction", d)
        if len(set(zip(nodes, d))) != len(nodes):
            raise ValueError(f"two sensors measure the same node and direction: {nodes}, {d}")
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz must be positive, got {self.rate_hz}")
        if self.noise is not None and not (np.isfinite(self.noise) and self.noise >= 0):
            raise ValueError(f"noise must be >= 0, got {self.noise}")
        if not np.isfinite(self.clock_offset_s):
            raise ValueError(f"clock_offset_s must be finite, got {self.clock_offset_s}")
        if abs(self.clock_offset_s) > MAX_CLOCK_OFFSET_S and not self.allow_large_offset:
            raise ValueError(f"clock_offset_s {self.clock_offset_s} s is beyond ±"
                             f"{MAX_CLOCK_OFFSET_S * 1e3:.0f} ms (a coarsely aligned logger); "
                             f"pass allow_large_offset=True to allow it")
        if not (np.isfinite(self.clock_drift_ppm) and abs(self.clock_drift_ppm) <= 1000):
            raise ValueError(f"clock_drift_ppm must be within ±1000, got {self.clock_drift_ppm}")
        if self.antialias_hz is not None and not (np.isfinite(self.antialias_hz)
                                                  and self.antialias_hz > 0):
            raise ValueError(f"antialias_hz must be positive (or None: no filter), got "
                             f"{self.antialias_hz}")
        if int(self.antialias_order) < 1:
            raise ValueError(f"antialias_order must be >= 1, got {self.antialias_order}")
        if self.adc_bits is not None and not 1 <= int(self.adc_bits) <= 32:
            raise ValueError(f"adc_bits must be 1..32 (or None), got {self.adc_bits}")
        if self.full_scale is not None and not (np.isfinite(self.full_scale)
                                                and self.full_scale > 0):
            raise ValueError(f"full_scale must be positive, got {self.full_scale}")

    @property
    def noise_rms(self) -> float:
        """The noise RMS in effect [m or m/s²]."""
        if self.noise is not None:
            return float(self.noise)
        if self.kind == "lvdt":
            return LVDT_NOISE_M
        return accelerometer_noise_rms(ACCEL_NOISE_DENSITY_G, self.rate_hz)

    @property
    def adc_range(self) -> float:
        """The ADC's ± range [m or m/s²]."""
        return float(self.full_scale) if self.full_scale is not None else _FULL_SCALE[self.kind]

    @property
    def drift(self) -> float:
        """The clock rate error as a fraction (ppm · 1e-6)."""
        return float(self.clock_drift_ppm) * 1e-6

    @property
    def group_delay_s(self) -> float:
        """The anti-alias filter's group delay at 0 Hz [s] (0 without a filter): what
        it adds to the clock offset a cross-correlation finds (~1.5 ms for the
        default 2nd-order 150 Hz Butterworth)."""
        if self.antialias_hz is None:
            return 0.0
        b, a = sg.butter(int(self.antialias_order), 2 * np.pi * self.antialias_hz, analog=True)
        # tau(0) = a1/a0 - b1/b0 of H(s) = (b0 + b1 s + …)/(a0 + a1 s + …), low-order first
        a, b = a[::-1], np.trim_zeros(b, "f")[::-1]
        return float(a[1] / a[0] - (b[1] / b[0] if len(b) > 1 else 0.0))

    def names(self) -> list[str]:
        """Sensor names: ``LVDT-S4`` (near bottom chord station 4, z), ``ACC-S7-x``,
        ``LVDT-N40`` (a node elsewhere, by number).

        Returns
        -------
        list of str
            One name per sensor, in the layout's order.
        """
        out = []
        for n, d in zip(self.nodes, self.direction):
            s = n - 1
            where = f"S{s}" if 1 <= n <= N_BAYS + 1 else f"N{n}"
            out.append(f"{_PREFIX[self.kind]}-{where}" + ("" if d == "z" else f"-{d}"))
        return out


def true_instants(sensor_time: np.ndarray, layout: SensorLayout) -> np.ndarray:
    """The true-clock instants [s] of samples stamped ``sensor_time`` [s] by ``layout``'s
    clock: ``sensor_time / (1 + drift) − offset``.

    Parameters
    ----------
    sensor_time : ndarray
        Sample stamps on the sensor's clock [s].
    layout : SensorLayout
        The sensors (their clock's offset and drift).

    Returns
    -------
    ndarray
        The true instants [s].
    """
    return np.asarray(sensor_time, float) / (1.0 + layout.drift) - float(layout.clock_offset_s)


def _lagrange4(y: np.ndarray, t0: float, h: float, t: np.ndarray) -> np.ndarray:
    """4-point (cubic Lagrange) interpolation of ``y`` (m, …) sampled at t0 + i h."""
    u = (np.asarray(t, float) - t0) / h
    i = np.clip(np.floor(u).astype(np.int64), 1, len(y) - 3)
    f = (u - i)[:, None] if y.ndim == 2 else u - i
    w = (-f * (f - 1) * (f - 2) / 6, (f + 1) * (f - 1) * (f - 2) / 2,
         -(f + 1) * f * (f - 2) / 2, (f + 1) * f * (f - 1) / 6)
    return w[0] * y[i - 1] + w[1] * y[i] + w[2] * y[i + 1] + w[3] * y[i + 2]


def _antialias(spline, t0: float, t1: float, t: np.ndarray, layout: SensorLayout) -> np.ndarray:
    """The analog low-pass applied to the spline's signal, read at true instants ``t``."""
    fs_fine = _FINE * max(layout.rate_hz, layout.antialias_hz)
    m = int(np.ceil((t1 - t0) * fs_fine)) + 1
    h = (t1 - t0) / (m - 1)
    x = spline(t0 + h * np.arange(m))                     # (m, n_sensors)
    b, a = sg.butter(int(layout.antialias_order), 2 * np.pi * layout.antialias_hz, analog=True)
    num, den, _ = sg.cont2discrete((b, a), h, method="foh")
    num = np.ravel(num)
    # the logger ran before the record: warm the filter up on the record's odd
    # extension before t0 (same value and slope there), 50 time constants long
    p = int(min(m - 1, np.ceil(50 / (2 * np.pi * layout.antialias_hz * h))))
    x = np.concatenate([2 * x[0] - x[p:0:-1], x])
    zi = sg.lfilter_zi(num, den)[:, None] * x[0]
    y, _ = sg.lfilter(num, den, x, axis=0, zi=zi)
    return _lagrange4(y[p:], t0, h, t)


def record_reference(truth_times: np.ndarray, truth_displacement: np.ndarray, nodes,
                     layout: SensorLayout | None = None, *, seed: int,
                     duration_s: float | None = None) -> xr.Dataset:
    """What a data logger of ``layout``'s contact sensors records of the truth.

    Parameters
    ----------
    truth_times : ndarray, shape (n,)
        Instants of the truth [s], on the true clock (the video's), increasing;
        dense (e.g. the 960 Hz integration grid).
    truth_displacement : ndarray, shape (n, len(nodes), 3)
        The truth's displacement [m] of ``nodes``, components x, y, z.
    nodes : sequence of int
        Node numbers of ``truth_displacement``'s second axis.
    layout : SensorLayout, optional
        The sensors (default :class:`SensorLayout`: three vertical LVDTs).
    seed : int
        Seed of the noise (white Gaussian, independent per sensor).
    duration_s : float, optional
        Record only the first ``duration_s`` [s] of the truth (true clock);
        default the whole truth.

    Returns
    -------
    xarray.Dataset
        On the sensor's own clock: ``displacement`` (LVDTs, [m]) or
        ``acceleration`` (accelerometers, [m/s²]), dims (sensor_time, sensor);
        coords ``sensor_time`` [s] (``k / rate_hz``, the sensor's clock, for
        every tick whose true instant lies within the truth), ``sensor``
        (names), ``node`` and ``direction`` per sensor; attrs: the rate, noise,
        clock offset, drift and model, filter, ADC and seed.

    Raises
    ------
    ValueError
        A sensor's node is not in ``nodes``; shapes or times that do not fit;
        non-finite truth; a truth too short for two samples.
    """
    layout = SensorLayout() if layout is None else layout
    t = np.asarray(truth_times, float)
    u = np.asarray(truth_displacement, float)
    nodes = [int(n) for n in np.atleast_1d(nodes)]
    if t.ndim != 1 or len(t) < 6 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
        raise ValueError("truth_times must be increasing, finite and at least 6 long")
    if u.shape != (len(t), len(nodes), 3):
        raise ValueError(f"truth_displacement must be (time, node, 3) = "
                         f"{(len(t), len(nodes), 3)}, got {u.shape}")
    missing = [n for n in layout.nodes if n not in nodes]
    if missing:
        raise ValueError(f"sensor node(s) {missing} not in the truth's nodes {nodes}")
    cols = [nodes.index(n) for n in layout.nodes]
    x = u[:, cols, [_AXIS[d] for d in layout.direction]]        # (n, n_sensors)
    if not np.all(np.isfinite(x)):
        raise ValueError("the truth at the sensors' nodes is not finite")
    t0, t1 = float(t[0]), float(t[-1])
    if duration_s is not None:
        if not duration_s > 0:
            raise ValueError(f"duration_s must be positive, got {duration_s}")
        t1 = min(t1, t0 + float(duration_s))
    # the logger's ticks k / rate whose true instants fall within [t0, t1]
    scale = (1.0 + layout.drift) * layout.rate_hz
    k0 = int(np.ceil((t0 + layout.clock_offset_s) * scale - 1e-9))
    k1 = int(np.floor((t1 + layout.clock_offset_s) * scale + 1e-9))
    if k1 - k0 < 1:
        raise ValueError(f"the truth ({t1 - t0:.4g} s) is too short for two samples at "
                         f"{layout.rate_hz} Hz")
    ts = np.arange(k0, k1 + 1) / layout.rate_hz
    tt = np.clip(true_instants(ts, layout), t0, t1)           # rounding at the ends only
    spline = make_interp_spline(t, x, k=5, axis=0)
    if layout.kind == "accelerometer":
        spline = spline.derivative(2)
    if layout.antialias_hz is None:
        y = spline(tt)
    else:
        y = _antialias(spline, t0, t1, tt, layout)
    sigma = layout.noise_rms
    rng = np.random.default_rng(seed)
    y = y + sigma * rng.standard_normal(y.shape)
    clipped = 0
    if layout.adc_bits is not None:
        fs_ = layout.adc_range
        q = 2 * fs_ / 2 ** int(layout.adc_bits)
        yq = np.round(y / q) * q
        clipped = int(np.sum((yq < -fs_) | (yq > fs_ - q)))
        y = np.clip(yq, -fs_, fs_ - q)
    if layout.kind == "lvdt":
        var, unit, what = "displacement", "m", "displacement"
    else:
        var, unit, what = "acceleration", "m/s^2", "acceleration"
    ds = xr.Dataset(
        {var: (("sensor_time", "sensor"), y,
               cv.attrs(unit, f"{what} measured by the contact sensor (its clock, noise, "
                              f"filter)"))},
        coords={"sensor_time": ("sensor_time", ts,
                                cv.attrs("s", "sample time on the sensor's own clock")),
                "sensor": ("sensor", layout.names(), cv.attrs("1", "sensor name")),
                "node": ("sensor", np.array(layout.nodes, dtype=np.int64),
                         cv.attrs("1", "node number the sensor is on")),
                "direction": ("sensor", list(layout.direction),
                              cv.attrs("1", "measured displacement component"))},
        attrs={"kind": layout.kind, "rate_hz": float(layout.rate_hz),
               "noise_rms": float(sigma), "noise_units": unit,
               "noise_model": "white Gaussian on the samples, independent per sensor",
               "clock_offset_s": float(layout.clock_offset_s),
               "clock_drift_ppm": float(layout.clock_drift_ppm),
               "clock_model": "t_sensor = (t_true + clock_offset_s) * "
                              "(1 + clock_drift_ppm * 1e-6); positive offset: the record "
                              "is late",
               "antialias_hz": float(layout.antialias_hz or 0.0),
               "antialias_order": int(layout.antialias_order) if layout.antialias_hz else 0,
               "antialias_group_delay_s": layout.group_delay_s,
               "adc_bits": int(layout.adc_bits or 0),
               "adc_full_scale": layout.adc_range if layout.adc_bits else 0.0,
               "adc_clipped_samples": clipped, "seed": int(seed)})
    return ds
