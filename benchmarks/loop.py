"""The 20 Hz tick as a running console sees it, and abort latency.

Starts the real console (port 0, sim robot on its own clock, the chosen segmenter and depth), and:
1. idle: no client connected, measures the process's CPU (``idle_cpu_percent``, % of one core);
2. connects a websocket client the way a browser does (the UI renders for it), prompts the sock and
   the foot automatically from the sim's object ids, as evaluation does, so the models track;
3. teleop: jogs the hands back and forth, measuring the loop rate, per-tick compute (median, p99,
   and per section) and perception's own rate;
4. autonomy (with ``--policy``, default the shipped checkpoint): starts a run and measures it, when
   perception is fast enough for the loop to accept the start;
5. abort latency: Stop posted -> hold command sent, from the loop's own tick log, while a teleop
   tick may be running ("busy") and with the loop idle between ticks.

``--segmenter sam2 --sam2-model DIR`` / ``--depth dam --dam-model DIR`` measure with those models.
"""

from __future__ import annotations

import multiprocessing
import random
import resource
import tempfile
import time
from collections import Counter

import numpy as np

from console.app import AppOptions, ConsoleApp
from console.control import intents as I
from console.perception.evaluation import interior_point
from console.perception.oracle import oracle_masks
from console.perception.prompts import PromptSet
from console.robot.state import OBJECTS
from console.robot.teleop import JogCommand, Pattern


def _drain_client(port: int, stop) -> None:
    """A minimal viser client: registers with a camera message, then drains what the server sends."""
    import msgspec.msgpack
    import viser
    from viser import _messages
    from websockets.sync.client import connect

    with connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None) as ws:
        msg = _messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(2.0, -1.0, 1.5), image_height=800, image_width=1280,
            fov=1.0, near=0.01, far=100.0, look_at=(0.4, 0.0, 0.7), up_direction=(0.0, 0.0, 1.0))
        ws.send(msgspec.msgpack.encode(msg.as_serializable_dict()))
        while not stop.is_set():
            try:
                ws.recv(timeout=0.2)
            except TimeoutError:
                pass


class FakeBrowser:
    """A websocket client in its own process, as a browser is: decoding what the server sends must
    not take the console's interpreter lock, or the bench measures the client, not the console."""

    def __init__(self, port: int):
        ctx = multiprocessing.get_context("spawn")
        self._stop = ctx.Event()
        self._process = ctx.Process(target=_drain_client, args=(port, self._stop), daemon=True)
        self._process.start()

    def close(self, timeout: float = 5.0) -> None:
        """Disconnect (the browser tab closes) and wait for the process to end."""
        self._stop.set()
        self._process.join(timeout)
        if self._process.is_alive():
            self._process.kill()
            self._process.join(timeout)


def connect_fake_client(port: int) -> FakeBrowser:
    return FakeBrowser(port)


def _cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _wait(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise RuntimeError(f"bench loop: {what} within {timeout:.0f} s")
        time.sleep(0.05)


def prompt_from_truth(app: ConsoleApp) -> None:
    """Click one interior point of the sock and of the foot on the live camera frame (sim truth)."""
    state = app.robot.read()
    ids = state.truth.object_ids if state.truth is not None else None
    if ids is None:
        raise RuntimeError("bench loop: the sim camera delivered no frame to prompt on")
    masks = oracle_masks(ids)
    prompts = PromptSet(ids.shape)
    for k, obj in enumerate(OBJECTS):
        point = interior_point(masks[k])
        if point is not None:
            prompts = prompts.add(obj, *point, positive=True)
    app.set_prompts(None, None, prompts)


def _measure(app: ConsoleApp, seconds: float, jog: bool) -> dict:
    loop = app.loop
    loop.timer.reset_window()
    start_ticks, rates = loop.timer.ticks, []
    t_end, sign = time.monotonic() + seconds, 1.0
    while time.monotonic() < t_end:
        if jog:
            sign = -sign if int(time.monotonic() * 0.5) % 2 else sign
            loop.post(I.Jog(None, JogCommand("both", np.array([0.0, 0.0, 0.002 * sign])), Pattern.PARALLEL))
        rates.append(loop.perception.rate_hz())
        time.sleep(0.05)
    stats = loop.timer.stats()
    ticks = loop.timer.ticks - start_ticks
    log = list(loop.tick_log)
    modes = Counter(record.mode for record in log[max(0, len(log) - ticks):])  # which modes the measured ticks ran in
    return {"stats": stats, "ticks": ticks, "modes": dict(modes), "perception_hz": float(np.median(rates)),
            "perception_frame_ms": loop.bus.latest().perception.latency_ms}


def _stop_latencies(app: ConsoleApp, count: int, busy: bool) -> list[float]:
    loop, latencies = app.loop, []
    rng = random.Random(0)
    for _ in range(count):
        if busy:
            loop.post(I.Jog(None, JogCommand("both", np.array([0.0, 0.0, 0.002])), Pattern.PARALLEL))
        time.sleep(rng.uniform(0.06, 0.12))
        posted = time.monotonic()
        loop.post(I.Stop(None, "bench"))
        deadline = posted + 1.0
        while time.monotonic() < deadline:  # the stop's record is among the last few (cheap to look at)
            hit = next((r for r in (loop.tick_log[-k] for k in range(1, min(4, len(loop.tick_log)) + 1))
                        if r.event == "Stop" and r.t_posted >= posted), None)
            if hit is not None:
                latencies.append((hit.t_command - hit.t_posted) * 1e3)
                break
            time.sleep(0.002)
        if busy:  # back off the hold so the next jog is allowed
            time.sleep(0.05)
    return latencies


def _p(values, q) -> float | None:
    return round(float(np.percentile(values, q)), 3) if len(values) else None


def run(args) -> dict:
    seconds = float(getattr(args, "seconds", 10.0))
    segmenter = getattr(args, "segmenter", None) or "builtin"
    options = dict(policy=getattr(args, "policy", None) or "shipped", segmenter=segmenter,
                   depth=getattr(args, "depth", None) or "sim")
    if getattr(args, "sam2_model", None):
        options["sam2_model"] = args.sam2_model
    if getattr(args, "dam_model", None):
        options["dam_model"] = args.dam_model
    with tempfile.TemporaryDirectory() as tmp:
        app = ConsoleApp(AppOptions(port=0, data=tmp, environment_map=False, **options))
        app.serve(yield_to_control=True)
        browser = None
        try:
            time.sleep(2.0)  # start-up settles
            cpu0, t0 = _cpu_s(), time.monotonic()
            time.sleep(min(seconds, 5.0))
            idle_cpu = 100.0 * (_cpu_s() - cpu0) / (time.monotonic() - t0)
            browser = connect_fake_client(app.port)
            _wait(lambda: app.ui.clients, 60, "the client was not admitted")  # its panels are built
            _wait(lambda: app.loop.bus.latest().perception.rgb is not None, 120, "no camera frame")
            prompt_from_truth(app)
            # Two frames perceived (a real-size SAM2 on a CPU takes seconds each): the rate is measurable.
            _wait(lambda: app.loop.bus.latest().perception.frame_index >= 1, 900, "no second frame perceived")
            teleop = _measure(app, seconds, jog=True)
            realtime = app.loop.realtime
            busy = _stop_latencies(app, 40, busy=True)
            idle = _stop_latencies(app, 40, busy=False)
            autonomy = None
            teleop_trip = app.loop.fault  # the jog pattern can reach the workspace box: reported, acknowledged
            if teleop_trip is not None:
                app.loop.post(I.ClearFault(None))
                _wait(lambda: app.loop.fault is None, 10, "the teleop trip was not acknowledged")
            if app.loop.policy is not None:
                app.loop.post(I.StartAutonomous(None, ticks=int(20 * (seconds + 5))))
                time.sleep(0.5)
                started = app.loop.running is not None or app.loop.bus.latest().mode.value == "HOMING"
                autonomy = _measure(app, seconds, jog=False) if started else None
                last_message = app.loop.bus.latest().message
                app.loop.post(I.Stop(None, "bench done"))
        finally:
            if browser is not None:
                browser.close()
            app.close()
    t = teleop["stats"]
    out = {
        "segmenter": segmenter, "depth": options["depth"],
        "loop_rate_hz": round(t.rate_hz, 3),
        "tick_median_ms": round(t.tick_median_ms, 3),
        "tick_p99_ms": round(t.tick_p99_ms, 3),
        "period_jitter_ms": round(t.period_jitter_ms, 3),
        "overruns": t.overruns,
        "ticks_measured": teleop["ticks"],
        "perception_hz": round(teleop["perception_hz"], 3),
        "perception_frame_ms": round(teleop["perception_frame_ms"], 1),
        "abort_latency_p99_ms": _p(busy, 99),
        "abort_latency_median_ms": _p(busy, 50),
        "abort_latency_idle_p99_ms": _p(idle, 99),
        "idle_cpu_percent": round(idle_cpu, 1),
        "control_thread_realtime": realtime,
        "teleop_trip": None if teleop_trip is None else str(teleop_trip),
        "sections_median_ms": {k: round(v, 3) for k, v in t.sections_median_ms.items()},
        "sections_p99_ms": {k: round(v, 3) for k, v in t.sections_p99_ms.items()},
    }
    if autonomy is not None:
        a = autonomy["stats"]
        out.update({"autonomy_loop_rate_hz": round(a.rate_hz, 3), "autonomy_tick_median_ms": round(a.tick_median_ms, 3),
                    "autonomy_tick_p99_ms": round(a.tick_p99_ms, 3), "autonomy_overruns": a.overruns,
                    "autonomy_perception_hz": round(autonomy["perception_hz"], 2),
                    "autonomy_ticks_by_mode": autonomy["modes"], "autonomy_end": last_message,
                    "autonomy_sections_p99_ms": {k: round(v, 3) for k, v in a.sections_p99_ms.items()}})
    elif app.loop.policy is not None:
        out["autonomy_refused"] = last_message
    return out
