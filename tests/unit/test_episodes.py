"""Episode files: round trip, crash-safe commit, listing, soft delete, and every bad input a UserError."""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np
import pytest

from console.data.episodes import (
    FIELDS,
    AsyncEpisodeWriter,
    EpisodeWriter,
    episode_summary,
    list_episodes,
    open_episode,
    partial_path,
    soft_delete,
)
from console.errors import UserError
from tests.fixtures.fs import file_size_limit, readonly_folder
from tests.fixtures.synthetic import make_frame, make_meta, write_episode


def assert_frames_equal(a, b):
    for name in FIELDS:
        va, vb = getattr(a, name), getattr(b, name)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype or name == "masks", name
            np.testing.assert_array_equal(va, vb, err_msg=name)
        else:
            assert va == vb, name


def test_round_trip_every_field_and_meta(tmp_path):
    path = tmp_path / "demos" / "demo_1.h5"
    meta = make_meta(foot_angle_deg=40.0, operator="op1", prompts={"sock": [[3, 4, 1]]})
    frames = [make_frame(i) for i in range(12)]
    with EpisodeWriter(path, meta) as wr:
        assert wr.partial.exists() and not path.exists()
        for f in frames:
            wr.append(f)
        wr.meta.outcome["dress_success"] = True  # edited before close, stored by close
    assert path.exists() and not partial_path(path).exists()
    with open_episode(path) as ep:
        assert ep.num_frames == 12
        assert ep.meta == dataclasses.replace(meta, outcome={"dress_success": True})
        for i in (0, 5, 11):
            assert_frames_equal(ep.frame(i), frames[i])
        assert_frames_equal(ep.frame(-1), frames[-1])
        np.testing.assert_array_equal(ep.array("q"), np.stack([f.q for f in frames]))
        np.testing.assert_array_equal(ep.array("tactile", 3, 6), np.stack([f.tactile for f in frames[3:6]]))
        assert ep.array("masks").dtype == np.bool_
        assert list(ep.array("mode")) == [f.mode for f in frames]
        with pytest.raises(UserError, match="no frame 12"):
            ep.frame(12)
        with pytest.raises(UserError, match="unknown episode field 'nope'"):
            ep.array("nope")
    s = episode_summary(path)
    assert (s.num_frames, s.image_shape) == (12, (24, 32))
    assert s.duration_s == pytest.approx(0.05 * 11)
    assert s.meta.operator == "op1"


def test_async_writer_writes_the_same_file(tmp_path):
    frames = [make_frame(i, seed=3) for i in range(15)]
    wr = AsyncEpisodeWriter(tmp_path / "a.h5", make_meta(), max_queue=32)
    for f in frames:
        wr.append(f)
    assert wr.num_frames == 15
    path = wr.close()
    with open_episode(path) as ep:
        assert ep.num_frames == 15
        for i in (0, 14):
            assert_frames_equal(ep.frame(i), frames[i])


def test_async_writer_reports_a_full_queue_and_never_blocks(tmp_path):
    wr = AsyncEpisodeWriter(tmp_path / "slow.h5", make_meta(), max_queue=1)
    # Holding HDF5's global lock stalls the writer thread: the queue must fill and append must raise.
    with h5py._objects.phil, pytest.raises(UserError, match="fell 1 frames behind"):
        for i in range(5):
            wr.append(make_frame(i))
    with pytest.raises(UserError, match="fell 1 frames behind"):
        wr.append(make_frame(9))
    with pytest.raises(UserError, match="fell 1 frames behind"):
        wr.close()
    assert not (tmp_path / "slow.h5").exists()
    assert list_episodes(tmp_path).unfinished == [partial_path(tmp_path / "slow.h5")]


def test_exception_in_with_keeps_the_partial_and_discard_removes_it(tmp_path):
    path = tmp_path / "x.h5"
    with pytest.raises(RuntimeError), EpisodeWriter(path, make_meta()) as wr:
        wr.append(make_frame(0))
        raise RuntimeError("loop died")
    assert not path.exists() and partial_path(path).exists()
    listing = list_episodes(tmp_path)
    assert listing.complete == [] and listing.unfinished == [partial_path(path)]
    with open_episode(partial_path(path), allow_unfinished=True) as ep:
        assert ep.num_frames == 1 and not ep.completed
    with pytest.raises(UserError, match="unfinished"):
        open_episode(partial_path(path))

    wr = EpisodeWriter(tmp_path / "y.h5", make_meta())
    wr.append(make_frame(0))
    wr.discard()
    assert list(tmp_path.glob("*y*")) == [] and list(tmp_path.glob(".y*")) == []


def test_bad_frames_and_names_are_user_errors(tmp_path):
    write_episode(tmp_path / "done.h5", 2)
    with pytest.raises(UserError, match="already exists"):
        EpisodeWriter(tmp_path / "done.h5", make_meta())
    with pytest.raises(UserError, match=r"must end in \.h5"):
        EpisodeWriter(tmp_path / "x.hdf", make_meta())
    wr = EpisodeWriter(tmp_path / "shape.h5", make_meta())
    wr.append(make_frame(0))
    with pytest.raises(UserError, match=r"rgb has shape \(48, 64, 3\)"):
        wr.append(make_frame(1, h=48, w=64))
    with pytest.raises(UserError, match="takes an EpisodeFrame"):
        wr.append({"t": 0})
    assert wr.close() == tmp_path / "shape.h5"  # the bad frames were refused, the good one kept
    empty = EpisodeWriter(tmp_path / "empty.h5", make_meta())
    with pytest.raises(UserError, match="no frames"):
        empty.close()
    assert not (tmp_path / "empty.h5").exists()
    with open_episode(tmp_path / "shape.h5") as ep:
        assert ep.num_frames == 1


def test_read_only_folder_is_a_user_error_and_creates_nothing(tmp_path):
    with readonly_folder(tmp_path) as ro:
        with pytest.raises(UserError, match="not writable") as err:
            EpisodeWriter(ro / "d.h5", make_meta())
        assert "\n" not in str(err.value)
        assert list(ro.iterdir()) == []


def test_disk_full_stops_the_recording_without_a_final_file(tmp_path):
    before = write_episode(tmp_path / "before.h5", 3)
    before_bytes = before.read_bytes()
    rng = np.random.default_rng(0)
    wr = EpisodeWriter(tmp_path / "big.h5", make_meta())
    with file_size_limit(3_000_000), pytest.raises(UserError, match="stopped at frame") as err:
        for i in range(200):  # incompressible 256x192 frames: ~150 kB each
            f = make_frame(i, h=192, w=256)
            wr.append(dataclasses.replace(f, rgb=rng.integers(0, 255, f.rgb.shape, dtype=np.uint8)))
    assert "\n" not in str(err.value)
    with pytest.raises(UserError, match="was not saved"):
        wr.close()
    assert not (tmp_path / "big.h5").exists()
    assert before.read_bytes() == before_bytes
    listing = list_episodes(tmp_path)
    assert listing.complete == [before] and listing.unfinished == [partial_path(tmp_path / "big.h5")]


def test_corrupted_files_are_reported_by_name(tmp_path):
    good = write_episode(tmp_path / "good.h5", 3)
    (tmp_path / "garbage.h5").write_bytes(b"not an hdf5 file at all")
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(good.read_bytes()[:2000])
    with h5py.File(tmp_path / "foreign.h5", "w") as h5:
        h5["x"] = np.arange(3)
    for name in ("garbage.h5", "truncated.h5"):
        with pytest.raises(UserError, match=f"{name} is corrupted"):
            open_episode(tmp_path / name)
    with pytest.raises(UserError, match="foreign.h5 is not a dressing-console episode"):
        open_episode(tmp_path / "foreign.h5")
    with pytest.raises(UserError, match="missing.h5 does not exist"):
        episode_summary(tmp_path / "missing.h5")
    listing = list_episodes(tmp_path)
    assert listing.complete == [good]
    assert listing.corrupted == [tmp_path / n for n in ("foreign.h5", "garbage.h5", "truncated.h5")]


def test_soft_delete_moves_aside_and_never_overwrites(tmp_path):
    a = write_episode(tmp_path / "a.h5", 2, seed=1)
    content = a.read_bytes()
    moved = soft_delete(a)
    assert moved == tmp_path / ".deleted" / "a.h5" and moved.read_bytes() == content
    write_episode(tmp_path / "a.h5", 2, seed=2)
    moved2 = soft_delete(tmp_path / "a.h5")
    assert moved2 == tmp_path / ".deleted" / "a-1.h5"
    assert moved.read_bytes() == content
    assert list_episodes(tmp_path, recursive=True).complete == []
    with pytest.raises(UserError, match="does not exist"):
        soft_delete(tmp_path / "a.h5")


def test_listing_recursive_and_missing_folder(tmp_path):
    write_episode(tmp_path / "trials" / "P01" / "t1.h5", 2)
    write_episode(tmp_path / "trials" / "P02" / "t2.h5", 2)
    assert list_episodes(tmp_path / "trials").complete == []
    assert [p.name for p in list_episodes(tmp_path / "trials", recursive=True).complete] == ["t1.h5", "t2.h5"]
    assert list_episodes(tmp_path / "nothing").complete == []
    (tmp_path / "file").write_text("x")
    with pytest.raises(UserError, match="is not a folder"):
        list_episodes(tmp_path / "file")
