"""Faults the console must survive: each ends with the robot holding, nothing lost, the console serving."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from console.control import intents as I
from console.control.snapshot import Mode
from console.data.episodes import list_episodes, open_episode
from console.errors import UserError
from tests.fixtures.fs import readonly_folder
from tests.integration.conftest import jog


def _tmpfs(folder, size="1m"):
    folder.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True,
                          text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.strip()}")
    return folder


def _umount(folder):
    if subprocess.run(["umount", str(folder)], capture_output=True).returncode != 0:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def test_disk_full_while_recording_stops_the_recording_and_holds(make_loop, tmp_path):
    disk = _tmpfs(tmp_path / "small_disk", "1m")
    try:
        loop = make_loop()
        loop.recorder.data_root = disk
        loop.step()
        loop.post(I.StartRecording(None, I.DemoContext(operator="test"), auto_stop_ticks=0))
        for _ in range(2000):
            jog(loop, (0.0, 0.0, 0.002 if (loop.tick // 40) % 2 else -0.002))
            snap = loop.step()
            if snap.recording.error:
                break
            time.sleep(0.005)
        else:
            pytest.fail("the small disk never filled up")
        for _ in range(3):
            snap = loop.step()
        assert not snap.recording.active and "disk" in snap.recording.error, snap.recording.error
        assert snap.mode == Mode.HOLD, "the robot holds when a recording cannot be written"
        assert list_episodes(disk / "demos").complete == [], "no half-written episode under a final name"
        loop.post(I.ClearFault(None))
        jog(loop, (0.0, 0.0, 0.002))
        assert loop.step().mode == Mode.TELEOP, "the console keeps working after the disk error"
        loop.recorder.wait()  # the abandoned file is closed before its disk goes away
    finally:
        _umount(disk)


def test_read_only_data_folder_refuses_to_record_with_a_message(make_loop, tmp_path):
    with readonly_folder(tmp_path) as folder:
        loop = make_loop()
        loop.recorder.data_root = folder
        loop.step()
        loop.post(I.StartRecording(None))
        snap = loop.step()
        assert not snap.recording.active
        assert "writable" in snap.message or "cannot" in snap.message, snap.message
        assert snap.mode == Mode.HOLD


def test_corrupted_checkpoint_is_refused_and_the_console_keeps_serving(console_factory, tmp_path):
    bad = tmp_path / "broken.pt"
    bad.write_bytes(b"\x80\x04 definitely not a checkpoint")
    with pytest.raises(UserError, match="broken.pt"):
        console_factory(policy=str(bad))
    app = console_factory(policy=None)
    with pytest.raises(UserError, match="broken.pt"):
        app.load_policy(str(bad))
    tick = app.loop.bus.latest().tick
    assert app.loop.bus.wait_newer(tick + 3, timeout=2.0).tick > tick, "the loop still runs"


def _fake_browser(port: int):
    from benchmarks.loop import connect_fake_client

    return connect_fake_client(port)


def test_browser_closing_mid_teleop_holds(console_factory):
    app = console_factory(policy=None)
    browser = _fake_browser(app.port)
    deadline = time.monotonic() + 20
    while app.roles.controller is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    me = app.roles.controller
    deadline = time.monotonic() + 20
    while app.loop.bus.latest().mode != Mode.TELEOP:  # jog until the loop took it (however slow it runs)
        assert time.monotonic() < deadline, app.loop.bus.latest().message
        jog(app.loop, (0.0, 0.0, 0.002), client_id=me)
        time.sleep(0.05)
    # Keep jogging from the controlling client while its browser goes away.
    assert app.loop.bus.latest().mode == Mode.TELEOP
    browser.close()
    deadline = time.monotonic() + 10
    while app.roles.controller == me or app.loop.bus.latest().mode != Mode.HOLD:
        assert time.monotonic() < deadline, "the robot kept teleoperating after its browser closed"
        time.sleep(0.05)
    assert not app.loop.post(I.Jog(me, jog_command(), pattern())).ok, "a departed client's late jog is refused"
    tick = app.loop.bus.latest().tick
    assert app.loop.bus.wait_newer(tick + 5, timeout=10.0).mode == Mode.HOLD


def test_two_browsers_fighting_for_control(console_factory):
    app = console_factory(policy=None)
    browsers = []
    for n in (1, 2):
        browsers.append(_fake_browser(app.port))
        deadline = time.monotonic() + 30
        while len(app.ui.clients) < n:  # the first is admitted before the second connects
            assert time.monotonic() < deadline
            time.sleep(0.05)
    first, second = sorted(app.ui.clients)
    assert app.roles.controller == first
    assert not app.loop.post(I.Jog(second, jog_command(), pattern())).ok, "the observer is refused"
    app.roles.request(second)
    assert not app.roles.grant(second, second), "an observer cannot take control itself"
    assert app.roles.grant(first, second)
    assert app.loop.post(I.Jog(second, jog_command(), pattern())).ok
    assert not app.loop.post(I.Jog(first, jog_command(), pattern())).ok, "the old controller is now refused"
    for browser in browsers:
        browser.close()


def jog_command():
    from console.robot.teleop import JogCommand

    return JogCommand("both", np.array([0.0, 0.0, 0.001]))


def pattern():
    from console.robot.teleop import Pattern

    return Pattern.PARALLEL


CRASHING_CONSOLE = textwrap.dedent("""
    import sys, time
    import numpy as np
    from console.app import AppOptions, ConsoleApp
    from console.control import intents as I
    from console.robot.teleop import JogCommand, Pattern
    app = ConsoleApp(AppOptions(port=0, data=sys.argv[1], policy=None, environment_map=False))
    app.serve()
    for k in range(2):  # two complete demos
        app.loop.post(I.StartRecording(None, I.DemoContext(notes=f"demo {k}"), auto_stop_ticks=15))
        while not app.loop.bus.latest().recording.active:
            time.sleep(0.01)
        while app.loop.bus.latest().recording.active:
            app.loop.post(I.Jog(None, JogCommand("both", np.array([0.0, 0.0, 0.001])), Pattern.PARALLEL))
            time.sleep(0.02)
        while app.loop.bus.latest().recording.last_saved is None or len(app.loop.bus.latest().recording.last_saved) == 0:
            time.sleep(0.01)
        time.sleep(0.3)
    app.loop.post(I.StartRecording(None, I.DemoContext(notes="interrupted"), auto_stop_ticks=0))
    while app.loop.bus.latest().recording.ticks < 20:
        time.sleep(0.02)
    print("RECORDING", flush=True)
    time.sleep(60)
""")


def test_kill_9_during_recording_loses_nothing_earlier(tmp_path, console_factory):
    data = tmp_path / "sessions"
    proc = subprocess.Popen([sys.executable, "-c", CRASHING_CONSOLE, str(data)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        deadline = time.monotonic() + 120
        for line in proc.stdout:
            if "RECORDING" in line:
                break
            assert time.monotonic() < deadline
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    listing = list_episodes(data / "demos")
    assert len(listing.complete) == 2 and len(listing.unfinished) == 1
    for path in listing.complete:
        with open_episode(path) as ep:
            assert ep.num_frames == 15 and ep.meta.notes.startswith("demo")
    app = console_factory(policy=None, data=data)  # starts clean next to the unfinished file
    app.loop.post(I.StartRecording(None, auto_stop_ticks=5))
    deadline = time.monotonic() + 20
    while len(list_episodes(data / "demos").complete) < 3:
        assert time.monotonic() < deadline, app.loop.bus.latest().message
        time.sleep(0.05)
