"""``serve`` beyond localhost without a passcode generates one and prints it with the URL (issue 15)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.security.wire import RawClient

ROOT = Path(__file__).resolve().parents[2]


def test_a_console_served_beyond_localhost_gets_a_random_passcode(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("CONSOLE_PASSCODE", "_VISER_PORT_OVERRIDE")}
    proc = subprocess.Popen([sys.executable, "-m", "console.cli", "serve", "--host", "0.0.0.0", "--port", "0",
                             "--data", str(tmp_path / "sessions")], cwd=ROOT, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        lines: list[str] = []
        deadline = time.monotonic() + 120
        while not any(line.startswith("Passcode") for line in lines):
            assert time.monotonic() < deadline and proc.poll() is None, (lines, proc.poll())
            lines.append(proc.stdout.readline().strip())
        url = next(line for line in lines if line.startswith("Dressing console on http://0.0.0.0:"))
        port = int(re.search(r":(\d+)", url.split("http://")[1]).group(1))
        passcode = lines[-1].rsplit(": ", 1)[1]
        assert len(passcode) >= 12 and re.fullmatch(r"[A-Za-z0-9_-]+", passcode), lines

        stranger = RawClient(port)  # without the passcode: the prompt and nothing else
        stranger.announce()
        stranger.enter("not-the-generated-one")
        operator = RawClient(port, keep={"GuiButtonMessage", "GuiTextMessage"})
        operator.announce()
        operator.enter(passcode)
        operator.wait(lambda c: c.widget("GuiButtonMessage", "STOP"), timeout=60, what="the console after the passcode")
        time.sleep(0.5)
        assert stranger.labels() <= {"Passcode", "Enter"}
        stranger.close()
        operator.close()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    assert "wrong passcode from 127.0.0.1" in err, err[-2000:]  # each failure is logged with its address
