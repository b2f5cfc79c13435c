"""The policy-worker protocol: versioned messages with numpy arrays, over a pair of pipes.

Imports only the standard library and numpy, because the worker side runs under any Python (the LeRobot
environment's 3.12 as well as our 3.11). One message on the wire:

    4 bytes   big-endian length of the header
    header    UTF-8 JSON: {"type": ..., ...fields, "arrays": [{"name", "dtype", "shape"}, ...]}
    payload   the arrays' raw C-order bytes, in the header's order (sizes follow from dtype and shape)

Messages (client -> worker, worker answers each with one message):

    hello  {protocol}                     -> hello {protocol, policy, backend, observation, action}
    reset  {}                             -> ok
    step   {seq} + observation arrays     -> action {seq, latency_ms} + q_arm_next (+ keypoints)
    bye    {}                             -> ok, then the worker exits
    any failure in the worker             -> error {message}

``observation`` in the worker's hello maps each array name to the {shape, dtype} it expects (a null
in a shape accepts any size there); ``action`` is the {shape, dtype} of ``q_arm_next``.
"""

from __future__ import annotations

import json
import os
import select
import struct
import time
from dataclasses import dataclass, field

import numpy as np

PROTOCOL_VERSION = 1
HEADER = struct.Struct(">I")
MAX_HEADER_BYTES = 1 << 20
MAX_ARRAY_BYTES = 64 << 20
DTYPES = ("float32", "float64", "uint8", "bool", "int64")  # no object arrays ever cross the pipe
OBSERVATION_KEYS = ("masked_depth", "masks", "rgb", "q_arm", "tau_arm", "tactile")  # PolicyObservation's


class ProtocolError(Exception):
    """The other side broke the protocol, went away, or took longer than allowed."""


class PeerClosed(ProtocolError):
    """The pipe closed: the other process exited (or closed its end)."""


class AnswerTimeout(ProtocolError):
    """No whole message within the time allowed."""


@dataclass(frozen=True)
class Message:
    type: str
    fields: dict = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)


def encode(msg: Message) -> bytes:
    specs, blobs = [], []
    for name, value in msg.arrays.items():
        arr = np.asarray(value)  # tobytes() is C order whatever the layout; 0-d arrays stay 0-d
        if arr.dtype.name not in DTYPES:
            raise ProtocolError(f"array {name!r} has dtype {arr.dtype}, not one of {DTYPES}")
        specs.append({"name": name, "dtype": arr.dtype.name, "shape": list(arr.shape)})
        blobs.append(arr.tobytes())
    header = json.dumps({**msg.fields, "type": msg.type, "arrays": specs}).encode()
    return HEADER.pack(len(header)) + header + b"".join(blobs)


def write_message(fd: int, msg: Message) -> None:
    """Write one whole message to a file descriptor (blocking; a pipe's reader drains it)."""
    data = memoryview(encode(msg))
    try:
        while data:
            n = os.write(fd, data)
            data = data[n:]
    except (BrokenPipeError, OSError) as err:
        raise PeerClosed(f"cannot write to the other process: {err}") from None


def _read_exact(fd: int, n: int, deadline: float | None) -> bytes:
    chunks, got = [], 0
    while got < n:
        if deadline is not None:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not select.select([fd], [], [], remaining)[0]:
                raise AnswerTimeout("no answer in time")
        try:
            chunk = os.read(fd, min(n - got, 1 << 20))
        except OSError as err:
            raise PeerClosed(f"cannot read from the other process: {err}") from None
        if not chunk:
            raise PeerClosed("the other process closed the pipe")
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def read_message(fd: int, timeout_s: float | None = None) -> Message:
    """Read one whole message; ``timeout_s`` bounds the whole read (None: wait for ever)."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    (size,) = HEADER.unpack(_read_exact(fd, HEADER.size, deadline))
    if size > MAX_HEADER_BYTES:
        raise ProtocolError(f"message header of {size} bytes (at most {MAX_HEADER_BYTES})")
    try:
        header = json.loads(_read_exact(fd, size, deadline))
        kind, specs = header.pop("type"), header.pop("arrays")
    except (ValueError, KeyError) as err:
        raise ProtocolError(f"malformed message header: {err}") from None
    arrays = {}
    for spec in specs:
        dtype, shape = spec.get("dtype"), spec.get("shape")
        if dtype not in DTYPES or not isinstance(shape, list) or not all(
                isinstance(d, int) and d >= 0 for d in shape):
            raise ProtocolError(f"bad array spec {spec!r}")
        nbytes = int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize
        if nbytes > MAX_ARRAY_BYTES:
            raise ProtocolError(f"array {spec.get('name')!r} of {nbytes} bytes (at most {MAX_ARRAY_BYTES})")
        arrays[str(spec.get("name"))] = np.frombuffer(_read_exact(fd, nbytes, deadline), dtype).reshape(shape)
    return Message(kind, header, arrays)


def spec_of(shape, dtype: str) -> dict:
    return {"shape": list(shape), "dtype": dtype}


def shape_fits(want: list, got: tuple) -> bool:
    """Does an array shape ``got`` match a declared shape (None entries match any size)?"""
    return len(want) == len(got) and all(w is None or w == g for w, g in zip(want, got, strict=True))
