"""Video files: one writer (a real codec) and one streaming reader.

Codecs (OpenCV's FFmpeg back end): ``mjpg`` (Motion-JPEG in AVI, intra-frame
like many machine-vision cameras; the default), ``mp4v`` (MPEG-4 Part 2 in
MP4, inter-frame) and ``ffv1`` (lossless, AVI). Frames are grey; they are
written as 3-channel BGR, which every codec accepts, and read back as grey.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

__all__ = ["CODECS", "VideoWriter", "VideoReader", "VideoError", "video_suffix"]

CODECS = {"mjpg": ("MJPG", ".avi"), "mp4v": ("mp4v", ".mp4"), "ffv1": ("FFV1", ".avi")}


class VideoError(IOError):
    """A video cannot be opened, read or written."""


def video_suffix(codec: str) -> str:
    """File suffix for ``codec``."""
    return CODECS[codec][1]


class VideoWriter:
    """Write grey uint8 frames of one size to ``path`` (a context manager).

    The file is written under a temporary name and renamed on a clean close,
    so an interrupted run never leaves a truncated video under the real name.
    """

    def __init__(self, path: str | os.PathLike, fps: float, size: tuple[int, int], *,
                 codec: str = "mjpg"):
        if codec not in CODECS:
            raise VideoError(f"unknown codec {codec!r}; choose one of {', '.join(CODECS)}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")
        fourcc, _ = CODECS[codec]
        self.size = tuple(int(v) for v in size)  # (width, height)
        self._w = cv2.VideoWriter(str(self._tmp), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*fourcc),
                                  float(fps), self.size, True)
        if not self._w.isOpened():
            raise VideoError(f"cannot open a {codec} writer for {self.path}")
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        if frame.dtype != np.uint8 or frame.shape != (self.size[1], self.size[0]):
            raise VideoError(f"frame must be uint8 of shape {(self.size[1], self.size[0])}, "
                             f"got {frame.dtype} {frame.shape}")
        self._w.write(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
        self.frames += 1

    def close(self, ok: bool = True) -> None:
        self._w.release()
        if ok:
            os.replace(self._tmp, self.path)
        else:
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(ok=exc_type is None)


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
