"""Video files: one writer (a real codec) and one streaming reader.

Codecs (OpenCV's FFmpeg back end): ``mjpg`` (Motion-JPEG in AVI, intra-frame
like many machine-vision cameras; the default), ``mp4v`` (MPEG-4 Part 2 in
MP4, inter-frame) and ``ffv1`` (lossless, AVI). Frames are grey; they are
written as 3-channel BGR, which every codec accepts, and read back as grey.

``h264`` (H.264/AVC High profile in MP4, inter-frame at the bit rate a phone
or action camera records, see :func:`h264_bitrate`) is written by the ffmpeg
binary of ``imageio-ffmpeg`` (libx264), fed raw grey frames through a pipe;
OpenCV reads it back like the others. An ``h264`` video may carry the
capture instant of every frame (``timestamps``: a variable-frame-rate video,
as a phone records, with jitter and dropped frames): the encoded packets are
re-stamped without re-encoding by PyAV (:func:`retime_video`), and
:func:`frame_timestamps` reads them back (from the packets, without decoding).
"""
from __future__ import annotations

import os
import subprocess
import tempfile
from fractions import Fraction
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

__all__ = ["CODECS", "VideoWriter", "VideoReader", "VideoError", "video_suffix",
           "h264_bitrate", "H264_ANCHOR", "H264_PRESET", "retime_video", "frame_timestamps",
           "TIMESTAMP_RATE", "check_decodes", "short_tolerance"]

#: Time base of the stamps :func:`retime_video` writes [1/s] (MPEG's 90 kHz clock).
TIMESTAMP_RATE = 90000

CODECS = {"mjpg": ("MJPG", ".avi"), "mp4v": ("mp4v", ".mp4"), "ffv1": ("FFV1", ".avi"),
          "h264": (None, ".mp4")}  # h264: ffmpeg/libx264, not an OpenCV fourcc

#: The published bit rate the ``h264`` default is scaled from: (width, height,
#: fps, Mbit/s). 42 Mbit/s is the H.264 rate of the 1920x1080 at 120 fps
#: slow-motion camcorder profile (``quality="highspeed1080p"``) in the vendor
#: ``media_profiles_V1_0.xml`` of Xiaomi's Snapdragon 855 (SM8150) phones, as
#: LineageOS restores it for the back camera in
#: github.com/LineageOS/android_device_xiaomi_sm8150-common, extract-files.py
#: (the same file: 24 Mbit/s at 1280x720, 240 fps). Cross-check: GoPro's HD
#: HERO (2009) listed 1080p30 at 15 Mbit/s, 0.24 bit/pixel against this
#: anchor's 0.17. The anchor is the package's own frame size and rate (the
#: ``full`` profile), so the full-profile video gets the published figure
#: itself, unscaled.
H264_ANCHOR = (1920, 1080, 120.0, 42.0)

#: libx264 preset, chosen by speed at 1920x1080 on the project's 2-core machine
#: (benchmarks/bench_h264.py, median of 3, a lightly loaded machine): medium 12
#: frames/s, fast 17, faster 23, veryfast 40 (Motion-JPEG 78); a bare ffmpeg
#: pipe of pre-made frames, idle machine: 20, 23, 32, 49. Neither fast nor
#: medium keeps up with 30 frames/s; veryfast is the slowest (best-compressing)
#: preset that does. Its PSNR at the anchor rate is within 0.1-0.3 dB of
#: medium's on the benchmark's photograph (2 dB lower on the tests' 480x288
#: speckle), and the sub-pixel motion it keeps is coarser (tests/unit/io/test_video_h264.py:
#: rms 0.06/0.04 px in x/y against medium's 0.03/0.04 px).
H264_PRESET = "veryfast"

_STDERR_TAIL = 2000  # characters of ffmpeg's stderr quoted in an error


def h264_bitrate(width: int, height: int, fps: float) -> float:
    """Default ``h264`` bit rate [Mbit/s] for a frame size and rate.

    The published anchor :data:`H264_ANCHOR` (42 Mbit/s at 1920x1080,
    120 fps, a phone's H.264 slow-motion profile) scaled by pixel rate,
    ``42 * (width * height * fps) / (1920 * 1080 * 120)``: the same bits per
    pixel. Real encoders need less than proportionally more bits for a higher
    frame rate (consecutive frames differ less), so below 120 fps this rule
    gives fewer bits than a camera would (21 Mbit/s at 1080p60, where one
    phone's published 1080p60 H.264 profile has 34), which errs towards more
    compression artefacts, not fewer.

    Parameters
    ----------
    width, height : int
        Frame size [px].
    fps : float
        Frame rate [1/s].

    Returns
    -------
    mbps : float
        Bit rate [Mbit/s].
    """
    if width <= 0 or height <= 0 or not fps > 0:
        raise ValueError(f"frame size and rate must be positive, got {width}x{height} "
                         f"at {fps} fps")
    w0, h0, fps0, mbps0 = H264_ANCHOR
    return mbps0 * (width * height * fps) / (w0 * h0 * fps0)


class VideoError(IOError):
    """A video cannot be opened, read or written."""


def video_suffix(codec: str) -> str:
    """File suffix for ``codec``."""
    return CODECS[codec][1]


class VideoWriter:
    """Write grey uint8 frames of one size to ``path`` (a context manager).

    The file is written under a temporary name and renamed on a clean close,
    so an interrupted run never leaves a truncated video under the real name.

    Parameters
    ----------
    path : path-like
        The video file (its suffix: :func:`video_suffix`).
    fps : float
        Frame rate [1/s].
    size : (int, int)
        Frame (width, height) [px].
    codec : str
        One of :data:`CODECS`.
    bitrate_mbps : float, optional
        ``h264`` only: the average bit rate [Mbit/s]; None or 0 (the
        ``video.bitrate_mbps`` default): :func:`h264_bitrate` of the size and
        rate.
    preset : str, optional
        ``h264`` only: the libx264 preset (default :data:`H264_PRESET`).
    timestamps : array_like, optional
        ``h264`` only: every frame's capture instant [s]; the file then
        carries them (:func:`retime_video`) instead of k / fps. As many as the
        frames written, increasing.

    Notes
    -----
    ``h264``: libx264, High profile, yuv420p (limited "TV" range, H.264's
    default; grey levels round-trip within one level), a GOP of 1 s
    (keyframe every ``round(fps)`` frames, no scene-cut keyframes) and
    average-bit-rate control capped at 1.15 x the rate over a 1 s buffer, the
    guidance of Android's CDD (8.1, §5.2 Video Encoding: "SHOULD NOT be ...
    more than ~15% over the bitrate between intraframe (I-frame) intervals").
    Sizes must be even (4:2:0 chroma). If ffmpeg fails, :class:`VideoError`
    quotes the tail of its stderr and no file is left.
    """

    def __init__(self, path: str | os.PathLike, fps: float, size: tuple[int, int], *,
                 codec: str = "mjpg", bitrate_mbps: float | None = None,
                 preset: str | None = None, timestamps=None):
        if codec not in CODECS:
            raise VideoError(f"unknown codec {codec!r}; choose one of {', '.join(CODECS)}")
        if timestamps is not None:
            if codec != "h264":
                raise VideoError(f"per-frame timestamps need the h264 (MP4) codec; {codec!r} "
                                 f"keeps a constant frame rate")
            timestamps = np.asarray(timestamps, float)
            if timestamps.ndim != 1 or np.any(np.diff(timestamps) <= 0):
                raise VideoError("timestamps must be one increasing instant per frame")
        self._timestamps = timestamps
        if codec != "h264" and (bitrate_mbps or preset is not None):
            raise VideoError(f"bitrate_mbps and preset are h264 settings; codec {codec!r} "
                             "takes neither")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")
        fourcc, _ = CODECS[codec]
        self.size = tuple(int(v) for v in size)  # (width, height)
        self.codec = codec
        self._proc = None
        if codec == "h264":
            self._open_h264(float(fps), bitrate_mbps, preset or H264_PRESET)
        else:
            self._w = cv2.VideoWriter(str(self._tmp), cv2.CAP_FFMPEG,
                                      cv2.VideoWriter_fourcc(*fourcc), float(fps), self.size,
                                      True)
            if not self._w.isOpened():
                raise VideoError(f"cannot open a {codec} writer for {self.path}")
        self.frames = 0

    def _open_h264(self, fps: float, bitrate_mbps: float | None, preset: str) -> None:
        import imageio_ffmpeg

        try:
            exe = imageio_ffmpeg.get_ffmpeg_exe()
        except RuntimeError as e:
            raise VideoError(f"h264 needs imageio-ffmpeg's ffmpeg binary: {e}") from e
        w, h = self.size
        if w <= 0 or h <= 0 or w % 2 or h % 2:
            raise VideoError(f"h264 (yuv420p) needs an even frame size, got {w}x{h}")
        if not fps > 0:
            raise VideoError(f"frame rate must be positive, got {fps}")
        if bitrate_mbps is None or bitrate_mbps == 0:
            bitrate_mbps = h264_bitrate(w, h, fps)
        if not bitrate_mbps > 0:
            raise VideoError(f"bitrate_mbps must be positive (or 0 for the default), got "
                             f"{bitrate_mbps}")
        self.bitrate_mbps = float(bitrate_mbps)
        kbps = max(1, round(1000 * self.bitrate_mbps))
        gop = max(1, round(fps))
        rate = Fraction(fps).limit_denominator(1001)
        cmd = [exe, "-hide_banner", "-nostdin", "-loglevel", "error",
               "-y", "-f", "rawvideo", "-pix_fmt", "gray", "-s", f"{w}x{h}",
               "-r", f"{rate.numerator}/{rate.denominator}", "-i", "pipe:0",
               "-an", "-c:v", "libx264", "-preset", preset, "-profile:v", "high",
               "-pix_fmt", "yuv420p", "-b:v", f"{kbps}k", "-maxrate", f"{round(1.15 * kbps)}k",
               "-bufsize", f"{kbps}k", "-g", str(gop), "-keyint_min", str(gop),
               "-sc_threshold", "0", "-f", "mp4", str(self._tmp)]
        self._stderr = tempfile.TemporaryFile()
        try:
            self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                          stderr=self._stderr)
        except OSError as e:
            self._stderr.close()
            raise VideoError(f"cannot start ffmpeg for {self.path}: {e}") from e

    def _ffmpeg_failed(self, what: str) -> VideoError:
        """Stop ffmpeg, remove the partial file; the error quoting its stderr."""
        proc = self._proc
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        self._stderr.seek(0)
        tail = self._stderr.read().decode(errors="replace").strip()[-_STDERR_TAIL:]
        self._stderr.close()
        self._tmp.unlink(missing_ok=True)
        self._proc = None
        return VideoError(f"ffmpeg (libx264) failed {what} {self.path} "
                          f"(exit code {proc.returncode}): {tail or 'no message'}")

    def write(self, frame: np.ndarray) -> None:
        if frame.dtype != np.uint8 or frame.shape != (self.size[1], self.size[0]):
            raise VideoError(f"frame must be uint8 of shape {(self.size[1], self.size[0])}, "
                             f"got {frame.dtype} {frame.shape}")
        if self.codec == "h264":
            if self._proc is None:
                raise VideoError(f"writer for {self.path} is closed")
            try:
                self._proc.stdin.write(np.ascontiguousarray(frame).data)
            except (BrokenPipeError, OSError):
                raise self._ffmpeg_failed(f"at frame {self.frames} of") from None
        else:
            self._w.write(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
        self.frames += 1

    def close(self, ok: bool = True) -> None:
        if self.codec == "h264":
            self._close_h264(ok)
            return
        self._w.release()
        if ok:
            os.replace(self._tmp, self.path)
        else:
            self._tmp.unlink(missing_ok=True)

    def _close_h264(self, ok: bool) -> None:
        proc = self._proc
        if proc is None:  # already closed (or failed and cleaned up)
            return
        if not ok:
            proc.kill()
        try:
            proc.stdin.close()
        except (BrokenPipeError, OSError):
            pass
        proc.wait()
        if not ok:
            self._stderr.close()
            self._tmp.unlink(missing_ok=True)
            self._proc = None
            return
        if proc.returncode != 0 or not self._tmp.exists():
            raise self._ffmpeg_failed("writing")
        self._stderr.close()
        self._proc = None
        if self._timestamps is not None:
            if len(self._timestamps) != self.frames:
                self._tmp.unlink(missing_ok=True)
                raise VideoError(f"{self.path}: {len(self._timestamps)} timestamps for "
                                 f"{self.frames} frames")
            stamped = self._tmp.with_name(self._tmp.name + ".stamped.mp4")
            try:
                retime_video(self._tmp, stamped, self._timestamps)
            finally:
                self._tmp.unlink(missing_ok=True)
            os.replace(stamped, self.path)
            return
        os.replace(self._tmp, self.path)

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(ok=exc_type is None)

    def __del__(self) -> None:  # an h264 writer dropped unclosed: stop ffmpeg, no file
        if getattr(self, "_proc", None) is not None:
            self._close_h264(ok=False)


def retime_video(src: str | os.PathLike, dst: str | os.PathLike, times) -> None:
    """Copy an MP4 video with every frame re-stamped at ``times`` [s] (no re-encoding).

    The packets keep their bits; frame k (in presentation order) gets the
    presentation stamp ``times[k] − times[0]`` on a :data:`TIMESTAMP_RATE` clock
    and the decoding stamps stay increasing and no later than the presentation
    ones (shifted back by the largest reordering of the B-frames).
    """
    import av

    times = np.asarray(times, float)
    with av.open(str(src)) as inp, av.open(str(dst), "w", format="mp4") as out:
        s_in = inp.streams.video[0]
        s_out = out.add_stream_from_template(s_in)
        tb = Fraction(1, TIMESTAMP_RATE)
        s_out.time_base = tb
        packets = [p for p in inp.demux(s_in) if p.size]
        if len(packets) != len(times):
            raise VideoError(f"{src}: {len(packets)} frames but {len(times)} timestamps")
        rank = np.argsort(np.argsort([p.pts for p in packets]))
        pts = np.round((times - times[0])[rank] * TIMESTAMP_RATE).astype(np.int64)
        dts = np.sort(pts)
        dts = dts - int(max(0, (dts - pts).max()))
        for j, p in enumerate(packets):
            p.pts, p.dts, p.time_base, p.stream = int(pts[j]), int(dts[j]), tb, s_out
            out.mux(p)


def frame_timestamps(path: str | os.PathLike) -> np.ndarray | None:
    """Each frame's presentation instant [s] from the first, as the container stamps
    them (an MP4's packets, read without decoding), or None for a container without
    per-frame stamps (AVI: a constant rate)."""
    path = Path(path)
    if path.suffix.lower() not in (".mp4", ".mov", ".mkv", ".m4v"):
        return None
    import av

    with av.open(str(path)) as c:
        s = c.streams.video[0]
        pts = sorted(p.pts for p in c.demux(s) if p.size and p.pts is not None)
        if not pts:
            return None
        tb = float(s.time_base)
    t = np.asarray(pts, float) * tb
    return t - t[0]


class VideoReader:
    """Stream grey frames from a video file, one at a time.

    Raises :class:`VideoError` for a missing or unreadable file.
    Attributes: ``fps``, ``width``, ``height``, ``n_frames`` (as the
    container reports it; iteration stops at the real end).
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        if not self.path.exists():
            raise VideoError(f"video not found: {self.path}")
        self._cap = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)
        if not self._cap.isOpened():
            raise VideoError(f"cannot read video {self.path} (not a video OpenCV can decode)")
        self.fps = float(self._cap.get(cv2.CAP_PROP_FPS))
        self.width = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.n_frames = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))
        if self.fps <= 0 or self.width <= 0:
            raise VideoError(f"video {self.path} reports no frame rate or size")

    def __iter__(self) -> Iterator[np.ndarray]:
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        while True:
            ok, frame = self._cap.read()
            if not ok:
                return
            yield cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame

    def read(self, index: int) -> np.ndarray:
        """One frame by index (seeks)."""
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, index)
        ok, frame = self._cap.read()
        if not ok:
            raise VideoError(f"{self.path}: no frame {index}")
        return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)

    def close(self) -> None:
        self._cap.release()

    def __enter__(self) -> "VideoReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def short_tolerance(declared: int) -> float:
    """Frames a video may decode short of the count its container declares: 2 or 1 %,
    whichever is more (some MP4 containers estimate the count from the duration); the
    tolerance :func:`trussnb.method.tracking.track_video` also applies."""
    return max(2.0, 0.01 * declared)


def check_decodes(path: str | os.PathLike) -> int:
    """Check that a video decodes to (about) the frame count its container declares.

    A truncated file — a copy cut short, a faststart MP4 (its index first) whose
    tail is missing — still declares the full count, and OpenCV opens it; it then
    ends early, many frames short. The check first seeks to the last frame that
    must exist (:func:`short_tolerance` before the declared end) and reads it, so a
    complete video costs one seek; only if that fails is every frame decoded
    (``grab``) and counted, to tell a seek the container cannot do from a truncated
    file, and to name the count.

    Parameters
    ----------
    path : path-like
        The video file.

    Returns
    -------
    n_frames : int
        The declared frame count if the last frame was read, else the frames that
        decode (within :func:`short_tolerance` of the declared count); 0 if the
        container declares no count (nothing to compare).

    Raises
    ------
    VideoError
        The video cannot be opened (:class:`VideoReader`), or it decodes fewer
        frames than it declares, beyond the tolerance; the message names the file
        and both counts.
    """
    with VideoReader(path) as v:
        declared = v.n_frames
        if declared <= 0:
            return 0
        last = max(0, int(np.ceil(declared - short_tolerance(declared))) - 1)
        cap = v._cap
        cap.set(cv2.CAP_PROP_POS_FRAMES, last)
        ok = cap.grab()
        # a truncated faststart MP4 "seeks" to the last frame it has: check where it landed
        if ok and int(round(cap.get(cv2.CAP_PROP_POS_FRAMES))) == last + 1:
            return declared
        cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        decoded = 0
        while cap.grab():
            decoded += 1
    if declared - decoded > short_tolerance(declared):
        raise VideoError(f"{path}: only {decoded} of the {declared} frames its container "
                         f"declares decode; the file is truncated or damaged (a copy cut "
                         f"short?): give the complete video")
    return decoded
