"""Finding a Python for LeRobot and the finished-environment check, with stand-in interpreters.

The interpreters are small executable scripts (real processes) that answer the version probe the way
a Python of that version does; nothing is installed and nothing is downloaded.
"""

from __future__ import annotations

import os
import stat
import sys

import pytest

from console.baselines import environment as E
from console.cli import main
from console.errors import UserError


def fake_python(path, major, minor):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"#!/bin/sh\nprintf '{major} {minor}'\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path


@pytest.fixture
def machine(tmp_path, monkeypatch):
    """An empty PATH and pyenv root the test fills in."""
    bin_dir, pyenv = tmp_path / "bin", tmp_path / "pyenv"
    bin_dir.mkdir()
    monkeypatch.setenv("PATH", str(bin_dir))
    monkeypatch.setenv("PYENV_ROOT", str(pyenv))
    return bin_dir, pyenv


def test_no_python_new_enough_says_what_to_install(machine):
    bin_dir, pyenv = machine
    fake_python(bin_dir / "python3", 3, 11)
    fake_python(pyenv / "versions" / "3.10.13" / "bin" / "python", 3, 10)
    with pytest.raises(UserError) as err:
        E.find_python()
    assert "\n" not in str(err.value)
    assert "LeRobot needs Python >= 3.12, none found on PATH or under pyenv: install one" in str(err.value)


def test_a_python_on_path_comes_first_then_pyenv_by_version(machine):
    bin_dir, pyenv = machine
    fake_python(bin_dir / "python3", 3, 11)
    for name, minor in (("3.9.18", 9), ("3.13.0", 13), ("3.12.1", 12)):
        fake_python(pyenv / "versions" / name / "bin" / "python", 3, minor)
    assert E.find_python() == pyenv / "versions" / "3.12.1" / "bin" / "python"  # the lowest that is new enough
    fake_python(bin_dir / "python3.12", 3, 12)
    assert E.find_python() == bin_dir / "python3.12"


def test_an_interpreter_that_does_not_answer_the_probe_is_skipped(machine, tmp_path):
    bin_dir, _ = machine
    broken = bin_dir / "python3.12"
    broken.write_text("#!/bin/sh\necho 'Python 2.7 here' ; exit 0\n")
    broken.chmod(0o755)
    assert E.python_version(broken) is None
    assert E.python_version(sys.executable) == sys.version_info[:2]
    with pytest.raises(UserError, match="none found"):
        E.find_python()


def test_only_a_stamped_environment_is_used_and_setup_leaves_it_as_it_is(tmp_path):
    root = tmp_path / ".venv-lerobot"
    with pytest.raises(UserError, match="no LeRobot environment at .*: run `make baselines`"):
        E.installed_env(root)
    fake_python(root / "bin" / "python", 3, 12)
    with pytest.raises(UserError):  # an interrupted install (no stamp) is not an environment
        E.installed_env(root)
    (root / E.STAMP_NAME).write_text(E.requirement() + "\n")
    assert E.installed_env(root).python == root / "bin" / "python"
    lines = []
    assert E.setup(root, log=lines.append).root == root  # nothing to do, nothing run
    assert lines == [f"LeRobot environment ready at {root} ({E.requirement()})"]
    assert E.requirement() == "lerobot[training,diffusion]==0.7.1"


def test_the_cli_gives_one_line_for_bad_demos_and_a_missing_environment(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("DRESSING_LEROBOT_ENV", str(tmp_path / "absent"))
    assert main(["baselines", "train", "act", "--demos", str(tmp_path / "nope"), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip() == f"dressing-console baselines: error: demos folder {tmp_path / 'nope'} does not exist"
    (tmp_path / "empty").mkdir()
    assert main(["baselines", "train", "diffusion", "--demos", str(tmp_path / "empty"), "--out", str(tmp_path / "o")]) == 2
    assert "no finished episodes in" in capsys.readouterr().err
    from tests.fixtures.synthetic import write_episode

    write_episode(tmp_path / "demos" / "demo_0.h5", 5)
    assert main(["baselines", "train", "act", "--demos", str(tmp_path / "demos"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no LeRobot environment at" in err, err
    assert not (tmp_path / "o").exists() and not [p for p in os.listdir(tmp_path) if p.startswith(".o")]
