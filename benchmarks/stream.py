"""The live camera feed: how many thumbnail frames reach a browser, and what one frame costs to make.

Starts the real console (port 0, sim robot, ``oracle`` masks so the overlay has something to draw)
and connects a websocket viewer that decodes what the server sends, the way a browser does. Over
``--seconds`` it counts the camera-thumbnail updates that actually arrive (viser drops an unsent
frame when a newer one replaces it, so this is the delivered rate, not the rendered one) and the
3D camera-plane updates. Then it times, on the latest snapshot, the overlay composition
(console/ui/overlay.py ``compose``) and the JPEG encode of the thumbnail at the console's size.
"""

from __future__ import annotations

import tempfile
import threading
import time
from collections.abc import Callable

import numpy as np

from console.app import AppOptions, ConsoleApp
from console.control import intents as I
from console.robot.teleop import JogCommand, Pattern

THUMB_JPEG_QUALITY = 75  # console/ui/camera.py PromptPanel.thumb


def decode_batch(data: bytes) -> tuple[list[dict], list[int]]:
    """One server -> client websocket frame of viser 1.1.1 -> (messages, binary buffer sizes).

    Layout (viser/infra/_infra.py ``_message_producer``): uint64 LE msgpack size, uint64 LE
    compressed size, zstd(msgpack {messages, timestampSec, binaryBufferLengths}), aligned buffers.
    """
    import msgspec.msgpack
    import zstandard

    size = int.from_bytes(data[0:8], "little")
    compressed = int.from_bytes(data[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(data[16:16 + compressed], max_output_size=size)
    payload = msgspec.msgpack.decode(inner)
    return list(payload["messages"]), list(payload.get("binaryBufferLengths", ()))


def payload_bytes(value, buffer_lengths: list[int]) -> int:
    """Size of a binary field: inline bytes, or a placeholder naming one of the appended buffers."""
    if isinstance(value, bytes | bytearray | memoryview):
        return len(value)
    if isinstance(value, dict) and "__binary_index" in value:
        return int(buffer_lengths[value["__binary_index"]])
    return 0


class ViewerClient:
    """A minimal viser browser: registers with a camera message, sends GUI messages, decodes batches.

    ``on_message(message_dict, buffer_lengths, t_monotonic)`` runs on the receiving thread for every
    message that arrives.
    """

    def __init__(self, port: int, on_message: Callable[[dict, list[int], float], None] | None = None):
        import msgspec.msgpack
        import viser
        from viser import _messages
        from websockets.sync.client import connect

        self._encode = msgspec.msgpack.encode
        self.on_message = on_message
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
        self.send(_messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(2.0, -1.0, 1.5), image_height=800, image_width=1280,
            fov=1.0, near=0.01, far=100.0, look_at=(0.4, 0.0, 0.7), up_direction=(0.0, 0.0, 1.0)))
        self._halt = threading.Event()
        self._thread = threading.Thread(target=self._drain, name="viewer-client", daemon=True)
        self._thread.start()

    def send(self, message) -> None:
        self.ws.send(self._encode(message.as_serializable_dict()))

    def _drain(self) -> None:
        while not self._halt.is_set():
            try:
                data = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:  # the server went away
                return
            if self.on_message is None or not isinstance(data, bytes):
                continue
            t = time.monotonic()
            messages, lengths = decode_batch(data)
            for m in messages:
                self.on_message(m, lengths, t)

    def close(self) -> None:
        self._halt.set()
        self._thread.join(2.0)
        self.ws.close()


class _FrameCounter:
    """Counts thumbnail updates for one GUI image and camera-plane updates, from ``start()`` on."""

    def __init__(self) -> None:
        self.thumb_uuid: str | None = None
        self.counting = False
        self.thumb: list[tuple[float, int]] = []  # (arrival, bytes)
        self.plane = 0
        self.lock = threading.Lock()

    def __call__(self, m: dict, lengths: list[int], t: float) -> None:
        if not self.counting:
            return
        kind, updates = m.get("type"), m.get("updates") or {}
        if kind == "GuiUpdateMessage" and m.get("uuid") == self.thumb_uuid and "_data" in updates:
            with self.lock:
                self.thumb.append((t, payload_bytes(updates["_data"], lengths)))
        elif kind == "SceneNodeUpdateMessage" and m.get("name") == "/camera/image" and "_data" in updates:
            with self.lock:
                self.plane += 1


def _wait(predicate, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise RuntimeError("the console did not register the benchmark's viewer")
        time.sleep(0.02)


def _time_encoding(snap, repeats: int) -> dict:
    import cv2

    from console.ui.camera import compose_for
    from console.ui.overlay import OverlayOptions

    options = OverlayOptions()  # what a new client sees: RGB + both masks, prompts, keypoints, 2x
    compose_ms, total_ms, sizes = [], [], []
    image = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        image = compose_for(options, snap)
        t1 = time.perf_counter()
        # What viser does for a JPEG GuiImage (viser/_image_encoding.py): RGB -> BGR, cv2.imencode.
        ok, jpeg = cv2.imencode(".jpeg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR),
                                [int(cv2.IMWRITE_JPEG_QUALITY), THUMB_JPEG_QUALITY])
        t2 = time.perf_counter()
        assert ok
        compose_ms.append((t1 - t0) * 1e3)
        total_ms.append((t2 - t0) * 1e3)
        sizes.append(len(jpeg))
    return {"compose_ms": float(np.median(compose_ms)), "encode_ms": float(np.median(total_ms)),
            "encode_p99_ms": float(np.percentile(total_ms, 99)), "jpeg_bytes": float(np.median(sizes)),
            "shape": image.shape}


def run(args) -> dict:
    seconds = float(getattr(args, "seconds", 10.0))
    counter = _FrameCounter()
    with tempfile.TemporaryDirectory() as tmp:
        app = ConsoleApp(AppOptions(port=0, data=tmp, policy=None, environment_map=False, segmenter="oracle"))
        app.serve()
        viewer = None
        try:
            before = set(app.server.get_clients())
            viewer = ViewerClient(app.port, counter)
            _wait(lambda: set(app.ui.clients) - before, 30.0)
            cid = max(set(app.ui.clients) - before)
            counter.thumb_uuid = app.ui.clients[cid].prompt.thumb._impl.uuid
            _wait(lambda: (s := app.loop.bus.latest()) is not None and s.perception.masks is not None, 30.0)
            time.sleep(1.0)  # the first frames and the scene replay are through
            counter.counting = True
            t_start = time.monotonic()
            sign = 1.0
            while time.monotonic() - t_start < seconds:  # keep the arms (and so the image) moving
                sign = -1.0 if int((time.monotonic() - t_start) * 0.5) % 2 else 1.0
                app.loop.post(I.Jog(None, JogCommand("both", np.array([0.0, 0.0, 0.002 * sign])), Pattern.PARALLEL))
                time.sleep(0.05)
            counter.counting = False
            elapsed = time.monotonic() - t_start
            snap = app.loop.bus.latest()
            timing = _time_encoding(snap, repeats=200)
            publish_hz = app.config.ui.publish_hz
        finally:
            if viewer is not None:
                viewer.close()
            app.close()
    with counter.lock:
        frames = list(counter.thumb)
        plane = counter.plane
    gaps = np.diff([t for t, _ in frames]) * 1e3 if len(frames) > 2 else np.array([np.nan])
    h, w = timing["shape"][:2]
    return {
        "frames_sent_hz": round(len(frames) / elapsed, 3),
        "publish_hz": publish_hz,
        "frame_gap_p99_ms": round(float(np.percentile(gaps, 99)), 3),
        "plane_frames_hz": round(plane / elapsed, 3),
        "encode_ms": round(timing["encode_ms"], 3),
        "encode_p99_ms": round(timing["encode_p99_ms"], 3),
        "compose_ms": round(timing["compose_ms"], 3),
        "bytes_per_frame": round(float(np.median([b for _, b in frames])), 1) if frames else None,
        "jpeg_bytes_offline": round(timing["jpeg_bytes"], 1),
        "thumb_width_px": int(w),
        "thumb_height_px": int(h),
        "seconds_measured": round(elapsed, 3),
    }
