"""Crash-safe episode files and the LeRobot v3 exporter."""
