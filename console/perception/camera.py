"""The ``Camera`` interface and its OpenCV ``VideoCapture`` backend (device index, stream URL, video file).

A reader thread grabs frames as they come, keeps only the newest under a lock and sets an event, so
the control thread's ``read_latest`` never blocks on the device and can refuse a stale frame. A video
file is played at its own frame rate (or ``fps``) and can loop, so a recording stands in for a camera.
"""

from __future__ import annotations

import threading
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from console.errors import UserError


@dataclass(frozen=True)
class CameraFrame:
    """One image and when it was read."""

    rgb: np.ndarray  # (H, W, 3) uint8, RGB order
    t: float  # time.monotonic() s when the frame was read from the device
    index: int = 0  # frames read since the camera opened, from 0


class Camera(ABC):
    """A frame source. ``read_latest`` may be called from any thread; it never blocks."""

    @abstractmethod
    def read_latest(self, max_age_ms: float = 500.0) -> CameraFrame | None:
        """The newest frame, or None when there is none yet or it is older than ``max_age_ms``."""

    def wait_new(self, timeout_s: float) -> bool:
        """Block until a frame newer than the last ``read_latest`` arrives; False on timeout."""
        time.sleep(timeout_s)
        return False

    @abstractmethod
    def close(self) -> None:
        """Stop reading and release the device (bounded: returns within about a second)."""

    def __enter__(self) -> Camera:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True, kw_only=True)
class OpenCVCameraConfig:
    source: str | int  # device index (0, "0"), stream URL, or a video file path
    loop: bool = False  # restart a video file at its end (else the last frame goes stale)
    fps: float | None = None  # pace of a video file; None: the file's own frame rate (30 when unknown)
    width: int | None = None  # ask a live device for this size (it may ignore it)
    height: int | None = None


def parse_source(source: str | int) -> str | int:
    """"0" -> 0 (a device index); anything else stays a path or URL."""
    if isinstance(source, int):
        return source
    text = str(source).strip()
    return int(text) if text.isdigit() else text


class OpenCVCamera(Camera):
    def __init__(self, config: OpenCVCameraConfig) -> None:
        import cv2

        self._cv2 = cv2
        self.config = config
        self.source = parse_source(config.source)
        self.is_file = isinstance(self.source, str) and "://" not in self.source
        if self.is_file and not Path(self.source).is_file():
            raise UserError(f"camera video file not found: {self.source}")
        self._cap = cv2.VideoCapture(self.source)
        if not self._cap.isOpened():
            self._cap.release()
            raise UserError(f"cannot open camera {config.source!r}")
        if not self.is_file:
            if config.width:
                self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, config.width)
            if config.height:
                self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, config.height)
        file_fps = self._cap.get(cv2.CAP_PROP_FPS) if self.is_file else 0.0
        self.fps = config.fps or (file_fps if file_fps and file_fps > 0 else 30.0)
        self._lock = threading.Lock()
        self._new = threading.Event()
        self._stop = threading.Event()
        self._frame: CameraFrame | None = None
        self._count = 0
        self.ended = False  # a non-looping file reached its end
        self.error: str | None = None  # why reading stopped, when it did
        self._thread = threading.Thread(target=self._read_loop, name="camera-reader", daemon=True)
        self._thread.start()

    def _read_loop(self) -> None:
        cv2 = self._cv2
        period = 1.0 / self.fps
        next_t = time.monotonic()
        failures = 0
        while not self._stop.is_set():
            ok, bgr = self._cap.read()
            if not ok:
                if self.is_file and self.config.loop and self._count > 0:
                    self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
                    continue
                if self.is_file:
                    self.ended = True
                    return
                failures += 1
                if failures > 50:
                    self.error = f"camera {self.config.source!r} stopped delivering frames"
                    return
                self._stop.wait(0.02)
                continue
            failures = 0
            frame = CameraFrame(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), time.monotonic(), self._count)
            with self._lock:
                self._frame = frame
                self._count += 1
            self._new.set()
            if self.is_file:  # a file reads as fast as the disk: pace it like a camera
                next_t += period
                delay = next_t - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
                else:
                    next_t = time.monotonic()

    def read_latest(self, max_age_ms: float = 500.0) -> CameraFrame | None:
        with self._lock:
            frame = self._frame
        self._new.clear()
        if frame is None or (time.monotonic() - frame.t) * 1e3 > max_age_ms:
            return None
        return frame

    def wait_new(self, timeout_s: float) -> bool:
        return self._new.wait(timeout_s)

    @property
    def frames_read(self) -> int:
        with self._lock:
            return self._count

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        if not self._thread.is_alive():
            self._cap.release()  # releasing under a blocked read() could crash the reader


def open_camera(source: str | int, **options) -> Camera:
    """An OpenCV camera for ``--camera`` (device index, URL or file); options as ``OpenCVCameraConfig``."""
    return OpenCVCamera(OpenCVCameraConfig(source=source, **options))
