"""The sweep store: one SQLite file in the output folder, one row per finished design.

Why SQLite (docs/sweeps.md): every finished design is one committed transaction, so a killed
sweep loses at most the run in flight and never leaves a half-written row; one file, in the
standard library, readable by any SQLite client while the sweep runs (WAL mode). Only the
process that runs the sweep writes it (workers return rows to it), so Dask workers need no shared
file system. Parquet part files would need one tiny file per design, or batching that loses the
unflushed points when the process is killed.

A row is stored as JSON (``repr`` of floats, so values read back bit for bit; NaN allowed). The
store remembers the sweep's fingerprint (base set, designs, scenario) and refuses to be resumed
by another sweep.
"""
from __future__ import annotations

import json
import os
import sqlite3
import time
from pathlib import Path

from alpc.errors import ScenarioError

STORE_NAME = "sweep-store.sqlite"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    position INTEGER PRIMARY KEY,          -- the design's place in the sweep (0-based)
    design_id TEXT UNIQUE NOT NULL,
    status TEXT NOT NULL,                  -- 'ok', 'failed' or 'invalid'
    session INTEGER NOT NULL,              -- 1 for the first invocation, 2 for the first resume, ...
    finished_unix REAL NOT NULL,           -- when the row was stored [s since 1970]
    row TEXT NOT NULL                      -- the table row as JSON
);
"""


class SweepStore:
    """Open (or create) the store of ``out_dir`` for a sweep with ``fingerprint``.

    A store holding rows is reused only with ``resume=True`` and only by the same sweep;
    otherwise a :class:`~alpc.errors.ScenarioError` says what to do (an empty one is started
    afresh). An exclusive lock keeps a second sweep out while this one runs. Use as a context
    manager.
    """

    def __init__(self, out_dir, fingerprint: str, n_designs: int, resume: bool):
        self.path = Path(out_dir) / STORE_NAME
        self._lock = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._lock = _lock(self.path.with_suffix(".lock"), out_dir)
            self.db = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
        except (OSError, sqlite3.Error) as exc:
            if self._lock is not None:
                self._lock.close()
            raise ScenarioError(f"--out {out_dir}: cannot create the sweep store there: "
                                f"{_reason(exc, self.path.parent if self.path.parent.is_dir() else None)}") from None
        try:
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")  # durable against a killed process
            self.db.executescript(_SCHEMA)
            meta = dict(self.db.execute("SELECT key, value FROM meta"))
            stored = self.db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            if stored == 0:  # nothing finished yet (e.g. the cluster was unreachable): start afresh
                self.db.execute("DELETE FROM meta")
                meta = {}
            elif not resume:
                raise ScenarioError(f"{out_dir} already holds a sweep ({stored} designs in {STORE_NAME}); pass "
                                    f"--resume to continue it, or choose another --out")
            if meta.get("fingerprint", fingerprint) != fingerprint:
                raise ScenarioError(f"{out_dir} holds a different sweep (other base set, designs or scenario); "
                                    f"resume it with its own spec, or choose another --out")
            if not meta:
                with self.db:
                    self.db.executemany("INSERT INTO meta VALUES (?, ?)", [
                        ("fingerprint", fingerprint), ("designs", str(n_designs)),
                        ("created_unix", repr(time.time()))])
            last = self.db.execute("SELECT value FROM meta WHERE key = 'sessions'").fetchone()
            self.session = int(last[0]) + 1 if last else 1
            self.db.execute("INSERT OR REPLACE INTO meta VALUES ('sessions', ?)", (str(self.session),))
        except sqlite3.OperationalError as exc:  # read-only, full disk, locked: not a damaged file
            self.close()
            raise ScenarioError(f"cannot use the sweep store {self.path}: {_reason(exc, self.path.parent)}; nothing was run: "
                                f"free the disk (or fix the folder) and run the same command with --resume") from None
        except sqlite3.DatabaseError as exc:
            self.close()
            raise ScenarioError(f"{self.path} is not a usable sweep store: {exc}") from None
        except BaseException:
            self.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        if getattr(self, "db", None) is not None:
            self.db.close()
        if self._lock is not None:
            self._lock.close()  # releases the flock
            self._lock = None

    def rows(self) -> dict[int, dict]:
        """Stored rows by position."""
        return {position: json.loads(text) for position, text in
                self.db.execute("SELECT position, row FROM runs ORDER BY position")}

    def add(self, position: int, row: dict) -> None:
        """Store one finished design (one transaction: on a failed write, e.g. a full disk, it is
        rolled back, the rows stored before stay, and a ScenarioError says to resume)."""
        try:
            with self.db:
                self.db.execute("INSERT INTO runs VALUES (?, ?, ?, ?, ?, ?)",
                                (position, row["design_id"], row["status"], self.session, time.time(),
                                 json.dumps(row)))
        except sqlite3.OperationalError as exc:
            stored = self.db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            raise ScenarioError(f"cannot write the sweep store {self.path}: {_reason(exc, self.path.parent)}; the {stored} designs "
                                f"stored before are kept: free the disk (or fix the folder) and run the same "
                                f"command with --resume") from None


def _reason(exc: BaseException, folder=None) -> str:
    """The OS's words for an error: "[Errno 28] No space left on device: 'x'" -> "No space left on
    device". SQLite says "database or disk is full" or "disk I/O error" for a full disk and
    "attempt to write a readonly database" for a read-only one: the OS's words are given for those
    (SQLite's after them) when the folder's file system shows the cause (no free blocks, mounted
    read-only)."""
    import errno

    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror + (f" ({exc.filename})" if exc.filename else "")
    cause = None
    if isinstance(exc, sqlite3.Error):
        code = getattr(exc, "sqlite_errorcode", None)
        if code is not None:
            code &= 0xFF  # the primary code of an extended one (SQLITE_IOERR_WRITE -> SQLITE_IOERR)
        space = _space(folder)
        if code == sqlite3.SQLITE_FULL or (space == "full" and code in (sqlite3.SQLITE_IOERR, None)):
            cause = errno.ENOSPC
        elif space == "read-only" and code in (sqlite3.SQLITE_READONLY, sqlite3.SQLITE_IOERR, sqlite3.SQLITE_CANTOPEN):
            cause = errno.EROFS
    return f"{os.strerror(cause)} (SQLite: {exc})" if cause is not None else str(exc)


def _space(folder) -> str:
    """"full", "read-only" or "" for the file system of ``folder`` (os.statvfs; "" if unknown)."""
    if folder is None or not hasattr(os, "statvfs"):
        return ""
    try:
        stats = os.statvfs(folder)
    except OSError:
        return ""
    if stats.f_flag & getattr(os, "ST_RDONLY", 1):
        return "read-only"
    return "full" if stats.f_bavail == 0 else ""


def _lock(path: Path, out_dir):
    """Hold an exclusive lock on ``path`` while the sweep runs, so two sweeps cannot write one
    store; the kernel releases it when the process ends, however it ends."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return None
    handle = open(path, "a")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise ScenarioError(f"another sweep is running in {out_dir}; wait for it, or choose another --out") from None
    return handle


def check_not_running(out_dir) -> None:
    """Refuse (ScenarioError) when a sweep is running in ``out_dir`` (it holds the store's lock),
    before anything there is removed (``alpc sweep --force``)."""
    path = Path(out_dir) / STORE_NAME
    if path.with_suffix(".lock").exists():
        handle = _lock(path.with_suffix(".lock"), out_dir)
        if handle is not None:
            handle.close()


def read_store(out_dir) -> list[dict]:
    """Every stored run of ``out_dir`` as dicts with position, design_id, status, session,
    finished_unix and row (for inspection and tests)."""
    path = Path(out_dir) / STORE_NAME
    if not path.exists():
        return []
    db = sqlite3.connect(path, timeout=30.0)
    try:
        if not db.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'runs'").fetchone():
            return []  # being created
        cursor = db.execute("SELECT position, design_id, status, session, finished_unix, row FROM runs "
                            "ORDER BY position")
        keys = ("position", "design_id", "status", "session", "finished_unix", "row")
        return [dict(zip(keys, r[:5] + (json.loads(r[5]),))) for r in cursor]
    finally:
        db.close()


def replace_file(path: Path, write) -> None:
    """Write ``path`` through ``write(temporary_path)`` and move it into place atomically."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        if temporary.exists():
            temporary.unlink()
