"""The viser operator console: one module per panel. Posts intents, reads snapshots, never the robot."""
