"""Video files: one writer (a real codec) and one streaming reader of real cameras' formats.

Writer
------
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

Reader
------
:class:`VideoReader` reads, behind one interface (``fps``, ``width``,
``height``, ``n_frames``, ``bit_depth``, ``fps_source``; ``frames=`` a range,
``channel=``, ``dtype=``):

* **Video containers** OpenCV decodes (AVI, MP4, MOV, MKV...; the package's own
  videos, phones', action cameras'): 8-bit, decoded by OpenCV exactly as before
  (``cvtColor(frame, COLOR_BGR2GRAY)``). A stream of more than 8 bits a sample
  (16-bit FFV1 from a machine-vision recorder, 10-bit HEVC), which OpenCV would
  hand over as 8-bit, is decoded by PyAV at full depth. A warning where the
  container's rate (OpenCV's: frames / duration) and the rate of its frames'
  stamps (FFmpeg's ``r_frame_rate``) disagree: a variable-frame-rate video.
* **Photron** FASTCAM ``.cih``/``.cihx`` + ``.mraw`` (either file given, the
  partner beside it), 8-, packed 12- and 16-bit mono: the header read and the
  8/16-bit frames mapped as ``pyMRAW`` does (its arrays are the tests' reference),
  the packed 12 bits unpacked by pyMRAW itself (imported only then: its numba
  import alone is a second of start-up). The frame
  rate is the header's record rate over its save step (``Save Step`` of a
  .cih, ``frameInfo/skipFrame`` of a .cihx, which pyMRAW's header dict leaves
  out): 15000 fps saved every 100th frame is 150 fps. The bit depth is the
  effective bits (``EffectiveBit Depth``, at most the container's); 16-bit data
  whose effective bits are the high ones (``EffectiveBit Side: Higher``) is
  shifted down to them.
* **Phantom** ``.cine``, by ``cine-handler`` (module ``cine_reader``): the reader
  pyidi (from the lab of pyMRAW) uses for .cine; MIT, NumPy only, maintained.
  It keeps the linear data: 8-bit, plain 16-bit (its ``RealBPP`` bits), and
  Phantom's packed 10-bit through the camera's 10-to-12-bit linearisation table
  (12-bit linear, the table pycine uses). The alternatives: ``pycine`` (last
  release 2020, needs the GUI ``opencv-python`` beside the headless one, and
  rescales the data to black and white levels), Vision Research's own
  ``cinereader`` (GPL-3.0, pandas and numba; its packed 10-bit table gives 10-bit
  values), and FFmpeg's cine decoder (so OpenCV), which returns a packed file's
  10-bit codes as stored (companded, not linear), bit-replicated to 16 bits and
  then, through OpenCV, cut to 8. Two things are done here that cine-handler
  does not: the float frame rate is taken only where the setup block is long
  enough to hold it (in an older file that offset holds time stamps, e.g.
  3e204 "fps"), else the integer ``FrameRate``; and plain (unpacked) frames,
  stored bottom-up like a bitmap, are flipped upright, as Vision Research's
  reader and pycine do. The frames' own time stamps (tagged block 1002), where
  present, check the header's rate (a warning if they disagree).
* **Image sequences**: a folder of PNG/TIFF (or BMP/JPEG) files in natural order
  (``img_2`` before ``img_10``), or a printf pattern (``frames/img_%04d.png``), by
  OpenCV (``IMREAD_UNCHANGED``: 8- or 16-bit, grey or colour); ``fps`` must be given.
* **Arrays** in memory: ``VideoReader(array, fps=...)`` or
  :meth:`VideoReader.from_array`.

Deeper data is mapped linearly from its bit depth to ``uint8``
(``round(value * 255 / (2**bit_depth - 1))``, never ``value / 256`` of a 16-bit
container holding 12 bits), or kept at full depth as ``float32`` in the same
8-bit-level units. Every bad input is a one-line :class:`VideoError` naming the
file and what is wrong.
"""
from __future__ import annotations

import operator
import os
import re
import subprocess
import tempfile
import warnings
from fractions import Fraction
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

__all__ = ["CODECS", "VideoWriter", "VideoReader", "VideoError", "video_suffix",
           "h264_bitrate", "H264_ANCHOR", "H264_PRESET", "retime_video", "frame_timestamps",
           "TIMESTAMP_RATE", "check_decodes", "short_tolerance", "IMAGE_SUFFIXES",
           "reader_options"]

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
    """File suffix for ``codec``.

    Parameters
    ----------
    codec : str
        One of :data:`CODECS`.

    Returns
    -------
    str
        ``".avi"`` or ``".mp4"``.
    """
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
        """Append one frame.

        Parameters
        ----------
        frame : ndarray of uint8, shape (height, width)
            A grey frame of the writer's size.

        Raises
        ------
        VideoError
            Another dtype or shape, a closed ``h264`` writer, or ffmpeg failed.
        """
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
        """Finish the file: renamed to ``path`` if ``ok``, else removed.

        Parameters
        ----------
        ok : bool, optional
            The frames written are the video (False: an error; nothing is left).

        Raises
        ------
        VideoError
            ``h264``: ffmpeg failed, or the timestamps given are not one per frame.
        """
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

    Parameters
    ----------
    src : path-like
        The MP4 video.
    dst : path-like
        The copy written.
    times : array_like, shape (n_frames,)
        Each frame's instant [s], one per frame of ``src``.

    Raises
    ------
    VideoError
        ``times`` has another length than the video's frames.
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
    per-frame stamps (AVI: a constant rate).

    Parameters
    ----------
    path : path-like
        The video file.

    Returns
    -------
    times : ndarray or None
        One instant per frame, in presentation order, the first 0 [s]; None for a
        suffix other than .mp4, .mov, .mkv, .m4v, or a stream without stamps.
    """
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


#: Suffixes of the image files an image sequence may hold (case-insensitive); each
#: set is one kind (a folder must not mix kinds).
IMAGE_SUFFIXES = {".png": "png", ".tif": "tiff", ".tiff": "tiff", ".bmp": "bmp",
                  ".jpg": "jpeg", ".jpeg": "jpeg"}

#: OpenCV/FFmpeg containers named in the error for an unknown suffix (any other
#: suffix is still tried with OpenCV).
CONTAINER_SUFFIXES = (".avi", ".mp4", ".mov", ".mkv", ".m4v", ".webm")

_PRINTF = re.compile(r"%(0?)(\d*)d")           # a printf integer: %d, %4d, %04d
_CINE_TIME_BLOCK = 1002                        # tagged block: a TIME64 per image
_CINE_DFRAMERATE_END = 10408                   # setup offset past the float frame rate


class _Source:
    """What a format's reader tells :class:`VideoReader` (one per file format).

    ``frame(i)`` returns frame ``i`` (0-based, of the whole recording) at its own
    depth: an integer array (height, width), or (height, width, 3) in ``order``
    ("bgr" or "rgb"). ``frames(start, stop, step)`` yields a range in order.
    """

    kind = "?"
    path: Path | None = None
    name = "?"
    n = 0                      # frames in the recording (an OpenCV container: declared)
    width = height = 0
    fps: float | None = None
    fps_source = "header"
    bit_depth = 8
    full = 255                 # the value of white: 2**bit_depth - 1 (see _ContainerSource)
    colour = False
    order: str | None = None
    info: dict

    def frame(self, i: int) -> np.ndarray:
        raise NotImplementedError

    def frames(self, start: int, stop: int, step: int) -> Iterator[np.ndarray]:
        for i in range(start, stop, step):
            yield self.frame(i)

    def close(self) -> None:
        pass


def _lib(module: str, package: str, what: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise VideoError(f"reading {what} needs the {package} package (requirements.txt): "
                         f"{e}") from e


class _ContainerSource(_Source):
    """A video container OpenCV's FFmpeg back end decodes (the package's own videos).

    8-bit streams are decoded by OpenCV (BGR, the reader's behaviour before the other
    formats); a stream of more than 8 bits a sample (16-bit FFV1, 10-bit HEVC), which
    OpenCV would hand over as 8-bit, is decoded by PyAV at full depth instead.
    """

    kind = "opencv"

    def __init__(self, path: Path):
        self.path, self.name = path, str(path)
        self.order = "bgr"
        self.colour = True
        self._cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
        if not self._cap.isOpened():
            suffix = path.suffix.lower()
            if suffix and suffix not in CONTAINER_SUFFIXES:
                raise VideoError(
                    f"cannot read {path}: unknown suffix {path.suffix!r} (readable: Photron "
                    f".cih/.cihx/.mraw, Phantom .cine, a folder or printf pattern of "
                    f"PNG/TIFF images, or a container OpenCV decodes such as "
                    f"{' '.join(CONTAINER_SUFFIXES)}) and OpenCV cannot decode it")
            raise VideoError(f"cannot read video {path} (not a video OpenCV can decode)")
        self.fps = float(self._cap.get(cv2.CAP_PROP_FPS))
        self.width = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.n = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))
        if self.fps <= 0 or self.width <= 0:
            self._cap.release()
            raise VideoError(f"video {path} reports no frame rate or size")
        self.fps_source = "container"
        self.info = {"format": "opencv"}
        self._av = None
        self._probe()

    def _probe(self) -> None:
        """PyAV's view of the stream (header only): its sample depth, and its nominal
        rate against the average rate OpenCV reports."""
        try:
            import av

            c = av.open(str(self.path))
        except Exception:                    # PyAV cannot open what OpenCV can: no checks
            return
        keep = False
        try:
            if not c.streams.video:
                return
            s = c.streams.video[0]
            fmt = s.codec_context.format
            pix = fmt.name if fmt is not None else None
            bits = max((comp.bits for comp in fmt.components), default=8) if fmt else 8
            nominal = float(s.base_rate) if s.base_rate else 0.0
            self.info.update(pix_fmt=pix, codec=s.codec_context.name, nominal_rate=nominal,
                             average_rate=self.fps)
            if nominal > 0 and abs(nominal - self.fps) > 0.005 * nominal:
                warnings.warn(
                    f"{self.path}: the container's frame rate ({self.fps:.6g} fps, frames / "
                    f"duration) and its frames' stamps (nominal {nominal:.6g} fps) disagree: "
                    f"a variable-frame-rate video, or dropped frames? frame_timestamps() "
                    f"gives each frame's own instant", stacklevel=5)
            if bits > 8:
                keep = self._open_deep(c, s, pix, bits)
        finally:
            if not keep:
                c.close()

    def _open_deep(self, c, s, pix: str, bits: int) -> bool:
        """Decode a > 8-bit stream with PyAV; False (and a warning) if it cannot."""
        grey = pix.startswith("gray") and "f" not in pix[4:6]
        try:
            c.seek(0)
            first = next(c.decode(s))
            arr = first.to_ndarray() if grey else first.to_ndarray(format="rgb48le")
        except Exception as e:
            warnings.warn(f"{self.path}: a {bits}-bit stream ({pix}) that PyAV cannot decode "
                          f"({e}); read as 8-bit by OpenCV", stacklevel=6)
            return False
        self._av, self._stream, self._grey = c, s, grey
        self.bit_depth = bits
        # gray10le..gray16le keep the raw samples; other formats come as rgb48le, scaled
        # by swscale to the full 16-bit range
        self.full = (1 << bits) - 1 if grey else 65535
        self.colour, self.order = (not grey), (None if grey else "rgb")
        self._rewind()
        self.info.update(decoder="pyav", first_frame_shape=arr.shape)
        return True

    # -- PyAV (deep streams) ------------------------------------------------------------
    def _rewind(self) -> None:
        self._av.seek(0)
        self._gen = self._av.decode(self._stream)
        self._pos = 0                 # index of the frame next(self._gen) gives
        self._next = None             # a frame decoded ahead (a seek's landing)

    def _index(self, f) -> int:
        s = self._stream
        return int(round(float((f.pts - (s.start_time or 0)) * s.time_base) * self.fps))

    def _deep_seek(self, i: int) -> None:
        """Make frame ``i`` the next: decode on, or seek back (or far ahead) and check
        where the seek landed by the frame's stamp."""
        if i == self._pos:
            return
        if i < self._pos or i - self._pos > max(8, round(self.fps)):
            s = self._stream
            try:
                self._av.seek((s.start_time or 0) + int(i / self.fps / s.time_base),
                              stream=s, backward=True, any_frame=False)
                self._gen = self._av.decode(s)
                f = next(self._gen)
                k = self._index(f)
                if k > i:
                    raise ValueError("seek landed after the frame")
                self._pos, self._next = k, f
            except Exception:            # no seek, no stamps: from the start
                self._rewind()
        while self._pos < i:
            if self._take() is None:
                raise VideoError(f"{self.path}: no frame {i}")

    def _take(self):
        """The next decoded frame (None at the end)."""
        f, self._next = (self._next, None) if self._next is not None else \
            (next(self._gen, None), None)
        if f is not None:
            self._pos += 1
        return f

    def _deep_array(self, f) -> np.ndarray:
        return f.to_ndarray() if self._grey else f.to_ndarray(format="rgb48le")

    # -- the _Source interface -------------------------------------------------------------
    def frame(self, i: int) -> np.ndarray:
        if self._av is not None:
            self._deep_seek(i)
            f = self._take()
            if f is None:
                raise VideoError(f"{self.path}: no frame {i}")
            return self._deep_array(f)
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, i)
        ok, frame = self._cap.read()
        if not ok:
            raise VideoError(f"{self.path}: no frame {i}")
        return frame

    def frames(self, start: int, stop: int | None, step: int) -> Iterator[np.ndarray]:
        """Frames ``start, start + step, ...`` before ``stop``; ``stop`` None: on to the
        real end of the stream, whatever count the container declares."""
        k = start
        if self._av is not None:
            self._deep_seek(start)
            while stop is None or k < stop:
                f = self._take()
                if f is None:
                    return
                if (k - start) % step == 0:
                    yield self._deep_array(f)
                k += 1
            return
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, start)
        while stop is None or k < stop:
            if (k - start) % step:
                if not self._cap.grab():
                    return
            else:
                ok, frame = self._cap.read()
                if not ok:
                    return
                yield frame
            k += 1

    def close(self) -> None:
        self._cap.release()
        if self._av is not None:
            self._av.close()
            self._av = None


def _photron_pair(path: Path) -> tuple[Path, Path]:
    """(header, mraw) of a Photron recording given either file."""
    suffix = path.suffix.lower()
    if suffix in (".cih", ".cihx"):
        for cand in (path.with_suffix(".mraw"), path.with_suffix(".MRAW")):
            if cand.exists():
                return path, cand
        raise VideoError(f"Photron header {path} has no partner {path.with_suffix('.mraw').name}"
                         f" beside it (the frames)")
    for ext in (".cihx", ".cih", ".CIHX", ".CIH"):
        cand = path.with_suffix(ext)
        if cand.exists():
            return cand, path
    raise VideoError(f"Photron frames {path} have no header {path.with_suffix('.cihx').name} or "
                     f"{path.with_suffix('.cih').name} beside them (size, depth, frame rate)")


def _cihx_fields(header: Path) -> dict:
    """Fields of a .cihx's XML that pyMRAW's header dict leaves out: the save step
    (``frameInfo/skipFrame``), the first saved frame and the colour type."""
    import xml.etree.ElementTree as ET

    text = header.read_text(encoding="utf-8", errors="ignore")
    i, j = text.find("<cih>"), text.rfind("</cih>")
    if i < 0 or j < 0:
        return {}
    try:
        root = ET.fromstring(text[i:j + len("</cih>")])
    except ET.ParseError as e:
        raise VideoError(f"{header}: the cihx header's XML does not parse ({e})") from e
    out = {}
    for key, where in (("Save Step", "frameInfo/skipFrame"),
                       ("Start Frame", "frameInfo/startFrame"),
                       ("Color Type", "imageDataInfo/colorInfo/type")):
        node = root.find(where)
        if node is not None and (node.text or "").strip():
            t = node.text.strip()
            out[key] = int(t) if t.lstrip("-").isdigit() else t
    return out


def _read_cih(header: Path) -> dict:
    """A Photron header as pyMRAW's ``get_cih`` reads it (the same keys and values),
    without importing pyMRAW, whose import (numba) takes a second: ``.cih`` is
    "Key : Value" lines up to the first empty one; ``.cihx`` an XML ``<cih>`` block."""
    import xml.etree.ElementTree as ET

    if header.suffix.lower() == ".cih":
        cih = {}
        with open(header, "r", encoding="utf-8", errors="ignore") as f:
            for line in f:
                if line == "\n":
                    break
                parts = line.replace("\n", "").split(" : ")
                if len(parts) == 2:
                    key, value = parts
                    try:
                        cih[key] = float(value) if "." in value else int(value)
                    except ValueError:
                        cih[key] = value
        return cih
    text = header.read_text(encoding="utf-8", errors="ignore")
    i, j = text.find("<cih>"), text.rfind("</cih>")
    if i < 0 or j < 0:
        raise VideoError(f"{header}: no <cih> block (not a Photron .cihx header)")
    try:
        root = ET.fromstring(text[i:j + len("</cih>")])
    except ET.ParseError as e:
        raise VideoError(f"{header}: the cihx header's XML does not parse ({e})") from e

    def get(where, kind=str, default=None):
        node = root.find(where)
        if node is None or node.text is None:
            if default is not None:
                return default
            raise VideoError(f"{header}: the header has no {where}")
        return kind(node.text.strip())
    return {"Date": get("fileInfo/date", default=""),
            "Camera Type": get("deviceInfo/deviceName", default=""),
            "Record Rate(fps)": get("recordInfo/recordRate", float),
            "Shutter Speed(s)": get("recordInfo/shutterSpeed", float, 0.0),
            "Total Frame": get("frameInfo/totalFrame", int),
            "Original Total Frame": get("frameInfo/recordedFrame", int, 0),
            "Image Width": get("imageDataInfo/resolution/width", int),
            "Image Height": get("imageDataInfo/resolution/height", int),
            "File Format": get("imageFileInfo/fileFormat", default="MRaw"),
            "EffectiveBit Depth": get("imageDataInfo/effectiveBit/depth", int),
            "EffectiveBit Side": get("imageDataInfo/effectiveBit/side", default="Lower"),
            "Color Bit": get("imageDataInfo/colorInfo/bit", int),
            "Comment Text": get("basicInfo/comment", default="")}


class _PhotronSource(_Source):
    """Photron FASTCAM ``.cih``/``.cihx`` + ``.mraw`` (pyMRAW's layout; its unpacking of
    packed 12-bit frames)."""

    kind = "photron"

    def __init__(self, path: Path):
        header, mraw = _photron_pair(path)
        self.path, self.name = header, str(header)
        try:
            cih = _read_cih(header)
        except VideoError:
            raise
        except Exception as e:
            raise VideoError(f"{header}: not a Photron header ({type(e).__name__}: {e})") from e
        if str(cih.get("File Format", "mraw")).lower() != "mraw":
            raise VideoError(f"{header}: file format {cih.get('File Format')!r}; the reader "
                             f"takes MRaw recordings")
        if str(cih.get("EffectiveBit Side", "Lower")).lower() not in ("lower", "higher"):
            raise VideoError(f"{header}: unexpected EffectiveBit Side "
                             f"{cih.get('EffectiveBit Side')!r}")
        try:
            n, h, w = int(cih["Total Frame"]), int(cih["Image Height"]), int(cih["Image Width"])
            bit = int(cih["Color Bit"])
        except (KeyError, ValueError) as e:
            raise VideoError(f"{header}: the header lacks the frame count, size or bit "
                             f"depth ({e})") from e
        if header.suffix.lower() == ".cihx":
            cih = {**_cihx_fields(header), **cih}
        eff = int(cih.get("EffectiveBit Depth", bit) or bit)
        side = str(cih.get("EffectiveBit Side", "Lower")).lower()
        step = cih.get("Save Step")
        step = int(step) if isinstance(step, int) or str(step).isdigit() else None
        rate = cih.get("Record Rate(fps)")
        rate = float(rate) if isinstance(rate, (int, float)) else None
        self.n, self.height, self.width = n, h, w
        self._bit = bit
        self.bit_depth = min(bit, eff)
        self.full = (1 << self.bit_depth) - 1
        # a 16-bit container whose significant bits are its high ones: shift them down
        self._shift = bit - eff if (bit == 16 and eff < 16 and side == "higher") else 0
        if rate and rate > 0:
            self.fps = rate / (step if step and step > 0 else 1)
            self.fps_source = ("header (record rate / save step)" if step is not None
                               else "header")
        self.info = {"format": "photron", "header": str(header), "mraw": str(mraw),
                     "record_rate": rate, "save_step": step, "color_bit": bit,
                     "effective_bit_depth": eff, "effective_bit_side": side,
                     "color_type": cih.get("Color Type"),
                     "original_total_frame": cih.get("Original Total Frame"),
                     "start_frame": cih.get("Start Frame"), "camera": cih.get("Camera Type")}
        self._frame_bytes = h * w * bit // 8
        if bit == 12 and (h * w) % 2:
            raise VideoError(f"{header}: a 12-bit recording of an odd pixel count ({w}x{h})")
        size = mraw.stat().st_size
        if size < n * self._frame_bytes:
            raise VideoError(f"{mraw}: holds {size // max(1, self._frame_bytes)} of the {n} "
                             f"frames its header {header.name} declares; the file is "
                             f"truncated")
        if bit == 12:                        # packed: pyMRAW's unpacking (numba)
            pyMRAW = _lib("pyMRAW", "pyMRAW", "Photron 12-bit packed .mraw files")
            self._raw = np.memmap(mraw, dtype=np.uint8, mode="r", shape=(n * self._frame_bytes,))
            self._unpack = pyMRAW.nb_read_uint12
        elif bit in (8, 16):                 # as pyMRAW's load_images: the file mapped
            self._raw = np.memmap(mraw, dtype=np.uint8 if bit == 8 else np.uint16, mode="r",
                                  shape=(n, h, w))
        else:
            raise VideoError(f"{header}: {bit}-bit samples; Photron MRaw has 8, 12 or 16")

    def frame(self, i: int) -> np.ndarray:
        if self._bit == 12:
            b = self._frame_bytes
            f = self._unpack(self._raw[i * b:(i + 1) * b]).reshape(self.height, self.width)
        else:
            f = np.array(self._raw[i])           # a copy: no view into the mapped file
        return f >> self._shift if self._shift else f

    def close(self) -> None:
        raw = getattr(self, "_raw", None)
        mm = getattr(raw, "_mmap", None)
        self._raw = None
        if mm is not None:
            try:
                mm.close()
            except (BufferError, ValueError):    # a frame still refers to it: let gc do it
                pass


class _CineSource(_Source):
    """Phantom ``.cine`` (cine-handler, module ``cine_reader``)."""

    kind = "phantom"

    def __init__(self, path: Path):
        cr = _lib("cine_reader", "cine-handler", "Phantom .cine files")
        self.path, self.name = path, str(path)
        try:
            self._c = cr.Cine(str(path), keep_annotations=False, debayer=True)
        except Exception as e:
            raise VideoError(f"{path}: not a Phantom .cine file cine-handler reads "
                             f"({type(e).__name__}: {e})") from e
        c = self._c
        ih, setup, fh = c.image_header, c.camera_setup, c.file_header
        self.n, self._first = int(c.total_frames), int(c.first_frame_number)
        self.width, self.height = int(ih.biWidth), abs(int(ih.biHeight))
        bpp, real = int(ih.biBitCount), int(setup.RealBPP)
        packed10 = real == 10 and bpp in (16, 48)
        if bpp in (8, 24):
            self.bit_depth = 8
        elif packed10:
            self.bit_depth = 12           # Phantom's 10-bit packing: a LUT to 12-bit linear
        else:
            self.bit_depth = real if 8 < real <= 16 else 16
        self.full = (1 << self.bit_depth) - 1
        # bottom-up rows (a DIB) unless packed, as Vision Research's own reader and pycine
        self._flip = int(ih.biCompression) == 0 and int(ih.biHeight) > 0
        probe = c.frame
        self.colour = probe.ndim == 3
        self.order = ("bgr" if bpp in (24, 48) else "rgb") if self.colour else None
        length = int(setup.Length)
        dfr = float(setup.dFrameRate)
        # the float frame rate exists only in a setup block long enough to hold it
        if length >= _CINE_DFRAMERATE_END and np.isfinite(dfr) and dfr > 0:
            self.fps = dfr
        elif int(setup.FrameRate) > 0:
            self.fps = float(setup.FrameRate)
        self.fps_source = "header"
        stamps = self._stamps(bytes(setup.SetupData), length, self.n)
        self.info = {"format": "phantom cine", "frame_rate": int(setup.FrameRate),
                     "setup_length": length, "real_bpp": real, "bit_count": bpp,
                     "compression": int(ih.biCompression), "first_image": self._first,
                     "total_image_count": int(fh.TotalImageCount),
                     "exposure_ns": int(setup.ShutterNs), "flipped": self._flip}
        if stamps is not None and len(stamps) > 1:
            dt = float(np.median(np.diff(stamps)))
            if dt > 0:
                self.info["stamp_fps"] = 1.0 / dt
                if self.fps and abs(1.0 / dt - self.fps) > 0.01 * self.fps:
                    warnings.warn(f"{path}: the header's frame rate ({self.fps:.6g} fps) and "
                                  f"the frames' time stamps ({1.0 / dt:.6g} fps, median) "
                                  f"disagree", stacklevel=4)

    @staticmethod
    def _stamps(data: bytes, length: int, n: int) -> np.ndarray | None:
        """The images' TIME64 stamps [s] from the tagged blocks after the setup."""
        pos = length
        while pos + 8 <= len(data):
            size = int.from_bytes(data[pos:pos + 4], "little")
            tag = int.from_bytes(data[pos + 4:pos + 6], "little")
            if size < 8:
                return None
            if tag == _CINE_TIME_BLOCK:
                k = min(n, (size - 8) // 8, (len(data) - pos - 8) // 8)
                t = np.frombuffer(data, "<u4", count=2 * k, offset=pos + 8).reshape(k, 2)
                return t[:, 1].astype(float) + t[:, 0] / 2.0 ** 32
            pos += size
        return None

    def frame(self, i: int) -> np.ndarray:
        try:
            self._c.load_frame(self._first + i)
        except Exception as e:
            raise VideoError(f"{self.path}: frame {i} does not decode "
                             f"({type(e).__name__}: {e})") from e
        f = self._c.frame
        return np.ascontiguousarray(f[::-1]) if self._flip else f

    def close(self) -> None:
        self._c.close_file()


def _natural_key(name: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


class _SequenceSource(_Source):
    """A folder of image files (natural order) or a printf pattern (``img_%04d.png``)."""

    kind = "image sequence"

    def __init__(self, path: Path, pattern: bool):
        self.path, self.name = path, str(path)
        if pattern:
            files, gaps = self._match(path)
        else:
            files, gaps = self._listing(path), 0
        self.files = files
        first = self._imread(files[0])
        if first.ndim == 3 and first.shape[2] == 4:
            first = first[..., :3]
        self._shape, self._dtype = first.shape, first.dtype
        if first.dtype not in (np.uint8, np.uint16):
            raise VideoError(f"{files[0]}: {first.dtype} samples; an image sequence takes "
                             f"8- or 16-bit integer images")
        self.n = len(files)
        self.height, self.width = first.shape[:2]
        self.colour = first.ndim == 3
        self.order = "bgr" if self.colour else None
        self.bit_depth = 8 * first.dtype.itemsize
        self.full = (1 << self.bit_depth) - 1
        self.fps = None
        self.info = {"format": "image sequence", "first": str(files[0]),
                     "last": str(files[-1]), "numbering_gaps": gaps}
        self._first = first

    @staticmethod
    def _listing(folder: Path) -> list[Path]:
        files = [p for p in folder.iterdir()
                 if p.is_file() and not p.name.startswith(".")
                 and p.suffix.lower() in IMAGE_SUFFIXES]
        if not files:
            raise VideoError(f"{folder}: an empty folder (no image files: "
                             f"{' '.join(sorted(IMAGE_SUFFIXES))})")
        kinds = sorted({IMAGE_SUFFIXES[p.suffix.lower()] for p in files})
        if len(kinds) > 1:
            raise VideoError(f"{folder}: the folder mixes {' and '.join(kinds)} images; give "
                             f"a printf pattern (e.g. {folder / 'img_%04d.png'}) for one of them")
        return sorted(files, key=lambda p: _natural_key(p.name))

    @staticmethod
    def _match(pattern: Path) -> tuple[list[Path], int]:
        folder, name = pattern.parent, pattern.name
        specs = list(_PRINTF.finditer(name))
        if len(specs) != 1:
            raise VideoError(f"{pattern}: a pattern takes one printf number (%d, %04d) in the "
                             f"file name, found {len(specs)}")
        m = specs[0]
        spec = m.group(0)
        rx = re.compile(re.escape(name[:m.start()]) + r"(\d+)" + re.escape(name[m.end():]) + "$")
        if not folder.is_dir():
            raise VideoError(f"{pattern}: the folder {folder} of the pattern is not found")
        hits = []
        for p in folder.iterdir():
            mm = rx.match(p.name)
            if mm and p.is_file() and spec % int(mm.group(1)) == mm.group(1):
                hits.append((int(mm.group(1)), p))
        if not hits:
            raise VideoError(f"{pattern}: the pattern matches no file in {folder}")
        hits.sort()
        nums = [k for k, _ in hits]
        gaps = nums[-1] - nums[0] + 1 - len(nums)
        if gaps:
            warnings.warn(f"{pattern}: the numbering runs {nums[0]}..{nums[-1]} with {gaps} "
                          f"number(s) missing; the {len(nums)} files are taken 1 / fps "
                          f"apart", stacklevel=5)
        return [p for _, p in hits], gaps

    @staticmethod
    def _imread(p: Path) -> np.ndarray:
        f = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
        if f is None:
            raise VideoError(f"{p}: not an image OpenCV can read")
        if f.ndim == 3 and f.shape[2] == 2:       # grey + alpha
            f = f[..., 0]
        return f

    def frame(self, i: int) -> np.ndarray:
        if i == 0:
            return self._first.copy()
        p = self.files[i]
        f = self._imread(p)
        if f.ndim == 3 and f.shape[2] == 4:
            f = f[..., :3]
        if f.shape != self._shape or f.dtype != self._dtype:
            raise VideoError(f"{p}: {f.dtype} {f.shape} where the sequence's first image "
                             f"{self.files[0].name} is {self._dtype} {self._shape}")
        return f


class _ArraySource(_Source):
    """Frames already in memory: (n, h, w) grey or (n, h, w, 3) RGB, uint8 or uint16."""

    kind = "array"

    def __init__(self, frames: np.ndarray):
        a = np.asarray(frames)
        self.name = f"array {a.dtype} {a.shape}"
        if a.ndim not in (3, 4) or (a.ndim == 4 and a.shape[3] != 3) or 0 in a.shape:
            raise VideoError(f"{self.name}: frames must be (n, height, width) grey or "
                             f"(n, height, width, 3) RGB")
        if a.dtype not in (np.uint8, np.uint16):
            raise VideoError(f"{self.name}: frames must be uint8 or uint16 (scale floats to "
                             f"integers of a stated bit depth)")
        self._a = a
        self.n, self.height, self.width = a.shape[:3]
        self.colour = a.ndim == 4
        self.order = "rgb" if self.colour else None
        self.bit_depth = 8 * a.dtype.itemsize
        self.full = (1 << self.bit_depth) - 1
        self.info = {"format": "array"}

    def frame(self, i: int) -> np.ndarray:
        return self._a[i].copy()


def _open_source(path) -> _Source:
    if isinstance(path, np.ndarray):
        return _ArraySource(path)
    p = Path(path)
    if not p.exists():
        if _PRINTF.search(p.name):
            return _SequenceSource(p, pattern=True)
        raise VideoError(f"video not found: {p}")
    if p.is_dir():
        return _SequenceSource(p, pattern=False)
    suffix = p.suffix.lower()
    if suffix in (".cih", ".cihx", ".mraw"):
        return _PhotronSource(p)
    if suffix == ".cine":
        return _CineSource(p)
    if suffix in IMAGE_SUFFIXES:
        raise VideoError(f"{p} is one image: give its folder, or a printf pattern such as "
                         f"{p.parent / 'img_%04d.png'}, for an image sequence")
    return _ContainerSource(p)


def _frame_range(frames, total: int, name: str) -> tuple[int, int, int]:
    """(start, stop, step) of ``frames`` (None, a slice or "START:STOP[:STEP]")."""
    if frames is None:
        return 0, total, 1
    text = frames
    if isinstance(frames, str):
        parts = frames.split(":")
        if len(parts) not in (2, 3):
            raise VideoError(f"{name}: frames={frames!r} is not a range START:STOP")
        try:
            vals = [int(v) if v.strip() else None for v in parts]
        except ValueError:
            raise VideoError(f"{name}: frames={frames!r} is not a range START:STOP of "
                             f"integers") from None
        frames = slice(*vals)
    elif isinstance(frames, range):
        frames = slice(frames.start, frames.stop, frames.step)
    if not isinstance(frames, slice):
        raise VideoError(f"{name}: frames must be a slice or a 'START:STOP' string, got "
                         f"{type(frames).__name__}")
    if isinstance(text, slice):
        text = f"{'' if frames.start is None else frames.start}:" \
               f"{'' if frames.stop is None else frames.stop}"
    try:
        start, stop, step = (None if v is None else operator.index(v)
                             for v in (frames.start, frames.stop, frames.step))
    except TypeError:
        raise VideoError(f"{name}: frames={frames!r} must have integer bounds") from None
    step = 1 if step is None else step
    if step < 1:
        raise VideoError(f"{name}: frames={text!r}: the step must be a positive integer")
    start = 0 if start is None else (start + total if start < 0 else start)
    stop = total if stop is None else (stop + total if stop < 0 else stop)
    if not (0 <= start < stop <= total):
        raise VideoError(f"{name}: frame range {text!r} is out of bounds: the video has "
                         f"{total} frames (0:{total})")
    return start, stop, step


class VideoReader:
    """Stream grey frames from a camera's recording, one at a time.

    One reader for every format (see the module docstring): a video container OpenCV
    decodes (the package's own videos, phones', action cameras'), Photron
    ``.cih``/``.cihx`` + ``.mraw``, Phantom ``.cine``, a folder or printf pattern of
    PNG/TIFF images, and frames in a NumPy array.

    Parameters
    ----------
    path : path-like or ndarray
        The recording: a video file; a Photron header (``.cih``, ``.cihx``) or its
        ``.mraw`` (the partner is found beside it, same stem); a ``.cine``; a folder
        of images (natural order: ``img_2`` before ``img_10``) or a printf pattern
        (``frames/img_%04d.png``); or an array, as :meth:`from_array`.
    fps : float, optional
        Frame rate [1/s]. Overrides the rate of the header or container
        (``fps_source`` becomes "given"); required for an image sequence or an array.
    frames : slice or str, optional
        The frames to read, ``slice(100, 600)`` or ``"100:600"`` (Python's rules,
        negative from the end; a step ``"::2"`` divides ``fps``); default all.
        Out of the recording's bounds is an error.
    channel : {"grey", "r", "g", "b"}, optional
        A colour source's luminance (``grey``, the default: 0.299 R + 0.587 G +
        0.114 B, OpenCV's), or one channel. A monochrome source takes only ``grey``.
    dtype : {"uint8", "float32"}
        ``uint8`` (default): deeper data mapped linearly from its bit depth,
        ``round(value * 255 / (2**bit_depth - 1))``. ``float32``: the full depth,
        in the same 8-bit-level units (``value * 255 / (2**bit_depth - 1)``), so an
        8-bit source gives its values exactly.
    bit_depth : int, optional
        The significant bits of the samples, overriding the header's (or the
        dtype's: a 16-bit TIFF or array that holds 12-bit data, ``bit_depth=12``).
        Values above ``2**bit_depth - 1`` are clipped to it.

    Attributes
    ----------
    fps : float
        Frame rate [1/s] of the frames read (the range's step included).
    fps_source : str
        Where ``fps`` comes from: "container", "header", "header (record rate /
        save step)", "given" (with " / step k" for a stepped range).
    width, height : int
        Frame size [px].
    n_frames : int
        Frames in the range. An OpenCV container's count is the one it declares
        (iteration over a whole video stops at its real end).
    bit_depth : int
        Significant bits of a sample (8, 10, 12, 14, 16): from the header where it
        says, else the sample type.
    kind : str
        "opencv", "photron", "phantom", "image sequence" or "array".
    info : dict
        The format's header facts (record rate, save step, pixel format...).
    path : Path or None
        The file (a Photron recording's header), folder or pattern; None for an array.

    Raises
    ------
    VideoError
        One line naming the file and what is wrong: not found; unknown suffix that
        OpenCV cannot decode; a Photron file without its partner; an empty folder;
        a pattern that matches nothing; a frame range out of bounds; no ``fps`` for
        an image sequence or array; a bad ``channel``, ``dtype`` or ``bit_depth``.

    Warns
    -----
    UserWarning
        An OpenCV container whose average rate and nominal (stamp) rate disagree; a
        Phantom file whose header rate and frame stamps disagree; a pattern's
        numbering with gaps; a 16-bit sequence or array whose values fit 12 bits.

    Notes
    -----
    Iteration yields the range's frames (each ``(height, width)``, ``dtype``);
    :meth:`read` returns one by its index in the range. For an 8-bit OpenCV
    container, ``channel="grey"`` and ``dtype="uint8"`` (the defaults) give exactly
    OpenCV's ``cvtColor(frame, COLOR_BGR2GRAY)``, as the reader always did.
    """

    def __init__(self, path, *, fps: float | None = None, frames=None,
                 channel: str | None = None, dtype="uint8", bit_depth: int | None = None):
        name = f"array {path.dtype} {path.shape}" if isinstance(path, np.ndarray) else str(path)
        # check the cheap arguments first: no file is opened for a bad one
        self.dtype = self._check_dtype(dtype, name)
        self.channel = self._check_channel(channel, name)
        if fps is not None:
            try:
                ok = float(fps) > 0 and np.isfinite(float(fps))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise VideoError(f"{name}: fps must be a positive number, got {fps!r}")
        src = _open_source(path)
        self._src = src
        try:
            self._setup(src, fps, frames, bit_depth)
        except BaseException:
            src.close()
            raise

    @staticmethod
    def _check_dtype(dtype, name: str):
        try:
            d = np.dtype(dtype)
        except TypeError:
            d = None
        if d not in (np.dtype(np.uint8), np.dtype(np.float32)):
            raise VideoError(f"{name}: dtype must be 'uint8' or 'float32', got {dtype!r}")
        return d

    @staticmethod
    def _check_channel(channel, name: str) -> str:
        c = "grey" if channel is None else str(channel).lower()
        c = {"gray": "grey", "red": "r", "green": "g", "blue": "b"}.get(c, c)
        if c not in ("grey", "r", "g", "b"):
            raise VideoError(f"{name}: channel must be 'grey', 'r', 'g' or 'b', got {channel!r}")
        return c

    def _setup(self, src: _Source, fps, frames, bit_depth) -> None:
        self.kind, self.path, self.info = src.kind, src.path, src.info
        self.width, self.height = src.width, src.height
        self.files = getattr(src, "files", None)
        name = src.name
        if fps is not None:
            self.fps, self.fps_source = float(fps), "given"
        elif src.fps:
            self.fps, self.fps_source = float(src.fps), src.fps_source
        elif src.kind in ("image sequence", "array"):
            raise VideoError(f"{name}: an {src.kind} carries no frame rate: give fps=")
        else:
            raise VideoError(f"{name}: the header gives no frame rate: give fps=")
        if not src.colour and self.channel != "grey":
            raise VideoError(f"{name}: channel={self.channel!r} needs a colour source; this "
                             f"one is monochrome (channel='grey')")
        full = src.full
        if bit_depth is not None:
            try:
                b = operator.index(bit_depth)
            except TypeError:
                b = -1
            container = 8 if (src.full == 255 and src.bit_depth == 8) else 16
            if not 8 <= b <= container:
                raise VideoError(f"{name}: bit_depth must be an integer from 8 to the "
                                 f"samples' {container} bits, got {bit_depth!r}")
            self.bit_depth, full = b, (1 << b) - 1
        else:
            self.bit_depth = src.bit_depth
            if src.kind in ("image sequence", "array") and self.bit_depth == 16:
                top = int(np.max(src.frame(0)))
                if top <= 4095:
                    warnings.warn(f"{name}: 16-bit samples, and the first frame's largest "
                                  f"is {top}: if the data are 12-bit, give bit_depth=12 "
                                  f"(mapped from 16 bits they come out dark)", stacklevel=3)
        self._full = full
        self._lut = None
        if self.dtype == np.uint8 and full != 255:
            self._lut = np.rint(np.arange(full + 1) * 255.0 / full).astype(np.uint8)
        self._start, self._stop, self._step = _frame_range(frames, src.n, name)
        self.n_frames = len(range(self._start, self._stop, self._step))
        if self._step > 1:
            self.fps /= self._step
            self.fps_source += f" / step {self._step}"
        self._whole = frames is None

    @classmethod
    def from_array(cls, frames: np.ndarray, *, fps: float, frames_range=None,
                   channel: str | None = None, dtype="uint8",
                   bit_depth: int | None = None) -> "VideoReader":
        """A reader of frames already in memory.

        Parameters
        ----------
        frames : ndarray, shape (n, height, width) or (n, height, width, 3)
            Grey frames, or RGB ones (channel order R, G, B), uint8 or uint16.
        fps : float
            Frame rate [1/s].
        frames_range : slice or str, optional
            As ``frames`` of :class:`VideoReader`.
        channel, dtype, bit_depth
            As for :class:`VideoReader` (``bit_depth``: e.g. 12 for 12-bit data in
            uint16; default the dtype's 8 or 16).

        Returns
        -------
        VideoReader
            ``kind`` "array", ``fps_source`` "given".

        Raises
        ------
        VideoError
            Not a 3-D grey or 4-D RGB uint8/uint16 array, no ``fps``, or a bad range,
            channel or dtype.
        """
        if not isinstance(frames, np.ndarray):
            raise VideoError(f"from_array takes an ndarray, got {type(frames).__name__}")
        return cls(frames, fps=fps, frames=frames_range, channel=channel, dtype=dtype,
                   bit_depth=bit_depth)

    # -- frames ---------------------------------------------------------------------------
    @property
    def _cap(self):
        """The OpenCV capture of an OpenCV container (None for the other formats)."""
        return getattr(self._src, "_cap", None)

    def _convert(self, f: np.ndarray) -> np.ndarray:
        src, full = self._src, self._full
        if f.ndim == 3:
            order = src.order or "bgr"
            if self.channel == "grey":
                code = cv2.COLOR_BGR2GRAY if order == "bgr" else cv2.COLOR_RGB2GRAY
                if f.dtype == np.uint8 and full == 255:
                    # the reader's 8-bit grey, as always (float32: the same values)
                    g = cv2.cvtColor(f, code)
                    return g if self.dtype == np.uint8 else g.astype(np.float32)
                f = cv2.cvtColor(np.ascontiguousarray(f, dtype=np.float32), code)
            else:
                k = "rgb".index(self.channel)
                f = f[..., 2 - k if order == "bgr" else k]
        if self.dtype == np.uint8:
            if full == 255 and f.dtype == np.uint8:
                return f
            if self._lut is not None and f.dtype.kind == "u":
                return self._lut[np.minimum(f, full) if int(f.max()) > full else f]
            return np.clip(np.rint(f * (255.0 / full)), 0, 255).astype(np.uint8)
        if full == 255:
            return f.astype(np.float32)
        if f.dtype.kind == "u":
            g = np.minimum(f, full).astype(np.float64)
        else:
            g = np.clip(f.astype(np.float64), 0, full)
        return (g * 255.0 / full).astype(np.float32)

    def __iter__(self) -> Iterator[np.ndarray]:
        src = self._src
        stop = None if (self._whole and isinstance(src, _ContainerSource)) else self._stop
        for f in src.frames(self._start, stop, self._step):
            yield self._convert(f)

    def read(self, index: int) -> np.ndarray:
        """One frame by its index in the range (seeks).

        Parameters
        ----------
        index : int
            0 to ``n_frames - 1`` (0: the range's first frame).

        Returns
        -------
        frame : ndarray, shape (height, width)
            Of ``dtype``.

        Raises
        ------
        VideoError
            No such frame (out of the range, or the container ends before it).
        """
        try:
            k = operator.index(index)
        except TypeError:
            raise VideoError(f"{self._src.name}: a frame index is an integer, got "
                             f"{index!r}") from None
        if not 0 <= k < self.n_frames:
            raise VideoError(f"{self._src.name}: no frame {k} (it has {self.n_frames})")
        return self._convert(self._src.frame(self._start + k * self._step))

    def close(self) -> None:
        """Release the file (the capture, the memory map, the open .cine)."""
        self._src.close()

    def __enter__(self) -> "VideoReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"VideoReader({self._src.name!r}: {self.kind}, {self.width}x{self.height}, "
                f"{self.n_frames} frames at {self.fps:.6g} fps ({self.fps_source}), "
                f"{self.bit_depth}-bit)")


def reader_options(fps: float | None = None, frames=None, channel: str | None = None
                   ) -> dict:
    """The :class:`VideoReader` options a caller was given, without the ones left unset.

    Parameters
    ----------
    fps : float, optional
        Frame rate over the recording's own [1/s].
    frames : slice or str, optional
        The frames to read (``"START:STOP"``).
    channel : {"grey", "r", "g", "b"}, optional
        Luminance or one colour channel.

    Returns
    -------
    dict
        The options that are not None, as ``VideoReader``'s keywords.

    Examples
    --------
    >>> reader_options(fps=150.0, frames=None)
    {'fps': 150.0}
    """
    return {k: v for k, v in dict(fps=fps, frames=frames, channel=channel).items()
            if v is not None}


def short_tolerance(declared: int) -> float:
    """Frames a video may decode short of the count its container declares: 2 or 1 %,
    whichever is more (some MP4 containers estimate the count from the duration); the
    tolerance :func:`trussnb.stages.video_tracking.track_video` also applies.

    Parameters
    ----------
    declared : int
        The frame count the container declares.

    Returns
    -------
    tolerance : float
        Frames [1].
    """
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
        if v._cap is None:           # a camera file or image sequence: its count is exact
            return declared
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
