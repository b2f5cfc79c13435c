"""The console side of the policy worker: a ``Policy`` that asks another process for each action.

It speaks only the protocol (``protocol.py``) and never imports lerobot: ``--policy lerobot:DIR``
starts ``worker.py`` under the LeRobot environment's Python, ``console:CKPT`` under ours. The hello
must declare what the console can give (our observation arrays, a 14-angle action) or the policy is
refused with one line. During a run, a worker that died, answered later than ``step_timeout_s`` (one
tick by default) or answered with the wrong shape raises ``PolicyFailure``: the autonomy mode holds and
latches the fault. A failed worker is stopped and stays failed (a late answer would be out of step).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from console.baselines import protocol as P
from console.errors import UserError
from console.policy.runner import PolicyFailure, PolicyObservation, PolicyOutput

WORKER = Path(__file__).resolve().with_name("worker.py")
ACTION_SHAPE = [14]  # ARM_JOINTS
VECTOR_SHAPES = {"q_arm": [14], "tau_arm": [14], "tactile": [2]}
TICK_S = 0.05


class WorkerPolicy:
    """A checkpoint served by a worker process; ``reset`` / ``step`` as ``PolicyRunner``."""

    def __init__(self, backend: str, checkpoint: str | Path, python: str | Path | None = None, *,
                 step_timeout_s: float = TICK_S, start_timeout_s: float = 300.0, reset_timeout_s: float = 2.0,
                 worker_args: tuple[str, ...] = (), stderr=None, python_script: Path = WORKER):
        self.step_timeout_s, self.reset_timeout_s = step_timeout_s, reset_timeout_s
        self.failure: str | None = None
        self._seq = 0
        self._tick = 0
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])  # the console backend imports our package
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        cmd = [str(python or sys.executable), str(python_script), "--backend", backend, "--checkpoint", str(checkpoint),
               *worker_args]
        try:
            self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=stderr,
                                         env=env, bufsize=0)
        except OSError as err:
            raise UserError(f"cannot start the policy worker {cmd[0]}: {err.strerror}") from None
        self.pid = self.proc.pid
        self.label = f"{backend} policy worker (pid {self.pid})"
        try:
            hello = self._ask(P.Message("hello", {"protocol": P.PROTOCOL_VERSION}), start_timeout_s, "hello")
            self._accept(hello)
        except (P.ProtocolError, UserError) as err:
            self.close()
            if isinstance(err, UserError):
                raise
            raise UserError(f"{self.label} for {checkpoint}: {self._why(err)}") from None
        self.name = str(hello.fields.get("policy", checkpoint))
        self.sha256 = ""  # set by worker_policy: the weights file's hash, for the study log

    # -- the Policy protocol ------------------------------------------------------------------
    def reset(self) -> None:
        """New run: the worker forgets its queues. A failed worker stays failed (the next step says so)."""
        self._tick = 0
        if self.failure is None:
            try:
                self._expect(self._ask(P.Message("reset"), self.reset_timeout_s, "reset"), "ok")
            except (P.ProtocolError, PolicyFailure) as err:
                self._stop(self._why(err))  # not raised here (a mode's enter): the run's first step raises it

    def step(self, obs: PolicyObservation) -> PolicyOutput:
        if self.failure is not None:
            raise PolicyFailure(self.failure)
        t0 = time.perf_counter()
        arrays = {}
        for name, spec in self.observation.items():
            arr = np.asarray(getattr(obs, name))
            arr = arr.astype(spec["dtype"], copy=False) if arr.dtype.kind == np.dtype(spec["dtype"]).kind else arr
            if not P.shape_fits(spec["shape"], arr.shape) or arr.dtype.name != spec["dtype"]:
                self._fail(f"observation {name} is {arr.dtype.name}{list(arr.shape)}, "
                           f"the policy reads {spec['dtype']}{spec['shape']}")
            arrays[name] = arr
        self._seq += 1
        try:
            answer = self._ask(P.Message("step", {"seq": self._seq}, arrays), self.step_timeout_s, "step")
            self._expect(answer, "action")
        except P.ProtocolError as err:
            self._fail(self._why(err))
        if answer.fields.get("seq") != self._seq:
            self._fail(f"answered step {answer.fields.get('seq')} to step {self._seq}")
        q = answer.arrays.get("q_arm_next")
        if q is None or list(q.shape) != ACTION_SHAPE:
            self._fail(f"answered an action of shape {None if q is None else list(q.shape)}, not {ACTION_SHAPE}")
        none = np.zeros((2, 0, 3), np.float32)  # a policy without keypoints shows none
        out = PolicyOutput(np.array(q, np.float32), np.array(answer.arrays.get("keypoints_now", none)),
                           np.array(answer.arrays.get("keypoints_next", none)), self._tick,
                           (time.perf_counter() - t0) * 1e3)
        self._tick += 1
        return out

    # -- the process ----------------------------------------------------------------------------
    def close(self, timeout_s: float = 5.0) -> None:
        """Say bye and wait for the worker; kill it when it does not go."""
        if self.proc.poll() is None and self.failure is None:
            try:
                self._ask(P.Message("bye"), 1.0, "bye")
            except (P.ProtocolError, PolicyFailure):
                pass
        for pipe in (self.proc.stdin, self.proc.stdout):
            if pipe is not None:
                pipe.close()
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()

    def __enter__(self) -> WorkerPolicy:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _ask(self, msg: P.Message, timeout_s: float, what: str) -> P.Message:
        try:
            P.write_message(self.proc.stdin.fileno(), msg)
        except P.PeerClosed:
            raise P.PeerClosed(f"cannot send {what}: the pipe is closed") from None
        try:
            answer = P.read_message(self.proc.stdout.fileno(), timeout_s)
        except P.AnswerTimeout:
            raise P.AnswerTimeout(f"no answer to {what} within {timeout_s * 1e3:.0f} ms") from None
        if answer.type == "error":
            raise P.ProtocolError(f"worker error: {answer.fields.get('message')}")
        return answer

    def _expect(self, answer: P.Message, kind: str) -> None:
        if answer.type != kind:
            raise P.ProtocolError(f"answered {answer.type!r}, expected {kind!r}")

    def _accept(self, hello: P.Message) -> None:
        """Refuse (UserError) a worker whose hello does not fit what the console gives and needs."""
        self._expect(hello, "hello")
        f = hello.fields
        if f.get("protocol") != P.PROTOCOL_VERSION:
            raise UserError(f"{self.label} speaks protocol {f.get('protocol')}, the console {P.PROTOCOL_VERSION}")
        observation, action = f.get("observation") or {}, f.get("action") or {}
        unknown = sorted(set(observation) - set(P.OBSERVATION_KEYS))
        if unknown:
            raise UserError(f"{self.label} wants observation {unknown}, the console gives {list(P.OBSERVATION_KEYS)}")
        for name, shape in VECTOR_SHAPES.items():
            if name in observation and observation[name]["shape"] != shape:
                raise UserError(f"{self.label} reads {name} of shape {observation[name]['shape']}, "
                                f"the robot gives {shape}")
        if action.get("shape") != ACTION_SHAPE:
            raise UserError(f"{self.label} answers actions of shape {action.get('shape')}; the console drives "
                            f"{ACTION_SHAPE[0]} arm joints")
        self.observation = observation

    def _stop(self, why: str) -> str:
        """Stop the worker for good (a late answer would be out of step); the failure, as shown."""
        if self.failure is None:
            self.failure = f"{self.label}: {why}"
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
        return self.failure

    def _fail(self, why: str):
        """Stop the worker and raise the failure (the autonomy mode holds and shows it)."""
        raise PolicyFailure(self._stop(why))

    def _why(self, err: Exception) -> str:
        """The error, plus how the worker exited when it did."""
        code = self.proc.poll()
        if code is None:
            try:
                code = self.proc.wait(0.2)  # a closed pipe: the exit status follows at once
            except subprocess.TimeoutExpired:
                return str(err)
        how = f"was killed by signal {-code}" if code < 0 else f"exited with code {code}"
        return f"the worker {how} ({err})"


def pretrained_folder(path: Path) -> Path:
    """The ``pretrained_model`` folder LeRobot loads, given it or a ``baselines train --out`` folder
    (``checkpoints/last/pretrained_model``); UserError when there is none."""
    for candidate in (path, path / "pretrained_model", path / "checkpoints" / "last" / "pretrained_model"):
        if (candidate / "config.json").is_file() and (candidate / "model.safetensors").is_file():
            return candidate
    raise UserError(f"{path} holds no LeRobot checkpoint (config.json + model.safetensors, or "
                    "checkpoints/last/pretrained_model from `dressing-console baselines train`)")


def worker_policy(spec: str, *, step_timeout_s: float = TICK_S) -> WorkerPolicy:
    """``lerobot:DIR`` (the LeRobot environment's Python) or ``console:CKPT`` (ours) as a worker policy."""
    backend, _, target = spec.partition(":")
    if not target:
        raise UserError(f"policy {spec!r}: give a checkpoint after the colon, e.g. lerobot:outputs/act")
    if backend == "console":
        from console.policy.checkpoint import resolve_checkpoint

        policy = WorkerPolicy("console", target, step_timeout_s=step_timeout_s)
        policy.sha256 = file_sha256(resolve_checkpoint(target))
        return policy
    if backend != "lerobot":
        raise UserError(f"unknown policy worker backend {backend!r} (lerobot or console)")
    from console.baselines.environment import installed_env

    folder = pretrained_folder(Path(target).resolve())  # evaluation workers may start in another folder
    env = installed_env()
    policy = WorkerPolicy("lerobot", folder, env.python, step_timeout_s=step_timeout_s)
    policy.name = spec  # what the console shows and the study log records (the folder says which run)
    policy.sha256 = file_sha256(folder / "model.safetensors")
    return policy


def file_sha256(path: Path) -> str:
    """Hex digest of a weights file, so the study log can tell two checkpoints of one name apart."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
    except OSError as err:
        raise UserError(f"cannot read checkpoint {path}: {err.strerror}") from None
    return digest.hexdigest()
