"""Bad input to the command line: one line naming the problem, exit code 2, no traceback."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

EXE = [sys.executable, "-m", "console.cli"]


def run(*args, timeout=120):
    return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=timeout)


def assert_one_line_error(proc, *words):
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for w in words:
        assert w in lines[0], lines[0]


def test_missing_urdf(tmp_path):
    assert_one_line_error(run("serve", "--urdf", str(tmp_path / "nope.urdf"), "--data", str(tmp_path)),
                          "URDF not found")


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    assert_one_line_error(run("serve", "--urdf", str(bad), "--data", str(tmp_path)), "malformed URDF")


def test_urdf_lacking_required_joints(tmp_path):
    thin = tmp_path / "thin.urdf"
    thin.write_text("<robot name='x'><link name='base_link'/></robot>")
    assert_one_line_error(run("serve", "--urdf", str(thin), "--data", str(tmp_path)), "lacks required joint")


def test_busy_port(tmp_path):
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        port = sock.getsockname()[1]
        assert_one_line_error(run("serve", "--port", str(port), "--data", str(tmp_path)), f"port {port}")


def test_a_short_passcode_is_refused(tmp_path, monkeypatch):
    monkeypatch.delenv("CONSOLE_PASSCODE", raising=False)
    assert_one_line_error(run("serve", "--passcode", "blue-sock-7", "--data", str(tmp_path)),
                          "at least 12 characters")
    monkeypatch.setenv("CONSOLE_PASSCODE", "short")
    assert_one_line_error(run("serve", "--host", "0.0.0.0", "--data", str(tmp_path)), "at least 12 characters")


@pytest.mark.parametrize("args, words", [
    (("evaluate", "--policy", "expert", "--foot-lengths", "5"), ("foot_length_cm",)),
    (("evaluate", "--policy", "expert", "--angles", "120"), ("foot_angle_deg",)),
    (("evaluate", "--policy", "expert", "--backgrounds", "moon"), ("moon",)),
    (("evaluate", "--policy", "missing.pt"), ("missing.pt",)),
])
def test_impossible_evaluation_conditions(args, words):
    assert_one_line_error(run(*args), *words)
