"""The ``h264`` video codec (libx264 through ffmpeg): read back by OpenCV with the
right frames, a quality that falls with the bit rate, sub-pixel motion kept,
and clear failures that leave no file."""
import cv2
import numpy as np
import pytest

from trussnb.io.video import (H264_ANCHOR, VideoError, VideoReader, VideoWriter, h264_bitrate,
                              video_suffix)

W, H, FPS, N = 480, 288, 120.0, 48          # even sizes; 0.4 s at the package's frame rate
T = np.arange(N) / FPS
DX = 1.3 * np.sin(2 * np.pi * 3 * T) + 0.25 * np.sin(2 * np.pi * 11 * T)   # [px]
DY = 0.7 * np.sin(2 * np.pi * 5 * T + 0.4)


def _frames(seed=1, noise=1.0):
    """A band-limited random texture (speckle of ~1.5 px, grey std 40) shifted by
    (DX, DY) exactly (a Fourier shift of a periodic image), 8-bit, with sensor noise."""
    rng = np.random.default_rng(seed)
    ky, kx = np.fft.fftfreq(H)[:, None], np.fft.fftfreq(W)[None, :]
    F = np.fft.fft2(rng.normal(size=(H, W))) * np.exp(-2 * (np.pi * 1.5) ** 2 * (kx ** 2 + ky ** 2))
    F *= 40.0 / np.real(np.fft.ifft2(F)).std()
    out = []
    for a, b in zip(DX, DY):
        f = 128 + np.real(np.fft.ifft2(F * np.exp(-2j * np.pi * (kx * a + ky * b))))
        out.append(np.clip(np.rint(f + rng.normal(0, noise, f.shape)), 0, 255).astype(np.uint8))
    return out


@pytest.fixture(scope="module")
def frames():
    return _frames()


def _write(path, frames, **kw):
    with VideoWriter(path, FPS, (W, H), codec="h264", **kw) as vw:
        for f in frames:
            vw.write(f)
    return path


def _decode(path):
    """All frames as OpenCV decodes them (grey), and the container's count."""
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    assert cap.isOpened()
    count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    fps = cap.get(cv2.CAP_PROP_FPS)
    out = []
    while True:
        ok, g = cap.read()
        if not ok:
            break
        out.append(cv2.cvtColor(g, cv2.COLOR_BGR2GRAY))
    cap.release()
    return out, count, size, fps


def _psnr(a, b):
    return 10 * np.log10(255.0 ** 2 / np.mean((a.astype(float) - b) ** 2))


# the cross-correlation is refined on the texture's band only (|k| <= 0.25 cycles/px
# holds all but 0.4 % of its power; above it is noise), which also keeps it fast
_BY, _BX = np.abs(np.fft.fftfreq(H)) <= 0.25, np.abs(np.fft.fftfreq(W)) <= 0.25
_KY, _KX = np.fft.fftfreq(H)[_BY], np.fft.fftfreq(W)[_BX]
_STEPS = [(up, np.exp(2j * np.pi * np.outer(np.arange(-15, 16) / up, _KY)),
           np.exp(2j * np.pi * np.outer(_KX, np.arange(-15, 16) / up))) for up in (10, 100)]


def _shift(F0, frame):
    """(x, y) shift of ``frame`` against the frame whose FFT is ``F0`` [px]: the peak
    of their cross-correlation, to the pixel by an inverse FFT, then to 0.01 px by two
    upsampled DFTs around it (x10 on +-1.5 px, then x100 on +-0.15 px: the
    matrix-multiply DFT of Guizar-Sicairos et al. 2008, as skimage's
    phase_cross_correlation computes it; here without BLAS, whose threads stall
    on a busy machine).

    The spectrum is not whitened: full phase correlation (cv2.phaseCorrelate, or
    skimage's normalization="phase") weights the noise-only high frequencies of this
    band-limited texture like the rest and measured 0.04 px errors on the
    uncompressed frames, and cv2.phaseCorrelate's 5x5 centroid adds a bias of up
    to 0.2 px. This one is exact to 0.006 px on them."""
    R = np.conj(F0) * np.fft.fft2(frame)
    c = np.real(np.fft.ifft2(R))
    y, x = np.unravel_index(np.argmax(c), c.shape)
    y, x = float(y - H if y > H // 2 else y), float(x - W if x > W // 2 else x)
    R = R[_BY][:, _BX]
    for up, ey, ex in _STEPS:
        c = np.einsum("jk,kl->jl", np.einsum("jk,kl->jl", ey * np.exp(2j * np.pi * y * _KY), R,
                                             optimize=False),
                      ex * np.exp(2j * np.pi * x * _KX)[:, None], optimize=False).real
        j, i = np.unravel_index(np.argmax(c), c.shape)
        y, x = y + (j - 15) / up, x + (i - 15) / up
    return x, y


def _shift_errors(frames, every=1):
    """|measured - true| shift of frames 0, every, 2 every, ... against frame 0 [px],
    (n, 2) as (x, y); the whole frame, no window (the texture is periodic)."""
    F0 = np.fft.fft2(frames[0].astype(float))
    k = np.arange(0, len(frames), every)
    got = np.array([_shift(F0, frames[i].astype(float)) for i in k])
    return np.abs(got - np.c_[DX[k] - DX[0], DY[k] - DY[0]])


def test_default_bitrate_is_the_published_anchor_scaled_by_pixel_rate(tmp_path):
    assert video_suffix("h264") == ".mp4"
    assert H264_ANCHOR[:3] == (1920, 1080, 120.0)
    assert h264_bitrate(1920, 1080, 120.0) == pytest.approx(42.0)
    assert h264_bitrate(640, 360, 120.0) == pytest.approx(42.0 / 9)
    assert h264_bitrate(1920, 1080, 60.0) == pytest.approx(21.0)
    with pytest.raises(ValueError, match="positive"):
        h264_bitrate(1920, 1080, 0.0)
    # None and 0 (the video.bitrate_mbps default) both mean this default
    for given in (None, 0.0):
        with VideoWriter(tmp_path / "v.mp4", FPS, (64, 32), codec="h264",
                         bitrate_mbps=given) as vw:
            assert vw.bitrate_mbps == pytest.approx(h264_bitrate(64, 32, FPS))
    # other codecs take no bit rate, but the 0 default passes through
    VideoWriter(tmp_path / "m.avi", FPS, (64, 32), codec="mjpg", bitrate_mbps=0.0).close()


@pytest.fixture(scope="module")
def default_video(tmp_path_factory, frames):
    """The frames at the default bit rate: (folder, path, decoded frames, count, size, fps)."""
    d = tmp_path_factory.mktemp("h264")
    p = _write(d / "v.mp4", frames)
    return (d, p, *_decode(p))


def test_opencv_reads_back_every_frame_at_the_right_size_and_quality(default_video, frames):
    folder, p, dec, count, size, fps = default_video
    assert sorted(x.name for x in folder.iterdir()) == ["v.mp4"]   # no partial file left
    assert len(dec) == N and count == N
    assert size == (W, H) and all(d.shape == (H, W) for d in dec)
    assert fps == pytest.approx(FPS)
    with VideoReader(p) as r:                                      # the package's reader too
        assert (r.n_frames, r.width, r.height) == (N, W, H)
        assert all(np.array_equal(a, b) for a, b in zip(r, dec))
    # the rate asked for (2.8 Mbit/s here), capped at 1.15 x over 1 s; this 0.4 s clip
    # undershoots (measured 1.17 Mbit/s) while x264's rate control settles
    mbps = p.stat().st_size * 8 / (N / FPS) / 1e6
    assert 0.3 * h264_bitrate(W, H, FPS) < mbps < 1.2 * h264_bitrate(W, H, FPS), mbps
    psnr = np.array([_psnr(d, f) for d, f in zip(dec, frames)])
    # measured 35.3 dB median, 30.1 dB worst (the first frames, as the rate settles)
    assert np.median(psnr) > 32.0 and psnr.min() > 28.0, (np.median(psnr), psnr.min())


def test_known_subpixel_shifts_survive_compression(default_video, frames):
    assert _shift_errors(frames, every=4).max() < 0.01   # the estimator: exact uncompressed
    e = _shift_errors(default_video[2])
    rms = np.sqrt((e ** 2).mean(0))
    # At the phone bit rate the decoded motion is not quite the scene's (the codec's
    # quarter-pel motion vectors with few residual bits): measured rms 0.061 (x) /
    # 0.042 (y) px, median 0.035 px, worst frame 0.15 px (preset veryfast). A
    # per-frame 0.05 px bound holds for no x264 preset at this rate (medium: rms
    # 0.032/0.041, worst 0.15 px); 3x the rate: rms 0.042/0.029.
    assert np.all(rms < 0.08), rms
    assert np.median(e) < 0.05, np.median(e)
    assert e.max() < 0.25, e.max()


def test_a_ten_times_lower_bitrate_measurably_degrades(tmp_path, default_video, frames):
    hi = default_video[2]
    lo = _decode(_write(tmp_path / "lo.mp4", frames, bitrate_mbps=h264_bitrate(W, H, FPS) / 10))[0]
    assert len(lo) == N
    p_hi = np.median([_psnr(d, f) for d, f in zip(hi, frames)])
    p_lo = np.median([_psnr(d, f) for d, f in zip(lo, frames)])
    assert p_lo < p_hi - 6.0, (p_hi, p_lo)                        # measured 35.3 vs 20.1 dB
    assert (tmp_path / "lo.mp4").stat().st_size < 0.3 * default_video[1].stat().st_size
    # and the sub-pixel motion with it: rms error measured 0.53/0.31 px against 0.06/0.04
    e_hi, e_lo = _shift_errors(hi), _shift_errors(lo)
    assert np.all(np.sqrt((e_lo ** 2).mean(0)) > 2 * np.sqrt((e_hi ** 2).mean(0)))


def test_an_ffmpeg_failure_is_a_clear_error_and_leaves_no_file(tmp_path, frames):
    target = tmp_path / "bad.mp4"
    with pytest.raises(VideoError, match=r"(?s)ffmpeg \(libx264\) failed.*invalid preset"):
        _write(target, frames[:4], preset="no-such-preset")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(VideoError, match="even frame size"):
        VideoWriter(target, FPS, (W + 1, H), codec="h264")
    with pytest.raises(VideoError, match="bitrate_mbps must be positive"):
        VideoWriter(target, FPS, (W, H), codec="h264", bitrate_mbps=-1.0)
    with pytest.raises(VideoError, match="h264 settings"):
        VideoWriter(tmp_path / "x.avi", FPS, (W, H), codec="mjpg", bitrate_mbps=5.0)
    with pytest.raises(RuntimeError):                     # an error while writing
        with VideoWriter(target, FPS, (W, H), codec="h264") as vw:
            vw.write(frames[0])
            raise RuntimeError("interrupted")
    with pytest.raises(VideoError, match="uint8 of shape"):
        with VideoWriter(target, FPS, (W, H), codec="h264") as vw:
            vw.write(frames[0][:-2])
    assert list(tmp_path.iterdir()) == []


def test_a_variable_frame_rate_video_carries_its_stamps(tmp_path):
    """Capture instants with jitter and two dropped frames, written by re-stamping the
    encoded packets: read back from the container to the 90 kHz clock's rounding, and
    every frame decodes to the same pixels as the constant-rate file (no re-encoding)."""
    from trussnb.io.video import TIMESTAMP_RATE, frame_timestamps
    from trussnb.method.timing import frame_clock_report

    rng = np.random.default_rng(2)
    n, fps = 48, 120.0
    k = np.arange(n) + (np.arange(n) >= 20) + (np.arange(n) >= 33)   # captures 20, 34 lost
    times = k / fps + rng.normal(0, 5e-4, n)
    frames = [np.full((64, 96), 8 * (j % 30), np.uint8) for j in range(n)]
    for j, f in enumerate(frames):
        f[10:20, j:j + 10] = 255                                    # something that moves
    for name, stamps in (("cfr.mp4", None), ("vfr.mp4", times)):
        with VideoWriter(tmp_path / name, fps, (96, 64), codec="h264",
                         timestamps=stamps) as vw:
            for f in frames:
                vw.write(f)
    got = frame_timestamps(tmp_path / "vfr.mp4")
    np.testing.assert_allclose(got, times - times[0], atol=0.51 / TIMESTAMP_RATE)
    np.testing.assert_allclose(frame_timestamps(tmp_path / "cfr.mp4"), np.arange(n) / fps,
                               atol=1e-4)
    rep = frame_clock_report(got)
    assert rep["frames_dropped"] == 2 and not rep["uniform"]
    assert rep["jitter_s"] == pytest.approx(5e-4 * np.sqrt(2), rel=0.35)
    with VideoReader(tmp_path / "cfr.mp4") as a, VideoReader(tmp_path / "vfr.mp4") as b:
        for fa, fb in zip(a, b, strict=True):
            np.testing.assert_array_equal(fa, fb)
    with pytest.raises(VideoError, match="need the h264"):
        VideoWriter(tmp_path / "x.avi", fps, (96, 64), codec="mjpg", timestamps=times)


def test_series_at_jittered_stamps_come_back_on_a_uniform_clock():
    """Three modes sampled at a VFR video's stamps (0.5 ms jitter, 3 dropped frames in
    12 s), resampled by the cubic spline: RMS within 1 % of the modes' amplitude away
    from the ends and the drops (three samples either side), where treating the
    stamps as k / fps errs by a frame after each drop."""
    from trussnb.method.timing import to_uniform_clock

    rng = np.random.default_rng(4)
    fps = 120.0
    k = np.arange(1440)
    k = k + (k >= 500) + (k >= 800) + (k >= 1200)
    t = k / fps + rng.normal(0, 5e-4, len(k))
    f = np.array([8.1, 26.3, 52.7])
    a = np.array([1.0, 0.3, 0.1])
    x = lambda tt: (a * np.sin(2 * np.pi * f * tt[:, None])).sum(1)  # noqa: E731
    yu, tu = to_uniform_clock(x(t), t, fps)
    assert len(tu) == 1443 and np.allclose(np.diff(tu), 1 / fps)
    err = yu - x(tu)
    # a dropped frame halves the local rate: the 53 Hz mode cannot be bridged there
    near = np.zeros(len(tu), bool)
    for g in t[np.flatnonzero(np.diff(t) > 1.5 / fps)]:
        near |= np.abs(tu - g) < 3 / fps
    near[:5] = near[-5:] = True
    assert np.sqrt(np.mean(err[~near] ** 2)) < 0.01 * a.sum()       # measured 0.0089
    assert near.sum() < 40
    # the first mode comes back exactly (a spline at 0.07 fs); the third, at 0.44 fs,
    # only to ~9 % of its amplitude: no local interpolator does much better there
    y1, _ = to_uniform_clock(np.sin(2 * np.pi * f[0] * t), t, fps)
    assert np.abs(y1 - np.sin(2 * np.pi * f[0] * tu))[~near].max() < 1e-3
    naive = x(t) - x(t[0] + np.arange(len(t)) / fps)
    assert np.abs(naive).max() > 0.5
