"""The study log: participants, study sessions, trials and the demo index in one SQLite file.

SQLite in WAL mode with foreign keys on: every public write is one transaction, so a killed process
leaves each trial either absent, visibly open (``begin_trial`` without ``finish_trial``) or complete,
never half-written. The schema is versioned with ``PRAGMA user_version`` and migrated by an ordered
list of SQL scripts, each applied in its own transaction.

No names are stored: a participant is a pseudonymous id (letters, digits, ``-``/``_``).
Times are unix seconds (UTC); tactile forces are newtons.
"""

from __future__ import annotations

import json
import math
import os
import re
import sqlite3
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import wraps
from pathlib import Path

from console.errors import UserError

METHODS: tuple[str, ...] = ("ours", "ablation", "ACT", "DP", "teleop")
BACKGROUNDS: tuple[str, ...] = ("known", "unknown")
FAILURE_MODES: tuple[str, ...] = (
    "none",
    "misaligned_approach",
    "toe_snag",
    "snag_stall",
    "heel_catch",
    "arm_collision",
    "sock_dropped",
    "excessive_force",
    "other",
)
"""``none`` for a success; the simulator's failure rule names; ``other`` with a free-text note."""
SKIN_TONES: tuple[str, ...] = ("", "I", "II", "III", "IV", "V", "VI")
"""Fitzpatrick type, or empty when not recorded."""
TACTILE_PHASES: tuple[str, ...] = ("toe_insertion", "toe_to_heel", "heel_to_ankle")
"""The phases whose maximum thumb force a trial records, in Phase order (1, 2, 3)."""
FOOT_LENGTH_RANGE_CM = (15.0, 35.0)

_PSEUDONYM = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,31}$")

MIGRATIONS: tuple[str, ...] = (
    # 1: the initial schema
    f"""
    CREATE TABLE participants (
        participant_id     TEXT PRIMARY KEY,
        foot_length_cm     REAL NOT NULL CHECK (foot_length_cm BETWEEN {FOOT_LENGTH_RANGE_CM[0]}
                                                                   AND {FOOT_LENGTH_RANGE_CM[1]}),
        foot_width_cm      REAL,
        ankle_flexibility  TEXT NOT NULL DEFAULT '',
        skin_tone          TEXT NOT NULL DEFAULT '',
        consent            INTEGER NOT NULL CHECK (consent IN (0, 1)),
        notes              TEXT NOT NULL DEFAULT '',
        created_unix       REAL NOT NULL
    );
    CREATE TABLE study_sessions (
        session_id    INTEGER PRIMARY KEY,
        date          TEXT NOT NULL,
        operator      TEXT NOT NULL,
        site          TEXT NOT NULL DEFAULT '',
        notes         TEXT NOT NULL DEFAULT '',
        created_unix  REAL NOT NULL
    );
    CREATE TABLE trials (
        trial_id        INTEGER PRIMARY KEY,
        participant_id  TEXT NOT NULL REFERENCES participants(participant_id),
        session_id      INTEGER NOT NULL REFERENCES study_sessions(session_id),
        method          TEXT NOT NULL CHECK (method IN ({", ".join(repr(m) for m in METHODS)})),
        variant         TEXT NOT NULL DEFAULT '',
        checkpoint      TEXT NOT NULL DEFAULT '',
        background      TEXT NOT NULL CHECK (background IN ({", ".join(repr(b) for b in BACKGROUNDS)})),
        trial_index     INTEGER NOT NULL CHECK (trial_index >= 0),
        started_unix    REAL NOT NULL,
        ended_unix      REAL,
        insert_success  INTEGER CHECK (insert_success IN (0, 1)),
        dress_success   INTEGER CHECK (dress_success IN (0, 1)),
        failure_mode    TEXT CHECK (failure_mode IN ({", ".join(repr(f) for f in FAILURE_MODES)})),
        failure_note    TEXT NOT NULL DEFAULT '',
        aborted         INTEGER CHECK (aborted IN (0, 1)),
        abort_reason    TEXT NOT NULL DEFAULT '',
        max_tactile_toe_insertion_n  REAL,
        max_tactile_toe_to_heel_n    REAL,
        max_tactile_heel_to_ankle_n  REAL,
        episode_path    TEXT NOT NULL DEFAULT '',
        safety_trips    TEXT NOT NULL DEFAULT '[]',
        -- open (ended_unix NULL, no outcome) or finished (every outcome column set): nothing between
        CHECK ((ended_unix IS NULL AND insert_success IS NULL AND dress_success IS NULL
                AND failure_mode IS NULL AND aborted IS NULL)
            OR (ended_unix IS NOT NULL AND insert_success IS NOT NULL AND dress_success IS NOT NULL
                AND failure_mode IS NOT NULL AND aborted IS NOT NULL))
    );
    CREATE INDEX trials_by_participant ON trials(participant_id);
    CREATE TABLE demos (
        episode_path  TEXT PRIMARY KEY,
        created_unix  REAL NOT NULL,
        num_frames    INTEGER NOT NULL,
        summary       TEXT NOT NULL DEFAULT '{{}}'
    );
    """,
    # 2: the content hash of the checkpoint a trial ran (sha256 hex; '' for older rows and teleop)
    """
    ALTER TABLE trials ADD COLUMN checkpoint_sha256 TEXT NOT NULL DEFAULT '';
    """,
)


@dataclass(frozen=True)
class Participant:
    """A pseudonymous participant; no names. Lengths in cm."""

    participant_id: str
    foot_length_cm: float
    foot_width_cm: float | None = None
    ankle_flexibility: str = ""  # free-text note, e.g. "limited dorsiflexion"
    skin_tone: str = ""  # SKIN_TONES
    consent: bool = False  # informed consent recorded
    notes: str = ""


@dataclass(frozen=True)
class StudySession:
    session_id: int
    date: str  # ISO date, YYYY-MM-DD
    operator: str
    site: str = ""
    notes: str = ""


@dataclass(frozen=True)
class TrialOutcome:
    """What the operator confirms after a run (pre-filled by the judge or the recording)."""

    insert_success: bool
    dress_success: bool
    failure_mode: str = "none"  # FAILURE_MODES; "none" exactly when dress_success
    failure_note: str = ""
    aborted: bool = False
    abort_reason: str = ""  # required when aborted
    max_tactile_n: tuple[float | None, float | None, float | None] = (None, None, None)  # TACTILE_PHASES
    safety_trips: tuple[str, ...] = ()  # reasons, in order


@dataclass(frozen=True)
class Trial:
    trial_id: int
    participant_id: str
    session_id: int
    method: str  # METHODS
    variant: str  # for method "ablation": which component was removed (e.g. "no_dam"); else ""
    checkpoint: str  # the checkpoint file's name; "" for teleop
    background: str  # BACKGROUNDS
    trial_index: int
    started_unix: float
    ended_unix: float | None  # None while open
    outcome: TrialOutcome | None  # None while open
    episode_path: str  # relative to the data root when recorded by the console; "" if none
    checkpoint_sha256: str = ""  # sha256 (hex) of the checkpoint file's bytes; "" when not known

    @property
    def is_open(self) -> bool:
        return self.outcome is None


def _check_text(name: str, value: object, max_len: int = 2000) -> str:
    if not isinstance(value, str):
        raise UserError(f"{name} must be text, got {type(value).__name__}")
    if len(value) > max_len:
        raise UserError(f"{name} is longer than {max_len} characters")
    return value


def _check_float(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise UserError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _validate_participant(p: Participant) -> None:
    if not isinstance(p.participant_id, str) or not _PSEUDONYM.match(p.participant_id):
        raise UserError(
            f"participant id {p.participant_id!r} must be a pseudonym of 1-32 letters, digits, '-' or '_'"
        )
    length = _check_float("foot length", p.foot_length_cm)
    lo, hi = FOOT_LENGTH_RANGE_CM
    if not lo <= length <= hi:
        raise UserError(f"foot length {length:g} cm is outside {lo:g}-{hi:g} cm")
    if p.foot_width_cm is not None:
        width = _check_float("foot width", p.foot_width_cm)
        if not 3.0 <= width <= 20.0:
            raise UserError(f"foot width {width:g} cm is outside 3-20 cm")
    if p.skin_tone not in SKIN_TONES:
        raise UserError(f"skin tone {p.skin_tone!r} is not one of {', '.join(t for t in SKIN_TONES if t)}")
    if not isinstance(p.consent, bool):
        raise UserError("consent must be yes or no")
    _check_text("ankle flexibility note", p.ankle_flexibility)
    _check_text("notes", p.notes)


def _validate_outcome(o: TrialOutcome) -> None:
    for name in ("insert_success", "dress_success", "aborted"):
        if not isinstance(getattr(o, name), bool):
            raise UserError(f"{name.replace('_', ' ')} must be yes or no")
    if o.failure_mode not in FAILURE_MODES:
        raise UserError(f"failure mode {o.failure_mode!r} is not one of {', '.join(FAILURE_MODES)}")
    if o.dress_success and o.failure_mode != "none":
        raise UserError(f"a successful dressing cannot have failure mode {o.failure_mode!r}")
    if not o.dress_success and o.failure_mode == "none":
        raise UserError("a failed trial needs a failure mode (or 'other' with a note)")
    if o.dress_success and o.aborted:
        raise UserError("an aborted trial cannot be a dressing success")
    if o.aborted and not o.abort_reason.strip():
        raise UserError("an aborted trial needs a reason")
    if len(o.max_tactile_n) != len(TACTILE_PHASES):
        raise UserError(f"max tactile needs {len(TACTILE_PHASES)} values ({', '.join(TACTILE_PHASES)})")
    for phase, v in zip(TACTILE_PHASES, o.max_tactile_n, strict=True):
        if v is not None and (_check_float(f"max tactile ({phase})", v) < 0):
            raise UserError(f"max tactile ({phase}) cannot be negative")
    _check_text("failure note", o.failure_note)
    _check_text("abort reason", o.abort_reason)
    for reason in o.safety_trips:
        _check_text("safety trip", reason, 500)


def _locked(method: Callable) -> Callable:
    """Serialise calls: one connection shared by the UI's callback threads."""

    @wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return wrapper


class TrialStore:
    """The study log of one data root (``<data>/console.sqlite``).

    Thread-safe: one connection, calls serialised by a lock (viser runs callbacks on several threads).
    Every method that writes is one transaction; on error nothing is changed and a UserError says why.
    """

    def __init__(self, path: Path, *, read_only: bool = False):
        """Open (and create or migrate) the database; ``read_only`` for reports from archived data."""
        self.path = Path(path)
        self.read_only = read_only
        self._lock = threading.RLock()
        if self.path.is_dir():
            raise UserError(f"{self.path} is a folder, expected the study database file")
        folder = self.path.parent
        if read_only:
            self._db = self._open_read_only()
            return
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise UserError(f"cannot create data folder {folder}: {err.strerror}") from None
        # WAL needs the folder writable (for the -wal and -shm files next to the database).
        if not _writable(folder):
            what = "open" if self.path.exists() else "create"
            raise UserError(f"cannot {what} the study database {self.path.name}: {folder} is not writable")
        self._db = None
        try:
            self._db = sqlite3.connect(self.path, isolation_level=None, timeout=10.0, check_same_thread=False)
            self._db.execute("PRAGMA foreign_keys = ON")
            mode = self._db.execute("PRAGMA journal_mode = WAL").fetchone()[0]
            self._db.execute("PRAGMA synchronous = FULL")
            if mode.lower() != "wal":
                raise UserError(f"cannot open {self.path} in WAL mode")
            self._migrate()
        except sqlite3.DatabaseError as err:
            self._close_quietly()
            raise UserError(f"{self.path} is not a usable study database: {err}") from None
        except UserError:
            self._close_quietly()
            raise

    def _open_read_only(self) -> sqlite3.Connection:
        if not self.path.is_file():
            raise UserError(f"no study database at {self.path}")
        # immutable=1 reads a database whose folder cannot hold the -shm file (read-only media).
        flag = "mode=ro" if _writable(self.path.parent) else "immutable=1"
        try:
            db = sqlite3.connect(
                f"{self.path.resolve().as_uri()}?{flag}",
                uri=True,
                isolation_level=None,
                check_same_thread=False,
            )
            version = db.execute("PRAGMA user_version").fetchone()[0]
        except sqlite3.DatabaseError as err:
            raise UserError(f"{self.path} is not a usable study database: {err}") from None
        if version > len(MIGRATIONS):
            db.close()
            raise UserError(f"{self.path} has schema {version}, this console reads {len(MIGRATIONS)}")
        if version < len(MIGRATIONS):  # an older archive: read a migrated copy, leave the file as it is
            copy = sqlite3.connect(":memory:", isolation_level=None, check_same_thread=False)
            try:
                db.backup(copy)
                for script in MIGRATIONS[version:]:
                    for statement in _statements(script):
                        copy.execute(statement)
            except sqlite3.DatabaseError as err:
                copy.close()
                raise UserError(f"cannot read {self.path} (schema {version}): {err}") from None
            finally:
                db.close()
            return copy
        return db

    def _close_quietly(self) -> None:
        if self._db is not None:
            try:
                self._db.close()
            except sqlite3.Error:
                pass

    # -- plumbing ------------------------------------------------------------------------------
    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        """One transaction; rolled back on any error, sqlite errors mapped to UserError."""
        if self.read_only:
            raise UserError(f"{self.path} is open read-only")
        try:
            self._db.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as err:
            raise UserError(f"cannot write to {self.path}: {err}") from None
        try:
            yield self._db
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        try:
            self._db.execute("COMMIT")
        except sqlite3.Error as err:
            self._db.execute("ROLLBACK")
            raise UserError(f"cannot write to {self.path}: {err}") from None

    def _write(self, sql: str, params: tuple = ()) -> sqlite3.Cursor:
        """One statement in one transaction. IntegrityError is left to the caller to name."""
        try:
            with self._tx() as db:
                return db.execute(sql, params)
        except sqlite3.IntegrityError:
            raise
        except sqlite3.Error as err:
            raise UserError(f"cannot write to {self.path}: {err}") from None

    def _migrate(self) -> None:
        version = self._db.execute("PRAGMA user_version").fetchone()[0]
        if version > len(MIGRATIONS):
            raise UserError(
                f"{self.path} was written by a newer console (schema {version}); update the console"
            )
        for number, script in enumerate(MIGRATIONS[version:], start=version + 1):
            try:
                with self._tx() as db:
                    for statement in _statements(script):
                        db.execute(statement)
                    db.execute(f"PRAGMA user_version = {number}")
            except sqlite3.Error as err:
                raise UserError(f"cannot migrate {self.path} to schema {number}: {err}") from None

    @property
    def schema_version(self) -> int:
        return self._db.execute("PRAGMA user_version").fetchone()[0]

    @_locked
    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> TrialStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- participants --------------------------------------------------------------------------
    @_locked
    def add_participant(self, p: Participant) -> Participant:
        _validate_participant(p)
        try:
            self._write(
                "INSERT INTO participants VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    p.participant_id,
                    float(p.foot_length_cm),
                    None if p.foot_width_cm is None else float(p.foot_width_cm),
                    p.ankle_flexibility,
                    p.skin_tone,
                    int(p.consent),
                    p.notes,
                    time.time(),
                ),
            )
        except sqlite3.IntegrityError:
            raise UserError(f"participant {p.participant_id} already exists") from None
        return p

    @_locked
    def update_participant(self, p: Participant) -> Participant:
        """Correct a participant's record (same id)."""
        _validate_participant(p)
        cur = self._write(
            "UPDATE participants SET foot_length_cm=?, foot_width_cm=?, ankle_flexibility=?, skin_tone=?,"
            " consent=?, notes=? WHERE participant_id=?",
            (
                p.foot_length_cm,
                p.foot_width_cm,
                p.ankle_flexibility,
                p.skin_tone,
                int(p.consent),
                p.notes,
                p.participant_id,
            ),
        )
        if cur.rowcount == 0:
            raise UserError(f"no participant {p.participant_id}")
        return p

    @_locked
    def participant(self, participant_id: str) -> Participant:
        row = self._db.execute(
            "SELECT participant_id, foot_length_cm, foot_width_cm, ankle_flexibility, skin_tone, consent, notes"
            " FROM participants WHERE participant_id = ?",
            (participant_id,),
        ).fetchone()
        if row is None:
            raise UserError(f"no participant {participant_id}")
        return _participant(row)

    @_locked
    def participants(self) -> list[Participant]:
        """In the order they were added (the schedule's counterbalancing order)."""
        rows = self._db.execute(
            "SELECT participant_id, foot_length_cm, foot_width_cm, ankle_flexibility, skin_tone, consent, notes"
            " FROM participants ORDER BY created_unix, rowid"
        ).fetchall()
        return [_participant(r) for r in rows]

    # -- sessions ------------------------------------------------------------------------------
    @_locked
    def add_session(self, date: str, operator: str, site: str = "", notes: str = "") -> StudySession:
        if not isinstance(date, str) or not re.match(r"^\d{4}-\d{2}-\d{2}$", date):
            raise UserError(f"session date {date!r} must be YYYY-MM-DD")
        if not isinstance(operator, str) or not operator.strip():
            raise UserError("a session needs an operator")
        _check_text("site", site)
        _check_text("notes", notes)
        cur = self._write(
            "INSERT INTO study_sessions (date, operator, site, notes, created_unix) VALUES (?, ?, ?, ?, ?)",
            (date, operator.strip(), site, notes, time.time()),
        )
        return StudySession(cur.lastrowid, date, operator.strip(), site, notes)

    @_locked
    def session(self, session_id: int) -> StudySession:
        row = self._db.execute(
            "SELECT session_id, date, operator, site, notes FROM study_sessions WHERE session_id = ?",
            (session_id,),
        ).fetchone()
        if row is None:
            raise UserError(f"no study session {session_id}")
        return StudySession(*row)

    @_locked
    def sessions(self) -> list[StudySession]:
        rows = self._db.execute(
            "SELECT session_id, date, operator, site, notes FROM study_sessions ORDER BY 1"
        )
        return [StudySession(*r) for r in rows.fetchall()]

    # -- trials --------------------------------------------------------------------------------
    def _check_trial_refs(
        self, participant_id: str, session_id: int, method: str, background: str, trial_index: int
    ) -> None:
        if method not in METHODS:
            raise UserError(f"unknown method {method!r}; methods: {', '.join(METHODS)}")
        if background not in BACKGROUNDS:
            raise UserError(f"unknown background {background!r}; backgrounds: {', '.join(BACKGROUNDS)}")
        if isinstance(trial_index, bool) or not isinstance(trial_index, int) or trial_index < 0:
            raise UserError(f"trial index must be a non-negative integer, got {trial_index!r}")
        if not participant_id:
            raise UserError("a trial needs a participant")
        row = self._db.execute(
            "SELECT consent FROM participants WHERE participant_id = ?", (participant_id,)
        ).fetchone()
        if row is None:
            raise UserError(f"no participant {participant_id}; add the participant first")
        if not row[0]:
            raise UserError(f"participant {participant_id} has no recorded consent")
        if (
            self._db.execute("SELECT 1 FROM study_sessions WHERE session_id = ?", (session_id,)).fetchone()
            is None
        ):
            raise UserError(f"no study session {session_id}; start a session first")

    def _trial_start(self, participant_id, session_id, method, background, trial_index, variant, checkpoint,
                     checkpoint_sha256, episode_path, started: float) -> tuple:
        """The checked values of ``_TRIAL_START`` (shared by ``begin_trial`` and ``log_trial``)."""
        self._check_trial_refs(participant_id, session_id, method, background, trial_index)
        for name, value in (("variant", variant), ("checkpoint", checkpoint), ("episode path", episode_path)):
            _check_text(name, value, 1000)
        if not isinstance(checkpoint_sha256, str) or not re.fullmatch(r"(?:[0-9a-f]{64})?", checkpoint_sha256):
            raise UserError(f"checkpoint hash must be 64 lowercase hex digits (sha256) or empty, got "
                            f"{checkpoint_sha256!r:.80}")
        return (participant_id, session_id, method, variant, checkpoint, checkpoint_sha256, background, trial_index,
                started, str(episode_path))

    @_locked
    def begin_trial(
        self,
        participant_id: str,
        session_id: int,
        method: str,
        background: str,
        trial_index: int,
        *,
        variant: str = "",
        checkpoint: str = "",
        checkpoint_sha256: str = "",
        episode_path: str = "",
        started_unix: float | None = None,
    ) -> Trial:
        """Log a trial as open (running); ``finish_trial`` adds its outcome."""
        started = time.time() if started_unix is None else _check_float("start time", started_unix)
        start = self._trial_start(participant_id, session_id, method, background, trial_index, variant,
                                  checkpoint, checkpoint_sha256, episode_path, started)
        try:
            cur = self._write(
                f"INSERT INTO trials ({', '.join(_TRIAL_START)}) VALUES ({', '.join('?' * len(_TRIAL_START))})",
                start,
            )
        except sqlite3.IntegrityError as err:
            raise UserError(f"trial not logged: {err}") from None
        return self.trial(cur.lastrowid)

    @_locked
    def withdraw_trial(self, trial_id: int) -> bool:
        """Delete an open trial that never ran (its start was refused right after ``begin_trial``).

        Only an open row without an episode goes; a finished or recorded trial is never deleted.
        True if a row was deleted."""
        return self._write(
            "DELETE FROM trials WHERE trial_id = ? AND ended_unix IS NULL AND episode_path = ''", (trial_id,)
        ).rowcount > 0

    @_locked
    def finish_trial(
        self,
        trial_id: int,
        outcome: TrialOutcome,
        *,
        ended_unix: float | None = None,
        episode_path: str | None = None,
    ) -> Trial:
        """Store the outcome of an open trial (all columns in one UPDATE)."""
        _validate_outcome(outcome)
        current = self.trial(trial_id)
        if not current.is_open:
            raise UserError(f"trial {trial_id} already has an outcome; use amend_outcome to correct it")
        ended = time.time() if ended_unix is None else _check_float("end time", ended_unix)
        if ended < current.started_unix:
            raise UserError(f"trial {trial_id} cannot end before it started")
        if episode_path is not None:
            _check_text("episode path", episode_path, 1000)
        cur = self._write(
            f"UPDATE trials SET ended_unix=?, {_OUTCOME_SET}, episode_path=COALESCE(?, episode_path)"
            " WHERE trial_id=? AND ended_unix IS NULL",
            (ended, *_outcome_values(outcome), None if episode_path is None else str(episode_path), trial_id),
        )
        if cur.rowcount == 0:  # another process finished it in between
            raise UserError(f"trial {trial_id} already has an outcome")
        return self.trial(trial_id)

    @_locked
    def amend_outcome(self, trial_id: int, outcome: TrialOutcome) -> Trial:
        """Correct the outcome of a finished trial (the operator's later correction)."""
        _validate_outcome(outcome)
        if self.trial(trial_id).is_open:
            raise UserError(f"trial {trial_id} is still open; finish it first")
        self._write(
            f"UPDATE trials SET {_OUTCOME_SET} WHERE trial_id=?",
            (*_outcome_values(outcome), trial_id),
        )
        return self.trial(trial_id)

    @_locked
    def log_trial(
        self,
        participant_id: str,
        session_id: int,
        method: str,
        background: str,
        trial_index: int,
        outcome: TrialOutcome,
        *,
        variant: str = "",
        checkpoint: str = "",
        checkpoint_sha256: str = "",
        episode_path: str = "",
        started_unix: float | None = None,
        ended_unix: float | None = None,
    ) -> Trial:
        """Log a complete trial in one transaction."""
        _validate_outcome(outcome)
        now = time.time()
        started = now if started_unix is None else _check_float("start time", started_unix)
        ended = max(now, started) if ended_unix is None else _check_float("end time", ended_unix)
        start = self._trial_start(participant_id, session_id, method, background, trial_index, variant,
                                  checkpoint, checkpoint_sha256, episode_path, started)
        if ended < started:
            raise UserError("a trial cannot end before it started")
        columns = (*_TRIAL_START, "ended_unix", *_OUTCOME_COLUMNS)
        cur = self._write(
            f"INSERT INTO trials ({', '.join(columns)}) VALUES ({', '.join('?' * len(columns))})",
            (*start, ended, *_outcome_values(outcome)),
        )
        return self.trial(cur.lastrowid)

    @_locked
    def trial(self, trial_id: int) -> Trial:
        row = self._db.execute(
            f"SELECT {_TRIAL_COLUMNS} FROM trials WHERE trial_id = ?", (trial_id,)
        ).fetchone()
        if row is None:
            raise UserError(f"no trial {trial_id}")
        return _trial(row)

    @_locked
    def trials(
        self,
        *,
        participant_id: str | None = None,
        session_id: int | None = None,
        method: str | None = None,
        include_open: bool = False,
    ) -> list[Trial]:
        """Finished trials (and open ones if asked), in the order they were logged."""
        where, params = [], []
        for column, value in (
            ("participant_id", participant_id),
            ("session_id", session_id),
            ("method", method),
        ):
            if value is not None:
                where.append(f"{column} = ?")
                params.append(value)
        if not include_open:
            where.append("ended_unix IS NOT NULL")
        sql = f"SELECT {_TRIAL_COLUMNS} FROM trials"
        if where:
            sql += " WHERE " + " AND ".join(where)
        rows = self._db.execute(sql + " ORDER BY trial_id", params).fetchall()
        return [_trial(r) for r in rows]

    @_locked
    def open_trials(self) -> list[Trial]:
        """Trials begun but never finished (a crash or a closed console during a run)."""
        rows = self._db.execute(
            f"SELECT {_TRIAL_COLUMNS} FROM trials WHERE ended_unix IS NULL ORDER BY trial_id"
        ).fetchall()
        return [_trial(r) for r in rows]

    # -- demo index ----------------------------------------------------------------------------
    @_locked
    def index_demo(
        self,
        episode_path: str,
        num_frames: int,
        summary: dict | None = None,
        created_unix: float | None = None,
    ) -> None:
        """Add or refresh one demo's row (path relative to the data root; summary JSON-able)."""
        _check_text("episode path", episode_path, 1000)
        if isinstance(num_frames, bool) or not isinstance(num_frames, int) or num_frames < 0:
            raise UserError(f"frame count must be a non-negative integer, got {num_frames!r}")
        try:
            text = json.dumps(summary or {})
        except TypeError as err:
            raise UserError(f"demo summary is not JSON: {err}") from None
        self._write(
            "INSERT INTO demos VALUES (?, ?, ?, ?) ON CONFLICT(episode_path) DO UPDATE SET"
            " num_frames = excluded.num_frames, summary = excluded.summary",
            (str(episode_path), time.time() if created_unix is None else created_unix, num_frames, text),
        )

    @_locked
    def unindex_demo(self, episode_path: str) -> bool:
        """Remove a demo's row (after a soft delete); True if it was there."""
        return self._write("DELETE FROM demos WHERE episode_path = ?", (str(episode_path),)).rowcount > 0

    @_locked
    def demos(self) -> list[tuple[str, float, int, dict]]:
        """(episode_path, created_unix, num_frames, summary) by creation time."""
        rows = self._db.execute("SELECT * FROM demos ORDER BY created_unix, episode_path").fetchall()
        return [(p, c, n, json.loads(s)) for p, c, n, s in rows]


_TRIAL_COLUMNS = (
    "trial_id, participant_id, session_id, method, variant, checkpoint, background, trial_index, started_unix,"
    " ended_unix, insert_success, dress_success, failure_mode, failure_note, aborted, abort_reason,"
    " max_tactile_toe_insertion_n, max_tactile_toe_to_heel_n, max_tactile_heel_to_ankle_n, safety_trips,"
    " episode_path, checkpoint_sha256"
)


_TRIAL_START = ("participant_id", "session_id", "method", "variant", "checkpoint", "checkpoint_sha256",
                "background", "trial_index", "started_unix", "episode_path")
"""Columns a trial has from the moment it begins (``_trial_start`` gives their values)."""
_OUTCOME_COLUMNS = ("insert_success", "dress_success", "failure_mode", "failure_note", "aborted", "abort_reason",
                    "max_tactile_toe_insertion_n", "max_tactile_toe_to_heel_n", "max_tactile_heel_to_ankle_n",
                    "safety_trips")
"""Columns of a finished trial's outcome, in ``_outcome_values`` order."""
_OUTCOME_SET = ", ".join(f"{c}=?" for c in _OUTCOME_COLUMNS)


def _statements(script: str) -> list[str]:
    return [s.strip() for s in script.split(";") if s.strip()]


def _writable(folder: Path) -> bool:
    return os.access(folder, os.W_OK)


def _outcome_values(o: TrialOutcome) -> tuple:
    return (
        int(o.insert_success),
        int(o.dress_success),
        o.failure_mode,
        o.failure_note,
        int(o.aborted),
        o.abort_reason,
        *[None if v is None else float(v) for v in o.max_tactile_n],
        json.dumps(list(o.safety_trips)),
    )


def _participant(row: tuple) -> Participant:
    pid, length, width, flex, tone, consent, notes = row
    return Participant(pid, length, width, flex, tone, bool(consent), notes)


def _trial(row: tuple) -> Trial:
    (
        tid,
        pid,
        sid,
        method,
        variant,
        ckpt,
        bg,
        idx,
        started,
        ended,
        ins,
        dress,
        fmode,
        fnote,
        aborted,
        reason,
        m1,
        m2,
        m3,
        trips,
        episode,
        ckpt_sha256,
    ) = row
    outcome = None
    if ended is not None:
        outcome = TrialOutcome(
            insert_success=bool(ins),
            dress_success=bool(dress),
            failure_mode=fmode,
            failure_note=fnote,
            aborted=bool(aborted),
            abort_reason=reason,
            max_tactile_n=(m1, m2, m3),
            safety_trips=tuple(json.loads(trips)),
        )
    return Trial(tid, pid, sid, method, variant, ckpt, bg, idx, started, ended, outcome, episode, ckpt_sha256)
