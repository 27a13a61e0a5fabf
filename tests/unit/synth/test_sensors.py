"""Contact reference sensors (trussnb.synth.sensors): clock offset and drift, noise,
anti-alias filter, ADC, exactness, and clear errors."""
import numpy as np
import pytest
import scipy.signal as sg

from trussnb.io import conventions as cv
from trussnb.method.conversion import reference_clock_offset, resample_reference
from trussnb.model.structure import node_number
from trussnb.synth.sensors import (SensorLayout, accelerometer_noise_rms, record_reference,
                                   true_instants)

FS = 960.0                                   # the truth's (integration) rate [Hz]
F = np.array([3.0, 8.0, 27.0])               # [Hz]
A = np.array([1.0e-3, 4.0e-4, 1.0e-4])       # [m]
P = np.array([0.3, 1.1, 2.0])                # [rad]
NODES = [node_number("bottom", "near", s) for s in range(3, 12)]    # the truth's nodes
GAIN = {n: 1.0 + 0.1 * j for j, n in enumerate(NODES)}               # per-node amplitude


def _x(t, n, H=None):
    """The truth's z of node n at true times t [m]; through the response H(f) if given."""
    t = np.asarray(t, float)[..., None]
    h = np.ones(3) if H is None else H
    return GAIN[n] * (A * np.abs(h) * np.sin(2 * np.pi * F * t + P + np.angle(h))).sum(-1)


def _truth(duration_s):
    t = np.arange(int(round(duration_s * FS)) + 1) / FS
    u = np.zeros((len(t), len(NODES), 3))
    for j, n in enumerate(NODES):
        u[:, j, 2] = _x(t, n)
        u[:, j, 0] = 0.1 * _x(t - 0.05, n)       # other components, never measured here
    return t, u


def _butter_response(layout):
    b, a = sg.butter(layout.antialias_order, 2 * np.pi * layout.antialias_hz, analog=True)
    return sg.freqs(b, a, 2 * np.pi * F)[1]


def _lag(r, g, rate, max_lag=40):
    """Lag L [s] with r(t) ~ g(t - L): cross-correlation at whole samples of the
    Hann-tapered r against g, then the parabola through the peak and its neighbours
    (sub-sample). The taper matters: without it the window's ends bias the peak of
    these slow (3 Hz) signals by 0.05 ms."""
    n = len(r)
    lags = np.arange(-max_lag, max_lag + 1)
    rw = r[max_lag:n - max_lag] * np.hanning(n - 2 * max_lag)
    c = np.array([np.dot(rw, g[max_lag - j:n - max_lag - j]) for j in lags])
    i = int(np.argmax(c))
    y0, y1, y2 = c[i - 1], c[i], c[i + 1]
    return (lags[i] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)) / rate


def test_defaults_are_three_vertical_lvdts_at_500_hz():
    lay = SensorLayout()
    assert lay.nodes == tuple(node_number("bottom", "near", s) for s in (4, 7, 10)) == (5, 8, 11)
    assert lay.direction == ("z", "z", "z") and lay.kind == "lvdt"
    assert lay.rate_hz == 500.0 and lay.noise_rms == 5e-6
    assert lay.clock_offset_s == 0.012 and lay.clock_drift_ppm == 20.0
    assert lay.names() == ["LVDT-S4", "LVDT-S7", "LVDT-S10"]
    assert lay.group_delay_s == pytest.approx(np.sqrt(2) / (2 * np.pi * 150.0))
    acc = SensorLayout(kind="accelerometer")
    assert acc.noise_rms == pytest.approx(50e-6 * 9.80665 * np.sqrt(250.0))   # 7.75 mm/s^2
    assert accelerometer_noise_rms(22.5e-6, 500.0) == pytest.approx(3.49e-3, rel=1e-3)
    assert acc.names()[0] == "ACC-S4"


def test_clock_offset_and_drift_are_recovered_by_cross_correlation():
    """60 s, default sensors (12 ms, 20 ppm, 5 um, the 150 Hz filter): the lag of the
    record against the truth resampled to the sensor rate, in the first and last 10 s.
    The lag is the offset plus the filter's group delay (1.50 ms), growing by the drift."""
    lay = SensorLayout()
    t, u = _truth(60.0)
    ds = record_reference(t, u, NODES, lay, seed=3)
    ts = ds.sensor_time.values
    n = int(10 * lay.rate_hz)
    offs, drifts = [], []
    for k, node in enumerate(ds.node.values):
        r = ds.displacement.values[:, k]
        g = _x(ts, int(node))                          # the truth at the sensor's stamps
        la, lb = _lag(r[:n], g[:n], lay.rate_hz), _lag(r[-n:], g[-n:], lay.rate_hz)
        ta, tb = ts[:n].mean(), ts[-n:].mean()
        drift = (lb - la) / (tb - ta)                  # L(t_s) = offset + tau + t_s d/(1+d)
        offs.append(la - ta * drift - lay.group_delay_s)
        drifts.append(drift * 1e6)
    # measured: offset 12.004-12.008 ms, drift 19.92-19.94 ppm (3 sensors, seed 3)
    np.testing.assert_allclose(offs, lay.clock_offset_s, atol=1e-4)
    np.testing.assert_allclose(drifts, lay.clock_drift_ppm, atol=1.0)
    # without subtracting the filter's delay the offset is 1.5 ms off: it is real
    assert abs(offs[0] + lay.group_delay_s - lay.clock_offset_s) > 1e-3


def test_the_sign_agrees_with_stage_04():
    """A positive offset is a late record: stage 04 finds a positive lag (offset plus
    the filter's delay, 13.5 ms, to one 120 Hz frame)."""
    lay = SensorLayout(noise=0.0)
    t, u = _truth(12.0)
    ds = record_reference(t, u, NODES, lay, seed=1)
    tv = np.arange(int(12.0 * 120)) / 120.0
    ref = np.full((len(tv), 3, 3), np.nan)
    est = np.zeros((len(tv), 3, 3))
    for k, node in enumerate(ds.node.values):
        ref[:, k, 2] = resample_reference(ds.sensor_time.values, ds.displacement.values[:, k],
                                          tv, 120.0)
        est[:, k, 2] = _x(tv, int(node))
    off, corr = reference_clock_offset(est, ref, 120.0)
    assert corr > 0.95 and abs(off - (lay.clock_offset_s + lay.group_delay_s)) <= 1 / 120 / 2 + 1e-9


def test_noise_rms_is_the_configured_one():
    """Residual against the truth through the filter's known response at the samples'
    true instants: std 5 um within 10 % (measured within 1 %), white, independent."""
    lay = SensorLayout()
    t, u = _truth(20.0)
    ds = record_reference(t, u, NODES, lay, seed=11)
    tt = true_instants(ds.sensor_time.values, lay)
    H = _butter_response(lay)
    res = np.stack([ds.displacement.values[:, k] - _x(tt, int(n), H)
                    for k, n in enumerate(ds.node.values)], axis=1)[10:]   # filter start-up
    std = res.std(0)
    np.testing.assert_allclose(std, 5e-6, rtol=0.10)
    assert np.all(np.abs(res.mean(0)) < 3 * 5e-6 / np.sqrt(len(res)) + 1e-8)
    assert abs(np.corrcoef(res[1:, 0], res[:-1, 0])[0, 1]) < 0.05       # white
    assert abs(np.corrcoef(res[:, 0], res[:, 1])[0, 1]) < 0.05          # independent
    # noise off at the same seed: the difference is the noise alone
    quiet = record_reference(t, u, NODES, SensorLayout(noise=0.0), seed=11)
    d = ds.displacement.values - quiet.displacement.values
    np.testing.assert_allclose(d.std(0), 5e-6, rtol=0.10)
    # without the filter the record is the truth itself at those instants, plus noise
    bare = record_reference(t, u, NODES, SensorLayout(antialias_hz=None), seed=11)
    r0 = bare.displacement.values[:, 0] - _x(tt, int(bare.node.values[0]))
    assert abs(r0.std() - 5e-6) < 0.5e-6
    # a 12-bit ADC over +-10 mm: steps of 4.88 um, within half a step of the analogue value
    q = record_reference(t, u, NODES, SensorLayout(adc_bits=12), seed=11)
    step = 0.02 / 2 ** 12
    dq = q.displacement.values - ds.displacement.values
    assert np.abs(dq).max() <= step / 2 + 1e-12
    np.testing.assert_allclose(q.displacement.values / step, np.round(q.displacement.values / step),
                               atol=1e-6)
    assert q.attrs["adc_bits"] == 12 and q.attrs["adc_clipped_samples"] == 0


def test_no_offset_drift_noise_or_filter_returns_the_truth():
    t, u = _truth(10.0)
    lay = SensorLayout(noise=0.0, clock_offset_s=0.0, clock_drift_ppm=0.0, antialias_hz=None)
    ds = record_reference(t, u, NODES, lay, seed=0)
    ts = ds.sensor_time.values
    np.testing.assert_array_equal(ts, np.arange(len(ts)) / 500.0)
    assert len(ts) == 5001                                   # 0 … 10 s at 500 Hz
    for k, n in enumerate(ds.node.values):
        np.testing.assert_allclose(ds.displacement.values[:, k], _x(ts, int(n)), rtol=0,
                                   atol=1e-9)
    # the filter alone: the truth through its response (after its start-up, ~3 samples)
    lay_f = SensorLayout(noise=0.0, clock_offset_s=0.0, clock_drift_ppm=0.0)
    f = record_reference(t, u, NODES, lay_f, seed=0)
    np.testing.assert_allclose(f.displacement.values[5:, 0], _x(ts, 5, _butter_response(lay_f))[5:],
                               rtol=0, atol=5e-8)
    # accelerometers: the second derivative (m/s^2)
    acc = record_reference(t, u, NODES, SensorLayout(kind="accelerometer", noise=0.0,
                                                     clock_offset_s=0.0, clock_drift_ppm=0.0,
                                                     antialias_hz=None), seed=0)
    want = -GAIN[5] * (A * (2 * np.pi * F) ** 2 * np.sin(2 * np.pi * F * ts[:, None] + P)).sum(-1)
    assert "displacement" not in acc and acc.acceleration.attrs["units"] == "m/s^2"
    np.testing.assert_allclose(acc.acceleration.values[50:-50, 0], want[50:-50], rtol=0,
                               atol=1e-3 * np.abs(want).max())


def test_the_record_is_a_conventions_dataset(tmp_path):
    t, u = _truth(2.0)
    ds = record_reference(t, u, NODES, SensorLayout(), seed=2, duration_s=1.0)
    assert ds.displacement.dims == ("sensor_time", "sensor")
    assert list(ds.sensor.values) == ["LVDT-S4", "LVDT-S7", "LVDT-S10"]
    assert list(ds.node.values) == [5, 8, 11] and list(ds.direction.values) == ["z"] * 3
    # the first tick whose true instant is >= 0, the last <= 1 s (true clock)
    tt = true_instants(ds.sensor_time.values, SensorLayout())
    assert tt[0] >= -1e-12 and tt[0] < 0.002 and tt[-1] <= 1.0 and tt[-1] > 0.998
    assert ds.attrs["clock_offset_s"] == 0.012 and ds.attrs["clock_drift_ppm"] == 20.0
    assert ds.attrs["rate_hz"] == 500.0 and ds.attrs["noise_rms"] == 5e-6
    back = cv.open_dataset(cv.write_dataset(ds, tmp_path / "ref.nc"))
    np.testing.assert_array_equal(back.displacement.values, ds.displacement.values)
    # seeded: the same seed, the same record; another seed, other noise
    again = record_reference(t, u, NODES, SensorLayout(), seed=2, duration_s=1.0)
    other = record_reference(t, u, NODES, SensorLayout(), seed=5, duration_s=1.0)
    np.testing.assert_array_equal(again.displacement.values, ds.displacement.values)
    assert not np.allclose(other.displacement.values, ds.displacement.values, atol=1e-7)


def test_clear_errors():
    t, u = _truth(1.0)
    with pytest.raises(ValueError, match=r"sensor node\(s\) \[40\] not in the truth's nodes"):
        record_reference(t, u, NODES, SensorLayout(nodes=(5, 40)), seed=0)
    for rate in (0.0, -500.0):
        with pytest.raises(ValueError, match="rate_hz must be positive"):
            SensorLayout(rate_hz=rate)
    for off in (0.0201, -0.025):
        with pytest.raises(ValueError, match="beyond ±20 ms"):
            SensorLayout(clock_offset_s=off)
    lay = SensorLayout(clock_offset_s=0.050, allow_large_offset=True)  # allowed explicitly
    ds = record_reference(t, u, NODES, lay, seed=0)
    assert ds.sensor_time.values[0] >= 0.050 * (1 + 20e-6) - 1e-12
    with pytest.raises(ValueError, match="sensor kind 'exact'"):
        SensorLayout(kind="exact")
    with pytest.raises(ValueError, match="direction"):
        SensorLayout(direction="w")
    with pytest.raises(ValueError, match="noise must be >= 0"):
        SensorLayout(noise=-1e-6)
    with pytest.raises(ValueError, match="antialias_hz"):
        SensorLayout(antialias_hz=0.0)
    with pytest.raises(ValueError, match="same node"):
        SensorLayout(nodes=(5, 5))
    with pytest.raises(ValueError, match=r"\(time, node, 3\)"):
        record_reference(t, u[:, :4], NODES, seed=0)
    with pytest.raises(ValueError, match="increasing"):
        record_reference(t[::-1], u, NODES, seed=0)
    with pytest.raises(ValueError, match="too short"):
        record_reference(t[:8], u[:8], NODES, SensorLayout(rate_hz=10.0), seed=0)


@pytest.mark.parametrize("offset_s, drift_ppm", [(0.012, 20.0), (-0.0071, 0.0), (0.004, 800.0)])
def test_stage_04s_clock_fit_finds_the_offset_to_a_fraction_of_a_frame(offset_s, drift_ppm):
    """fit_reference_clock on a 12 s record (the video's estimate here exact, the sensors'
    noise 5 um): the offset plus the sensor filter's known group delay within 0.1 ms — an
    80th of a 120 Hz frame, where the coarse lag is only within half a frame — and the
    drift within 2 ppm, applied only when significant (0 ppm: not applied).
    Measured: 13.508 ms for 13.501, 19.8 +- 0.5 ppm for 20; -5.595 for -5.599 ms."""
    from trussnb.method.conversion import fit_reference_clock

    lay = SensorLayout(noise=5e-6, clock_offset_s=offset_s, clock_drift_ppm=drift_ppm,
                       allow_large_offset=True)
    t, u = _truth(12.5)
    ds = record_reference(t, u, NODES, lay, seed=4)
    tv = np.arange(int(12.0 * 120)) / 120.0
    nodes = [int(n) for n in ds.node.values]
    est = np.zeros((len(tv), 3, 3))
    for k, node in enumerate(nodes):
        est[:, k, 2] = _x(tv, node)                        # the video's: the true clock

    def reference_at(o, d):
        ref = np.full((len(tv), 3, 3), np.nan)
        for k in range(3):
            ref[:, k, 2] = resample_reference(ds.sensor_time.values,
                                              ds.displacement.values[:, k],
                                              (tv + o) * (1 + d * 1e-6), 120.0)
        return ref

    clock = fit_reference_clock(est, reference_at, tv)
    want = offset_s + lay.group_delay_s   # on the video's clock: the clock's and the filter's
    assert abs(clock.offset_s - want) < 1e-4 * (1 + drift_ppm / 100), (clock, want)
    assert clock.drift_applied == (drift_ppm != 0)
    assert abs(clock.drift_ppm - drift_ppm) < 2.0
    assert abs(clock.coarse_offset_s - want) <= 1 / 120 / 2 + drift_ppm * 1e-6 * 12
    assert clock.correlation > 0.99


def test_a_reference_record_that_does_not_overlap_the_video_is_a_clear_error(tmp_path):
    from trussnb.io.case import case_file
    from trussnb.stages.convert import reference_record

    t, u = _truth(3.0)
    ds = record_reference(t, u, NODES, SensorLayout(), seed=1)
    late = ds.assign_coords(sensor_time=("sensor_time", ds.sensor_time.values + 1000.0,
                                         ds.sensor_time.attrs))
    cv.write_dataset(late, case_file(tmp_path, "reference_displacement"))
    nodes = np.array([int(n) for n in ds.node.values])
    with pytest.raises(ValueError, match="does not overlap the video"):
        reference_record(tmp_path, nodes, np.arange(240) / 120.0)
    cv.write_dataset(ds, case_file(tmp_path, "reference_displacement"))
    ok = reference_record(tmp_path, nodes, np.arange(240) / 120.0)
    assert np.isfinite(ok[5:, :, 2]).all()          # the first instants precede the record
