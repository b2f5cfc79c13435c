"""``dressing-console baselines setup``: LeRobot in its own virtual environment, ``.venv-lerobot``.

LeRobot needs Python >= 3.12 and its own torch, while the console runs Python 3.11, so it never enters
the main ``.venv``. Setup looks for a Python >= 3.12 on PATH, then under pyenv, makes the venv and pip-
installs ``lerobot[training,diffusion]`` at one exact version. A stamp file written last marks a finished
environment; a venv without it (an interrupted install) is finished by the next setup, never used.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from console.errors import UserError

LEROBOT_VERSION = "0.7.1"
LEROBOT_EXTRAS = ("training", "diffusion")  # training: accelerate (+ dataset); diffusion: diffusers
MIN_PYTHON = (3, 12)
ENV_DIRNAME = ".venv-lerobot"
STAMP_NAME = ".lerobot-installed"
PATH_CANDIDATES = ("python3.12", "python3.13", "python3")  # 3.12 first: the version LeRobot was checked on


def requirement() -> str:
    return f"lerobot[{','.join(LEROBOT_EXTRAS)}]=={LEROBOT_VERSION}"


def default_env_dir() -> Path:
    """``.venv-lerobot`` beside the main ``.venv`` (the checkout root), or $DRESSING_LEROBOT_ENV."""
    override = os.environ.get("DRESSING_LEROBOT_ENV")
    if override:
        return Path(override)
    return Path(__file__).resolve().parents[2] / ENV_DIRNAME


@dataclass(frozen=True)
class LeRobotEnv:
    """A finished environment: its interpreter and its console scripts."""

    root: Path

    @property
    def python(self) -> Path:
        return self.root / "bin" / "python"

    def script(self, name: str) -> Path:
        return self.root / "bin" / name


def python_version(exe: str | Path) -> tuple[int, int] | None:
    """(major, minor) of an interpreter, or None when it does not run."""
    try:
        out = subprocess.run([str(exe), "-c", "import sys; sys.stdout.write('%d %d' % sys.version_info[:2])"],
                             capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    parts = out.stdout.split()
    if out.returncode != 0 or len(parts) != 2 or not all(x.isdigit() for x in parts):
        return None
    return int(parts[0]), int(parts[1])


def pyenv_pythons() -> list[Path]:
    """Interpreters of pyenv's versions ($PYENV_ROOT or ~/.pyenv); find_python takes the first new enough."""
    root = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    if not root.is_dir():
        return []
    found = [d / "bin" / "python" for d in root.iterdir() if (d / "bin" / "python").exists()]
    return sorted(found, key=lambda p: version_key(p.parent.parent.name))


def version_key(name: str) -> tuple[int, ...]:
    """"3.12.1" -> (3, 12, 1); a name that is not a plain version (a virtualenv) sorts last."""
    parts = name.split(".")
    return tuple(int(x) for x in parts) if all(x.isdigit() for x in parts) else (999,)


def find_python(min_version: tuple[int, int] = MIN_PYTHON) -> Path:
    """The first Python >= ``min_version`` on PATH, then under pyenv; a UserError saying what to install."""
    candidates: list[Path] = [Path(p) for name in PATH_CANDIDATES if (p := shutil.which(name))]
    candidates += pyenv_pythons()
    for exe in candidates:
        version = python_version(exe)
        if version is not None and version >= min_version:
            return exe
    want = ".".join(map(str, min_version))
    raise UserError(f"LeRobot needs Python >= {want}, none found on PATH or under pyenv: install one "
                    f"(e.g. `pyenv install 3.12` or your distribution's python{want}) and run setup again")


def installed_env(root: Path | None = None) -> LeRobotEnv:
    """The finished environment, or a UserError telling how to build it."""
    env = LeRobotEnv(root or default_env_dir())
    if not (env.root / STAMP_NAME).is_file() or not env.python.exists():
        raise UserError(f"no LeRobot environment at {env.root}: run `make baselines` "
                        "or `dressing-console baselines setup` first")
    return env


def setup(root: Path | None = None, python: Path | None = None, log=print) -> LeRobotEnv:
    """Build (or finish) the environment; returns it. Idempotent: a stamped env is left as it is."""
    env = LeRobotEnv(root or default_env_dir())
    stamp = env.root / STAMP_NAME
    if stamp.is_file() and stamp.read_text().strip() == requirement():
        log(f"LeRobot environment ready at {env.root} ({requirement()})")
        return env
    base = python or find_python()
    start = time.monotonic()
    if not env.python.exists():
        log(f"creating {env.root} with {base}")
        run_step([str(base), "-m", "venv", str(env.root)])
    stamp.unlink(missing_ok=True)
    log(f"installing {requirement()} (downloads a torch build and its libraries: several GB)")
    run_step([str(env.python), "-m", "pip", "install", "--upgrade", "pip"])
    run_step([str(env.python), "-m", "pip", "install", requirement()])
    stamp.write_text(requirement() + "\n")
    log(f"LeRobot environment ready at {env.root} in {time.monotonic() - start:.0f} s")
    return env


def run_step(cmd: list[str]) -> None:
    """One install step, its output on our terminal; a failure is one line naming the command."""
    rc = subprocess.run(cmd).returncode
    if rc != 0:
        raise UserError(f"LeRobot setup failed (exit {rc}) running: {' '.join(cmd)}")


def run_cli(args) -> int:
    setup(Path(args.env) if getattr(args, "env", None) else None)
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(type("Args", (), {"env": None})()))
