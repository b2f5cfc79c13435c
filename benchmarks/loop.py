"""Control-loop timing with the sim robot and a connected UI client, and abort latency.

Starts the real console (port 0, sim robot, builtin perception), connects a websocket client the
way a browser does so the UI renders, jogs the hands, and measures:
- achieved loop rate and per-tick compute (median, p99);
- abort latency: Stop posted -> hold command sent, read from the loop's own tick log, both while
  a teleop tick may be running ("busy") and with the loop idle between ticks.
"""

from __future__ import annotations

import random
import tempfile
import threading
import time

import numpy as np

from console.app import AppOptions, ConsoleApp
from console.control import intents as I
from console.robot.teleop import JogCommand, Pattern


def connect_fake_client(port: int, stop: threading.Event) -> threading.Thread:
    """A minimal viser client: registers with a camera message, then drains what the server sends."""
    import msgspec.msgpack
    import viser
    from viser import _messages
    from websockets.sync.client import connect

    def run() -> None:
        with connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"],
                     max_size=None) as ws:
            msg = _messages.ViewerCameraMessage(
                wxyz=(1.0, 0.0, 0.0, 0.0), position=(2.0, -1.0, 1.5), image_height=800, image_width=1280,
                fov=1.0, near=0.01, far=100.0, look_at=(0.4, 0.0, 0.7), up_direction=(0.0, 0.0, 1.0))
            ws.send(msgspec.msgpack.encode(msg.as_serializable_dict()))
            while not stop.is_set():
                try:
                    ws.recv(timeout=0.2)
                except TimeoutError:
                    pass

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def _stop_latencies(app: ConsoleApp, count: int, busy: bool) -> list[float]:
    loop, latencies = app.loop, []
    rng = random.Random(0)
    for _ in range(count):
        if busy:
            loop.post(I.Jog(None, JogCommand("both", np.array([0.0, 0.0, 0.002])), Pattern.PARALLEL))
        time.sleep(rng.uniform(0.06, 0.12))
        n = len(loop.tick_log)
        loop.post(I.Stop(None, "bench"))
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            hits = [r for r in list(loop.tick_log)[n:] if r.event == "Stop"]
            if hits:
                latencies.append((hits[0].t_command - hits[0].t_posted) * 1e3)
                break
            time.sleep(0.002)
        if busy:  # back off the hold so the next jog is allowed
            time.sleep(0.05)
    return latencies


def run(args) -> dict:
    seconds = float(getattr(args, "seconds", 10.0))
    with tempfile.TemporaryDirectory() as tmp:
        app = ConsoleApp(AppOptions(port=0, data=tmp, policy=None, environment_map=False))
        app.serve(yield_to_control=True)
        stop = threading.Event()
        connect_fake_client(app.port, stop)
        try:
            deadline = time.monotonic() + 30
            while not app.ui.clients and time.monotonic() < deadline:  # the client registers, its panels
                time.sleep(0.05)  # are built (a second of heavy work), then the UI renders for it
            time.sleep(1.0)
            app.loop.timer.reset_window()  # measure the running console, not its start-up
            # Jog back and forth for the measurement window.
            t_end = time.monotonic() + seconds
            start_ticks = app.loop.timer.ticks
            sign = 1.0
            while time.monotonic() < t_end:
                sign = -sign if int(time.monotonic() * 0.5) % 2 else sign
                app.loop.post(I.Jog(None, JogCommand("both", np.array([0.0, 0.0, 0.002 * sign])), Pattern.PARALLEL))
                time.sleep(0.05)
            stats = app.loop.timer.stats()
            ticks = app.loop.timer.ticks - start_ticks
            busy = _stop_latencies(app, 40, busy=True)
            idle = _stop_latencies(app, 40, busy=False)
        finally:
            stop.set()
            app.close()
    return {
        "loop_rate_hz": round(stats.rate_hz, 3),
        "tick_median_ms": round(stats.tick_median_ms, 3),
        "tick_p99_ms": round(stats.tick_p99_ms, 3),
        "period_jitter_ms": round(stats.period_jitter_ms, 3),
        "overruns": stats.overruns,
        "ticks_measured": ticks,
        "abort_latency_p99_ms": round(float(np.percentile(busy, 99)), 3) if busy else None,
        "abort_latency_median_ms": round(float(np.median(busy)), 3) if busy else None,
        "abort_latency_idle_p99_ms": round(float(np.percentile(idle, 99)), 3) if idle else None,
        "sections_median_ms": {k: round(v, 3) for k, v in stats.sections_median_ms.items()},
    }
