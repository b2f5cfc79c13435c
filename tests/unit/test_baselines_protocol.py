"""The worker protocol's framing over real pipes: arrays come back as they went, bad frames are refused."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from console.baselines import protocol as P


@pytest.fixture
def pipe():
    r, w = os.pipe()
    yield r, w
    for fd in (r, w):
        try:
            os.close(fd)
        except OSError:
            pass


def test_messages_with_arrays_of_every_allowed_dtype_round_trip(pipe):
    r, w = pipe
    rng = np.random.default_rng(0)
    arrays = {"f32": rng.random((2, 3, 4), dtype=np.float32), "f64": rng.random(5), "u8": rng.integers(
        0, 255, (6, 7, 3), dtype=np.uint8), "b": rng.random((2, 2)) > 0.5, "i64": np.arange(3, dtype=np.int64),
        "empty": np.zeros((2, 0, 3), np.float32), "scalar": np.float32(1.5) * np.ones((), np.float32)}
    P.write_message(w, P.Message("step", {"seq": 7, "note": "x"}, arrays))
    got = P.read_message(r, timeout_s=5)
    assert got.type == "step" and got.fields == {"seq": 7, "note": "x"}
    assert list(got.arrays) == list(arrays)
    for name, want in arrays.items():
        assert got.arrays[name].dtype == want.dtype and got.arrays[name].shape == want.shape
        np.testing.assert_array_equal(got.arrays[name], want)
    non_contiguous = np.arange(12, dtype=np.float32).reshape(3, 4).T  # sent in C order, read back equal
    P.write_message(w, P.Message("action", {}, {"q": non_contiguous}))
    np.testing.assert_array_equal(P.read_message(r, 5).arrays["q"], non_contiguous)


def test_no_answer_in_time_and_a_closed_pipe_are_told_apart(pipe):
    r, w = pipe
    with pytest.raises(P.AnswerTimeout):
        P.read_message(r, timeout_s=0.05)
    os.write(w, P.HEADER.pack(100) + b"{")  # half a message, then the writer goes away
    os.close(w)
    with pytest.raises(P.PeerClosed):
        P.read_message(r, timeout_s=5)


def test_object_arrays_never_cross_and_bad_frames_are_refused(pipe):
    r, w = pipe
    with pytest.raises(P.ProtocolError, match="dtype object"):
        P.encode(P.Message("step", {}, {"x": np.array([{"a": 1}], dtype=object)}))
    header = json.dumps({"type": "step", "arrays": [{"name": "x", "dtype": "object", "shape": [1]}]}).encode()
    os.write(w, P.HEADER.pack(len(header)) + header)
    with pytest.raises(P.ProtocolError, match="bad array spec"):
        P.read_message(r, 5)
    os.write(w, P.HEADER.pack(P.MAX_HEADER_BYTES + 1))
    with pytest.raises(P.ProtocolError, match="message header of"):
        P.read_message(r, 5)
    r2, w2 = os.pipe()
    try:
        huge = json.dumps({"type": "step", "arrays": [{"name": "x", "dtype": "float64", "shape": [1 << 30]}]})
        os.write(w2, P.HEADER.pack(len(huge)) + huge.encode())
        with pytest.raises(P.ProtocolError, match="bytes \\(at most"):
            P.read_message(r2, 5)
        os.write(w2, P.HEADER.pack(3) + b"{x]")
        with pytest.raises(P.ProtocolError, match="malformed message header"):
            P.read_message(r2, 5)
    finally:
        os.close(r2)
        os.close(w2)


def test_declared_shapes_match_any_size_where_they_say_none():
    assert P.shape_fits([2, None, None], (2, 48, 64))
    assert not P.shape_fits([2, None, None], (3, 48, 64))
    assert not P.shape_fits([14], (7,)) and not P.shape_fits([14], (14, 1))
