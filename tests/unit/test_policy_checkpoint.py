"""Checkpoint files: round trip and every way a file can be wrong."""

import numpy as np
import pytest
import torch

from console.errors import UserError
from console.policy import checkpoint as ckmod
from console.policy.checkpoint import FORMAT_VERSION, Checkpoint, load_checkpoint, save_checkpoint
from console.policy.config import PolicyConfig
from console.policy.data import Normalizer
from console.policy.model import PolicyModel
from tests.unit.test_policy_model import TINY, step_input

torch.set_num_threads(1)


def make_checkpoint(cfg=TINY):
    torch.manual_seed(0)
    model = PolicyModel(cfg)
    norm = Normalizer.fit({"angle": np.random.rand(2, 5, 14), "torque": np.random.rand(2, 5, 14),
                           "tactile": np.random.rand(2, 5, 2)})
    summary = {"episodes": ["a.h5", "b.h5"], "count": 2, "conditions": [{"foot_angle_deg": 30.0}, {}]}
    return model, Checkpoint(cfg, norm, model.state_dict(), summary, {"epoch": 3})


def test_round_trip_rebuilds_the_same_model(tmp_path):
    model, ck = make_checkpoint()
    path = save_checkpoint(tmp_path / "models" / "p.pt", ck)
    assert not list(path.parent.glob("*.tmp"))
    back = load_checkpoint(path)
    assert back.config == TINY and back.variant == "full" and back.path == path
    assert back.data_summary == ck.data_summary and back.train_summary == {"epoch": 3}
    assert np.array_equal(back.normalizer.high["torque"], ck.normalizer.high["torque"])
    rebuilt = back.build_model()
    assert not rebuilt.training
    x = step_input(TINY)
    model.eval()
    with torch.no_grad():
        a, b = model.step(x), rebuilt.step(x)
    assert torch.equal(a.angle, b.angle) and torch.equal(a.images, b.images)


def test_truncated_and_garbage_files_are_one_line_errors(tmp_path):
    _, ck = make_checkpoint()
    path = save_checkpoint(tmp_path / "p.pt", ck)
    data = path.read_bytes()
    (tmp_path / "cut.pt").write_bytes(data[: len(data) // 2])
    (tmp_path / "text.pt").write_text("hello")
    for name in ("cut.pt", "text.pt"):
        with pytest.raises(UserError, match="not a readable checkpoint") as err:
            load_checkpoint(tmp_path / name)
        assert "\n" not in str(err.value)
    with pytest.raises(UserError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")


def test_foreign_and_other_version_files_are_refused(tmp_path):
    torch.save({"weights": torch.zeros(3)}, tmp_path / "foreign.pt")
    with pytest.raises(UserError, match="not a policy checkpoint"):
        load_checkpoint(tmp_path / "foreign.pt")
    _, ck = make_checkpoint()
    path = save_checkpoint(tmp_path / "p.pt", ck)
    payload = torch.load(path, weights_only=True)
    payload["format_version"] = FORMAT_VERSION + 1
    torch.save(payload, tmp_path / "future.pt")
    with pytest.raises(UserError, match=f"version {FORMAT_VERSION + 1}"):
        load_checkpoint(tmp_path / "future.pt")
    payload["format_version"] = FORMAT_VERSION
    payload["config"]["keypoints"] = 4  # weights no longer fit
    torch.save(payload, tmp_path / "mismatch.pt")
    with pytest.raises(UserError, match="do not fit"):
        load_checkpoint(tmp_path / "mismatch.pt").build_model()


def test_missing_shipped_checkpoint_says_how_to_train_one(tmp_path, monkeypatch):
    assert ckmod.SHIPPED_CHECKPOINT.parts[-3:] == ("console", "assets", "policy_shipped.pt")
    monkeypatch.setattr(ckmod, "SHIPPED_CHECKPOINT", tmp_path / "policy_shipped.pt")
    with pytest.raises(UserError, match="no shipped checkpoint; train one with"):
        load_checkpoint(ckmod.resolve_checkpoint("shipped"))
    assert ckmod.resolve_checkpoint("x.pt").name == "x.pt"


def test_config_round_trip_refuses_unknown_keys():
    cfg = PolicyConfig(variant="no_dam", channels=(8, 16))
    assert PolicyConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown config keys"):
        PolicyConfig.from_dict({**cfg.to_dict(), "bogus": 1})
    with pytest.raises(ValueError, match="unknown variant"):
        PolicyConfig(variant="nope")
