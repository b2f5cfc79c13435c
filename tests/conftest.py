"""Shared fixtures. Others append fixtures here with small insertions; keep each one cheap and scoped."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def robot_model():
    """Our AIREC RobotModel, loaded once per test session (read-only: tests must not mutate it)."""
    from console.robot.model import RobotModel

    return RobotModel.load()


@pytest.fixture
def console_factory(tmp_path):
    """Start real consoles (sim robot, web server on a free port, no environment map); closed after the test.

    The loop-overrun watchdog is set to 1 s instead of 100 ms: a browser rendering in software next to the
    test on 2 cores can starve the loop that long, and the rule has its own test (test_safety_rules.py).
    For the same reason no perception rate is required to start a run (the 15 Hz rule is tested with a
    fake clock in test_slow_perception.py)."""
    from console.app import AppOptions, ConsoleApp
    from console.config import ConsoleConfig
    from console.control.safety import SafetyConfig

    apps = []

    def start(**overrides):
        opts = dict(host="127.0.0.1", port=0, data=tmp_path / "sessions", policy=None, environment_map=False,
                    config=ConsoleConfig(safety=SafetyConfig(overrun_ticks=20.0, min_perception_hz=0.0)))
        opts.update(overrides)
        app = ConsoleApp(AppOptions(**opts))
        app.serve()
        apps.append(app)
        return app

    yield start
    for app in apps:
        app.close()
