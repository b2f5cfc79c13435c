"""The sim camera's ray casting in its own process, like a real camera's driver.

Rendering a 192 px frame is ~20 ms of numpy at 20 Hz: inside the console's process it competes for
the GIL with the 20 Hz tick and the policy (measured: the policy's 2 ms step took 13-23 ms and the
tick's p99 rose by a GIL switch interval). Here a spawned process renders each ``SceneFrame`` it
is sent and sends back the image, object ids and depth; the calling thread waits on a pipe, which
holds no GIL. One request at a time, from one thread (the sim's camera thread).
"""

from __future__ import annotations

import multiprocessing as mp
from pathlib import Path

import numpy as np

from console.sim.world import SceneFrame

START_TIMEOUT_S = 60.0  # importing pinocchio and loading the URDF in a fresh interpreter
RENDER_TIMEOUT_S = 10.0


def _serve(conn, urdf_path: str, width: int, height: int) -> None:
    """The child: load the model once, then render every frame it receives until told to stop."""
    from console.robot.model import RobotModel
    from console.sim.render import Renderer
    from console.sim.world import render_frame
    from console.threads import lower_priority

    lower_priority()  # the console's control thread wins the cores
    model = RobotModel.load(urdf_path)
    renderer = Renderer(width, height)
    conn.send("ready")
    while True:
        try:
            frame = conn.recv()
        except EOFError:
            return
        if frame is None:
            return
        try:
            res = render_frame(model, frame, renderer)
            conn.send((res.rgb, res.object_ids, res.depth_m))
        except Exception as err:  # noqa: BLE001 - reported to the caller, the process keeps serving
            conn.send(err)


class CameraProcess:
    """A rendering child process for one camera size; ``render`` blocks the caller, not the GIL."""

    def __init__(self, urdf_path: str | Path, width: int, height: int) -> None:
        ctx = mp.get_context("spawn")  # never fork a process that runs threads
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, str(urdf_path), width, height),
                                 name="sim-camera-render", daemon=True)
        self._proc.start()
        child.close()
        try:
            ready = self._conn.poll(START_TIMEOUT_S) and self._conn.recv() == "ready"
        except EOFError:  # the child died while starting (or was ended with the interpreter)
            ready = False
        if not ready:
            self.close()
            raise RuntimeError("the sim camera process did not start")

    def render(self, frame: SceneFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb (H, W, 3) uint8, object ids (H, W) uint8, metric depth (H, W) float32) of ``frame``."""
        self._conn.send(frame)
        if not self._conn.poll(RENDER_TIMEOUT_S):
            raise TimeoutError(f"the sim camera process gave no frame within {RENDER_TIMEOUT_S:.0f} s")
        out = self._conn.recv()
        if isinstance(out, Exception):
            raise out
        return out

    @property
    def alive(self) -> bool:
        return self._proc.is_alive()

    def close(self, timeout: float = 2.0) -> None:
        try:
            self._conn.send(None)
        except (OSError, ValueError):
            pass
        self._proc.join(timeout)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(timeout)
        self._conn.close()
