"""``dressing-console demos`` writes complete expert episode files."""

from __future__ import annotations

import h5py
import numpy as np

from console.cli import main
from console.robot.state import Phase


def test_demos_cli_writes_episodes(tmp_path, capsys):
    out = tmp_path / "demos"
    assert main(["demos", "--count", "2", "--out", str(out), "--image-size", "64", "--ticks", "40"]) == 0
    files = sorted(out.glob("*.h5"))
    assert len(files) == 2 and "demo 2/2" in capsys.readouterr().out
    with h5py.File(files[1]) as f:
        g = f["frames"]
        assert g["rgb"].shape == (40, 48, 64, 3) and g["masks"].shape == (40, 2, 48, 64)
        assert g["q"].shape == (40, 14) and g["tactile"].shape == (40, 2)
        depth = g["depth"][:]
        assert depth.min() >= 0.0 and depth.max() <= 1.0 and depth.max() > 0.9
        assert g["masks"][:, 1].any() and g["masks"][:, 0].any()  # foot and sock both visible
        assert set(np.unique(g["phase"][:])) == {int(Phase.APPROACH)}  # 40 ticks: still approaching
        assert np.allclose(np.diff(g["t"][:]), 0.05)


def test_demos_cli_rejects_bad_size(tmp_path, capsys):
    assert main(["demos", "--count", "1", "--out", str(tmp_path / "d"), "--image-size", "20"]) == 2
    assert "width" in capsys.readouterr().err
