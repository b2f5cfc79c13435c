import pytest

from console.config import load_config
from console.errors import UserError


def test_defaults_and_overrides(tmp_path):
    assert load_config(None).loop.rate_hz == 20.0
    f = tmp_path / "c.toml"
    f.write_text("[safety]\ntactile_limit_n = 30\n[camera]\nwidth = 256\n")
    cfg = load_config(f)
    assert cfg.safety.tactile_limit_n == 30.0 and cfg.camera.width == 256


@pytest.mark.parametrize("text, word", [("[safety]\nbogus = 1\n", "bogus"), ("[loop]\nrate_hz = 'fast'\n", "rate_hz"),
                                        ("not toml ===", "TOML")])
def test_bad_config_is_one_clear_error(tmp_path, text, word):
    f = tmp_path / "c.toml"
    f.write_text(text)
    with pytest.raises(UserError, match=word):
        load_config(f)


def test_missing_config_file(tmp_path):
    with pytest.raises(UserError, match="not found"):
        load_config(tmp_path / "nope.toml")
