"""Camera frames as LeRobot v3.0 video files (``export lerobot --video``), encoded with PyAV.

LeRobot's default video features (0.7.1, ``RGBEncoderConfig``): AV1 by libsvtav1, yuv420p, a keyframe
every 2 frames; but CRF 4 rather than LeRobot's 30, so that a frame decodes within 2 grey levels of
its source on average (measured on 210 sim frames at 128x96, worst frame's mean luma error: 1.36 at
CRF 4, 2.32 at 10, 3.24 at 30; 1.4 MB per episode at CRF 4, 0.4 MB at 30, 5 MB as PNG). Many episodes go one after another into one mp4 per camera; an episode is found by its
``from_timestamp``/``to_timestamp`` in that file, and a new file starts once one passes
``video_files_size_in_mb``. yuv420p halves the colour resolution, so a frame decodes close to its
source on average but not exactly at sharp colour edges; the ``image`` export stays lossless.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CODEC = "libsvtav1"
CODEC_NAME = "av1"  # as info.json names it
PIX_FMT = "yuv420p"
GOP = 2
CRF = 4


def video_info(fps: int) -> dict:
    """The ``info`` block of a video feature in info.json."""
    return {"video.fps": fps, "video.codec": CODEC_NAME, "video.pix_fmt": PIX_FMT, "video.is_depth_map": False,
            "video.channels": 3, "has_audio": False}


@dataclass(frozen=True)
class EpisodeSpan:
    """Where one episode's frames are: which file, and from/to which timestamp in it (seconds)."""

    chunk_index: int
    file_index: int
    from_timestamp: float
    to_timestamp: float


class VideoFiles:
    """Appends episodes to ``videos/<key>/chunk-XXX/file-YYY.mp4`` under ``root``, rolling over by size."""

    def __init__(self, root: Path, path_template: str, key: str, fps: int, height: int, width: int,
                 limit_bytes: int, files_per_chunk: int):
        import av

        os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 prints its whole configuration otherwise
        self._av = av
        self.root, self.template, self.key, self.fps = root, path_template, key, fps
        self.size, self.limit, self.files_per_chunk = (height, width), limit_bytes, files_per_chunk
        if height % 2 or width % 2:
            raise ValueError(f"yuv420p video needs an even frame size, got {width}x{height}")
        self.chunk, self.file = 0, -1
        self._container = None
        self._frames_in_file = 0
        self.files: list[Path] = []

    def _open_next(self) -> None:
        self.close()
        self.file += 1
        if self.file == self.files_per_chunk:
            self.chunk, self.file = self.chunk + 1, 0
        path = self.root / self.template.format(video_key=self.key, chunk_index=self.chunk, file_index=self.file)
        path.parent.mkdir(parents=True, exist_ok=True)
        self._path = path
        self._container = self._av.open(str(path), "w")
        stream = self._container.add_stream(CODEC, rate=self.fps)
        stream.height, stream.width = self.size
        stream.pix_fmt = PIX_FMT
        stream.options = {"g": str(GOP), "crf": str(CRF)}
        self._stream = stream
        self._frames_in_file = 0
        self.files.append(path)

    def append(self, rgb: np.ndarray) -> EpisodeSpan:
        """Encode one episode's frames (N, H, W, 3) uint8; returns where they are."""
        if self._container is None or self._written_bytes() > self.limit:
            self._open_next()
        start = self._frames_in_file
        for frame in rgb:
            vf = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(frame), format="rgb24")
            vf.pts = self._frames_in_file
            self._container.mux(self._stream.encode(vf))
            self._frames_in_file += 1
        return EpisodeSpan(self.chunk, self.file, start / self.fps, self._frames_in_file / self.fps)

    def _written_bytes(self) -> int:
        """What the current file holds so far (the encoder buffers frames before the first packet)."""
        return self._path.stat().st_size if self._path.exists() else 0

    def close(self) -> None:
        """Flush the encoder and close the current file (its moov atom is written here)."""
        if self._container is not None:
            self._container.mux(self._stream.encode(None))
            self._container.close()
            self._container = None


def decode_frames(path: Path) -> np.ndarray:
    """All frames of an mp4 as (N, H, W, 3) uint8 (for tests and checks)."""
    import av

    with av.open(str(path)) as container:
        return np.stack([f.to_ndarray(format="rgb24") for f in container.decode(video=0)])
