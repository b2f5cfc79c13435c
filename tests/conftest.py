"""Shared fixtures. Others append fixtures here with small insertions; keep each one cheap and scoped."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def robot_model():
    """Our AIREC RobotModel, loaded once per test session (read-only: tests must not mutate it)."""
    from console.robot.model import RobotModel

    return RobotModel.load()
