"""The episode file: one HDF5 file per demonstration or trial, written crash-safely, read lazily.

Why HDF5 (h5py): every ``EpisodeFrame`` field becomes one chunked dataset that grows by one row per
tick, so appending never rewrites earlier frames; images are compressed per frame (lzf: fast enough
for the 20 Hz thread, about 3-5x on our renders); a reader slices one field or one frame without
loading the rest; and one file carries its own schema (dataset shapes and dtypes, units as
attributes, the metadata as a JSON attribute), readable by any HDF5 tool without this package.

Crash safety: a recording is written to ``.<name>.partial.h5`` in the target folder and renamed to
``<name>.h5`` only by ``close()``, after the final attributes are written and the file is fsynced.
A kill or power loss therefore leaves, at worst, a partial file next to intact finished ones;
``list_episodes`` reports it as unfinished. An exception inside ``with EpisodeWriter(...)`` leaves
the partial file too (the same state a crash leaves): the data is kept for inspection and the
caller decides with ``soft_delete``. Only ``discard()`` removes it.

File layout (format ``dressing-console-episode`` version 1)::

    /                attrs: format, format_version, meta (JSON of EpisodeMeta), num_frames,
                     completed (bool), created_unix, closed_unix
    /frames/<field>  one dataset per EpisodeFrame field, first axis = frame index
"""

from __future__ import annotations

import dataclasses
import json
import os
import queue
import resource
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from console.data.frame import EpisodeFrame, EpisodeMeta
from console.errors import UserError
from console.threads import lower_priority

FORMAT = "dressing-console-episode"
FORMAT_VERSION = 1
SUFFIX = ".h5"
PARTIAL_SUFFIX = ".partial.h5"
DELETED_DIR = ".deleted"

FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(EpisodeFrame))
"""The datasets under ``/frames``, in EpisodeFrame order."""

_IMAGE_FIELDS = ("rgb", "masks", "depth")
_UNITS = {
    "t": "s (monotonic, measured)",
    "rgb": "uint8 RGB",
    "masks": "bool, OBJECTS order (sock, foot)",
    "depth": "relative inverse depth in [0, 1]",
    "q": "rad, ARM_JOINTS order",
    "tau": "Nm, ARM_JOINTS order",
    "tactile": "N, left and right thumb",
    "command": "rad, ARM_JOINTS order",
    "q_all": "rad, meta.joint_names order",
    "phase": "console.robot.state.Phase",
    "mode": "control mode name",
}
_DTYPES = {
    "t": np.float64,
    "rgb": np.uint8,
    "masks": np.bool_,
    "depth": np.float32,
    "q": np.float32,
    "tau": np.float32,
    "tactile": np.float32,
    "command": np.float32,
    "q_all": np.float32,
    "phase": np.int8,
}


def partial_path(path: Path) -> Path:
    """The temporary name ``close()`` renames to ``path``: hidden, in the same folder (same filesystem)."""
    path = Path(path)
    return path.with_name(f".{path.stem}{PARTIAL_SUFFIX}")


def final_path_of(partial: Path) -> Path:
    """Inverse of ``partial_path``."""
    name = partial.name
    return partial.with_name(name[1 : -len(PARTIAL_SUFFIX)] + SUFFIX)


def _short(err: BaseException) -> str:
    """One line for an OSError from the OS or from HDF5 (whose messages run over several clauses)."""
    if isinstance(err, OSError) and err.strerror and "error message" not in str(err):
        return err.strerror
    text = str(err)
    if "error message = '" in text:
        return text.split("error message = '", 1)[1].split("'")[0]
    first = text.splitlines()[0] if text else type(err).__name__
    return first.split(" (")[0][:160]


def _meta_json(meta: EpisodeMeta) -> str:
    def default(obj):
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, Path):
            return str(obj)
        raise TypeError(f"metadata value of type {type(obj).__name__} is not JSON")

    try:
        return json.dumps(dataclasses.asdict(meta), default=default)
    except TypeError as err:
        raise UserError(f"episode metadata cannot be stored: {err}") from None


def _meta_from_json(text: str) -> EpisodeMeta:
    data = json.loads(text)
    known = {f.name for f in dataclasses.fields(EpisodeMeta)}
    return EpisodeMeta(**{k: v for k, v in data.items() if k in known})


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


RESERVE_FRAMES = 8  # uncompressed frames' worth of free disk a recording keeps in reserve


class _CommitOnExit:
    """``with writer:`` commits on a clean exit and keeps the partial file (as a crash would) otherwise."""

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abandon()


class EpisodeWriter(_CommitOnExit):
    """Appends frames to a new episode file; ``close()`` commits it atomically under ``path``.

    Synchronous: ``append`` costs about 1.5 ms per frame at 128x96 and 3 ms at 256x192 with lzf (2-core
    laptop CPU), paid by the calling thread; the 20 Hz loop should use ``AsyncEpisodeWriter``.
    ``flush_every`` > 1 lowers the median but makes every N-th append pay for N frames (compression
    happens when HDF5 evicts chunks); finished files never depend on it. ``meta`` may be edited until
    ``close()`` (e.g. the outcome), which stores it.
    """

    def __init__(
        self, path: Path, meta: EpisodeMeta, *, flush_every: int = 1, compression: str | None = "lzf"
    ):
        self.path = Path(path)
        self.meta = meta
        self.partial = partial_path(self.path)
        self.flush_every = max(1, int(flush_every))
        self.compression = compression
        self.num_frames = 0
        self._frame_bytes: int | None = None
        self._shapes: dict[str, tuple[int, ...]] = {}
        self._ds: dict[str, h5py.Dataset] = {}
        self._failed: str | None = None
        if self.path.suffix != SUFFIX:
            raise UserError(f"episode file name must end in {SUFFIX}: {self.path.name}")
        if self.path.exists():
            raise UserError(f"episode {self.path} already exists; choose another name")
        folder = self.path.parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise UserError(f"cannot create folder {folder}: {_short(err)}") from None
        if not os.access(folder, os.W_OK):
            raise UserError(f"cannot record into {folder}: the folder is not writable")
        if self.partial.exists():
            raise UserError(
                f"an unfinished recording {self.partial.name} exists in {folder}; delete it first"
            )
        meta_text = _meta_json(meta)
        try:
            self._h5 = h5py.File(self.partial, "x")
            self._h5.attrs["format"] = FORMAT
            self._h5.attrs["format_version"] = FORMAT_VERSION
            self._h5.attrs["meta"] = meta_text
            self._h5.attrs["completed"] = False
            self._h5.attrs["num_frames"] = 0
            self._h5.attrs["created_unix"] = time.time()
            self._frames = self._h5.create_group("frames")
            self._h5.flush()
        except (OSError, RuntimeError) as err:
            self._cleanup_partial()
            raise UserError(f"cannot create episode file in {folder}: {_short(err)}") from None

    # -- writing -------------------------------------------------------------------------------
    def _create_datasets(self, frame: EpisodeFrame) -> None:
        for name in FIELDS:
            value = getattr(frame, name)
            if name == "mode":
                shape: tuple[int, ...] = ()
                self._ds[name] = self._frames.create_dataset(
                    name, shape=(0,), maxshape=(None,), dtype=h5py.string_dtype(), chunks=(256,)
                )
            else:
                arr = np.asarray(value)
                shape = arr.shape
                chunk_rows = 1 if name in _IMAGE_FIELDS else 256
                kwargs = (
                    {"compression": self.compression} if name in _IMAGE_FIELDS and self.compression else {}
                )
                self._ds[name] = self._frames.create_dataset(
                    name,
                    shape=(0, *shape),
                    maxshape=(None, *shape),
                    dtype=_DTYPES[name],
                    chunks=(chunk_rows, *shape) if shape else (chunk_rows,),
                    **kwargs,
                )
            self._ds[name].attrs["units"] = _UNITS[name]
            self._shapes[name] = shape

    def _check(self, frame: EpisodeFrame) -> None:
        for name, shape in self._shapes.items():
            if name == "mode":
                continue
            got = np.shape(getattr(frame, name))
            if got != shape:
                raise UserError(f"frame {self.num_frames}: {name} has shape {got}, the episode has {shape}")

    def append(self, frame: EpisodeFrame) -> None:
        """Add one frame (shapes fixed by the first frame). Raises UserError on a write failure,
        after which the writer is unusable and the partial file stays."""
        if self._failed is not None:
            raise UserError(f"recording {self.path.name} has stopped: {self._failed}")
        if self._h5 is None:
            raise UserError(f"recording {self.path.name} is already closed")
        if not isinstance(frame, EpisodeFrame):
            raise UserError(f"append() takes an EpisodeFrame, got {type(frame).__name__}")
        failure = None
        ds = None
        try:
            if not self._ds:
                self._create_datasets(frame)
            else:
                self._check(frame)
            failure = self._disk_full(frame)
            n = self.num_frames
            for name, ds in self._ds.items():
                ds.resize(n + 1, axis=0)
                ds[n] = getattr(frame, name)
            self.num_frames = n + 1
            if self.num_frames % self.flush_every == 0:
                self._h5.flush()
        except UserError:
            raise
        except (OSError, RuntimeError, ValueError, TypeError) as err:
            failure = _short(err)
        if failure is not None:
            # This frame's reference to a dataset must go before the file closes, or HDF5 keeps the
            # dataset open past the file and crashes when it is finally freed (at exit, at the latest).
            ds = None  # noqa: F841
            self._fail(failure)
            raise UserError(f"recording {self.path.name} stopped at frame {self.num_frames}: {self._failed}")

    def _disk_full(self, frame: EpisodeFrame) -> str | None:
        """Stop before the disk (or the process's file-size limit) is reached: HDF5 cannot close a file
        once a write failed for lack of space (its objects stay open and crash the process at exit),
        so a recording keeps a reserve of a few uncompressed frames."""
        if self._frame_bytes is None:
            self._frame_bytes = sum(np.asarray(getattr(frame, n)).nbytes for n in FIELDS if n != "mode")
        reserve = RESERVE_FRAMES * self._frame_bytes
        try:
            st = os.statvfs(self.partial.parent)
            size = os.path.getsize(self.partial)
        except OSError:
            return None
        free = st.f_bavail * st.f_frsize
        if free < reserve:
            return f"the disk is full ({free / 1e6:.1f} MB left in {self.partial.parent})"
        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if limit != resource.RLIM_INFINITY and size + reserve > limit:
            return f"the disk is full (file size limit of {limit / 1e6:.1f} MB reached)"
        return None

    def _fail(self, reason: str) -> None:
        self._failed = reason
        self._release(flush=False)

    def _release(self, flush: bool) -> None:
        """Close the file, datasets first: closing a file whose objects cannot be flushed (a full disk)
        and freeing those objects later crashes HDF5. Their failed flush is expected; keep it quiet."""
        if self._h5 is None:
            return
        hook = sys.unraisablehook
        sys.unraisablehook = lambda _: None
        try:
            if flush:
                try:
                    self._h5.flush()
                except Exception:  # keep whatever reached the disk
                    pass
            self._ds.clear()
            self._frames = None
        finally:
            sys.unraisablehook = hook
        try:
            self._h5.close()
        except Exception:  # the file may be unwritable; the partial stays either way
            pass
        self._h5 = None

    def close(self, meta: EpisodeMeta | None = None) -> Path:
        """Write the final attributes, fsync and rename to ``path``; returns ``path``.

        Zero frames or a failed writer raise UserError and leave no final file."""
        if meta is not None:
            self.meta = meta
        if self._failed is not None:
            raise UserError(f"recording {self.path.name} was not saved: {self._failed}")
        if self._h5 is None:
            raise UserError(f"recording {self.path.name} is already closed")
        if self.num_frames == 0:
            raise UserError(f"recording {self.path.name} has no frames; nothing saved")
        meta_text = _meta_json(self.meta)
        try:
            self._h5.attrs["meta"] = meta_text
            self._h5.attrs["num_frames"] = self.num_frames
            self._h5.attrs["closed_unix"] = time.time()
            self._h5.attrs["completed"] = True
            self._ds.clear()
            self._frames = None
            self._h5.close()
            self._h5 = None
            fd = os.open(self.partial, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
            if self.path.exists():
                raise UserError(f"episode {self.path} appeared while recording; kept {self.partial.name}")
            os.rename(self.partial, self.path)
            _fsync_dir(self.path.parent)
        except UserError:
            raise
        except (OSError, RuntimeError) as err:
            self._fail(_short(err))
            raise UserError(f"recording {self.path.name} was not saved: {self._failed}") from None
        return self.path

    def discard(self) -> None:
        """Drop the recording: close and delete the partial file. Safe to call twice."""
        self._release(flush=False)
        self._cleanup_partial()

    def abandon(self) -> Path | None:
        """Stop writing but keep the partial file (what a crash leaves); returns it if it exists."""
        self._release(flush=True)
        return self.partial if self.partial.exists() else None

    def _cleanup_partial(self) -> None:
        try:
            self.partial.unlink()
        except FileNotFoundError:
            pass
        except OSError as err:
            raise UserError(f"cannot delete {self.partial}: {_short(err)}") from None



class AsyncEpisodeWriter(_CommitOnExit):
    """``EpisodeWriter`` on a background thread: ``append`` only copies the frame onto a bounded queue.

    ``append`` costs about 0.1 ms (a copy of the frame). A crash loses the queued frames too, which only
    ever lived in the partial file. ``append`` never blocks: when the queue is full (the disk cannot keep up for ``max_queue`` frames)
    or the writer thread has failed, it raises UserError and the recording stops with the partial file
    kept. ``close`` waits for the queued frames (at most ``max_queue`` appends' worth of work) and
    commits; ``discard`` drops queued frames. Constructor errors (read-only folder, existing file) are
    raised synchronously, like ``EpisodeWriter``'s.
    """

    def __init__(self, path: Path, meta: EpisodeMeta, *, max_queue: int = 64, **writer_kwargs):
        self._writer = EpisodeWriter(path, meta, **writer_kwargs)
        self._queue: queue.Queue[EpisodeFrame | None] = queue.Queue(maxsize=max(1, int(max_queue)))
        self._error: str | None = None
        self._closed = False
        self._accepted = 0
        self._thread = threading.Thread(
            target=self._run, name=f"episode-writer {self.path.name}", daemon=True
        )
        self._thread.start()

    path = property(lambda self: self._writer.path)
    partial = property(lambda self: self._writer.partial)

    @property
    def meta(self) -> EpisodeMeta:
        return self._writer.meta

    @meta.setter
    def meta(self, value: EpisodeMeta) -> None:
        self._writer.meta = value

    @property
    def num_frames(self) -> int:
        """Frames accepted by ``append`` so far (written or queued)."""
        return self._accepted

    @property
    def error(self) -> str | None:
        """Why the recording stopped, or None while healthy."""
        return self._error

    def _run(self) -> None:
        lower_priority()
        while True:
            frame = self._queue.get()
            if frame is None:
                return
            if self._error is not None:
                continue  # drain after a failure
            try:
                self._writer.append(frame)
            except UserError as err:
                self._error = str(err)

    def append(self, frame: EpisodeFrame) -> None:
        if self._closed:
            raise UserError(f"recording {self.path.name} is already closed")
        if self._error is not None:
            raise UserError(self._error)
        if not isinstance(frame, EpisodeFrame):
            raise UserError(f"append() takes an EpisodeFrame, got {type(frame).__name__}")
        # Copy: the caller may reuse its buffers once append returns.
        copy = dataclasses.replace(
            frame, **{n: np.array(getattr(frame, n)) for n in FIELDS if n not in ("t", "phase", "mode")}
        )
        try:
            self._queue.put_nowait(copy)
        except queue.Full:
            self._error = (
                f"recording {self.path.name} stopped at frame {self._accepted}: "
                f"the disk fell {self._queue.maxsize} frames behind"
            )
            raise UserError(self._error) from None
        self._accepted += 1

    def _stop_thread(self) -> None:
        if not self._closed:
            self._closed = True
            self._queue.put(None)
            self._thread.join()

    def close(self, meta: EpisodeMeta | None = None) -> Path:
        """Write what is queued, then commit like ``EpisodeWriter.close``."""
        self._stop_thread()
        if self._error is not None:
            self._writer.abandon()
            raise UserError(self._error)
        return self._writer.close(meta)

    def discard(self) -> None:
        self._error = self._error or "discarded"
        self._stop_thread()
        self._writer.discard()

    def abandon(self) -> Path | None:
        self._stop_thread()
        return self._writer.abandon()



# -- reading -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class EpisodeSummary:
    """What a list view needs, without touching the frame data."""

    path: Path
    num_frames: int
    meta: EpisodeMeta
    duration_s: float  # last minus first measured timestamp
    image_shape: tuple[int, int]  # (H, W) of rgb
    created_unix: float


class EpisodeFile:
    """A finished episode opened for reading. Arrays are read on request, not at open.

    Opened without HDF5 file locking, so a report or exporter can read while the console records
    (finished files never change) and on filesystems without locks (NFS)."""

    def __init__(self, path: Path, *, allow_unfinished: bool = False):
        self.path = Path(path)
        if not self.path.is_file():
            raise UserError(f"episode {self.path} does not exist")
        try:
            self._h5 = h5py.File(self.path, "r", locking=False)
        except (OSError, RuntimeError):
            raise UserError(f"episode {self.path} is corrupted or not an HDF5 file") from None
        try:
            attrs = self._h5.attrs
            if attrs.get("format") != FORMAT:
                raise UserError(f"{self.path} is not a dressing-console episode file")
            if int(attrs.get("format_version", 0)) > FORMAT_VERSION:
                raise UserError(f"episode {self.path} has a newer format version; update the console")
            self.completed = bool(attrs.get("completed", False))
            if not self.completed and not allow_unfinished:
                raise UserError(f"episode {self.path} is unfinished (the recording did not complete)")
            self.meta: EpisodeMeta = _meta_from_json(attrs["meta"])
            self.created_unix = float(attrs.get("created_unix", 0.0))
            frames = self._h5["frames"]
            missing = [n for n in FIELDS if n not in frames] if len(frames) else []
            if missing:
                raise UserError(f"episode {self.path} is corrupted: missing {', '.join(missing)}")
            lengths = {frames[n].shape[0] for n in FIELDS} if len(frames) else {0}
            if self.completed:
                self.num_frames = int(attrs["num_frames"])
                if lengths != {self.num_frames}:
                    raise UserError(f"episode {self.path} is corrupted: frame counts disagree")
            else:
                self.num_frames = min(lengths)
            self._frames = frames
        except UserError:
            self._h5.close()
            raise
        except (KeyError, OSError, RuntimeError, ValueError, json.JSONDecodeError, TypeError):
            self._h5.close()
            raise UserError(f"episode {self.path} is corrupted (unreadable metadata)") from None

    def array(self, name: str, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Frames ``start:stop`` of one field, shape (n, ...); ``mode`` comes back as str objects."""
        if name not in FIELDS:
            raise UserError(f"unknown episode field {name!r}; fields: {', '.join(FIELDS)}")
        stop = self.num_frames if stop is None else min(stop, self.num_frames)
        try:
            ds = self._frames[name]
            if name == "mode":
                return np.asarray(ds.asstr()[start:stop], dtype=object)
            return ds[start:stop]
        except (OSError, RuntimeError) as err:
            raise UserError(f"episode {self.path}: cannot read {name}: {_short(err)}") from None

    def frame(self, i: int) -> EpisodeFrame:
        """Frame ``i`` (negative counts from the end)."""
        if i < 0:
            i += self.num_frames
        if not 0 <= i < self.num_frames:
            raise UserError(f"episode {self.path.name} has {self.num_frames} frames; no frame {i}")
        try:
            values = {}
            for name in FIELDS:
                ds = self._frames[name]
                values[name] = ds.asstr()[i] if name == "mode" else ds[i]
        except (OSError, RuntimeError) as err:
            raise UserError(f"episode {self.path}: cannot read frame {i}: {_short(err)}") from None
        values["t"] = float(values["t"])
        values["phase"] = int(values["phase"])
        return EpisodeFrame(**values)

    def summary(self) -> EpisodeSummary:
        t = self._frames["t"] if self.num_frames else None
        duration = float(t[self.num_frames - 1] - t[0]) if t is not None else 0.0
        shape = tuple(self._frames["rgb"].shape[1:3]) if self.num_frames else (0, 0)
        return EpisodeSummary(self.path, self.num_frames, self.meta, duration, shape, self.created_unix)

    def close(self) -> None:
        self._h5.close()

    def __enter__(self) -> EpisodeFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_episode(path: Path, *, allow_unfinished: bool = False) -> EpisodeFile:
    """Open a finished episode; corrupted or unfinished files raise UserError naming the file.

    ``allow_unfinished`` reads a ``.partial.h5`` left by a crash (up to the last complete frame), when
    HDF5 can still open it."""
    return EpisodeFile(path, allow_unfinished=allow_unfinished)


def episode_summary(path: Path) -> EpisodeSummary:
    """Frame count, metadata and duration, read from attributes and two values."""
    with open_episode(path) as ep:
        return ep.summary()


@dataclass(frozen=True)
class EpisodeListing:
    complete: list[Path]  # finished and readable
    unfinished: list[Path]  # .partial.h5 files left by a crash or an abandoned recording
    corrupted: list[Path]  # final names that do not open as finished episodes


def _is_complete(path: Path) -> bool:
    try:
        with h5py.File(path, "r", locking=False) as h5:
            return h5.attrs.get("format") == FORMAT and bool(h5.attrs.get("completed", False))
    except (OSError, RuntimeError):
        return False


def list_episodes(folder: Path, *, recursive: bool = False) -> EpisodeListing:
    """Sort the episode files of ``folder`` (and its subfolders if ``recursive``), skipping ``.deleted``.

    A missing folder is an empty listing (a fresh data root)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise UserError(f"{folder} is not a folder")
    complete: list[Path] = []
    unfinished: list[Path] = []
    corrupted: list[Path] = []
    if not folder.exists():
        return EpisodeListing(complete, unfinished, corrupted)
    pattern = f"**/*{SUFFIX}" if recursive else f"*{SUFFIX}"
    for path in sorted(folder.glob(pattern)):
        if DELETED_DIR in path.relative_to(folder).parts or not path.is_file():
            continue
        if path.name.endswith(PARTIAL_SUFFIX) and path.name.startswith("."):
            unfinished.append(path)
        elif _is_complete(path):
            complete.append(path)
        else:
            corrupted.append(path)
    return EpisodeListing(complete, unfinished, corrupted)


def soft_delete(path: Path) -> Path:
    """Move an episode (finished, partial or corrupted) to ``<folder>/.deleted/``; returns its new path.

    Nothing is destroyed: a name already in ``.deleted`` gets a numeric suffix."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"episode {path} does not exist")
    target_dir = path.parent / DELETED_DIR
    try:
        target_dir.mkdir(exist_ok=True)
        target = target_dir / path.name
        n = 1
        while target.exists():
            target = target_dir / f"{path.stem}-{n}{path.suffix}"
            n += 1
        os.rename(path, target)
    except OSError as err:
        raise UserError(f"cannot move {path} to {target_dir}: {_short(err)}") from None
    _fsync_dir(path.parent)
    return target
