"""An SQLite file of bytes keys -> bytes values that the runs on one machine share, for exact caches of pure
functions: perception's detections (perception/cache.py) and MiniThor's GetInteractablePoses answers
(envs/pose_store.py). The caller packs and unpacks the values; the file is named by a digest of what they depend on.
"""

import hashlib
import json
import os
import sqlite3
import warnings
import weakref
from pathlib import Path

_OPEN = weakref.WeakSet()  # the stores of this process, closed before a fork (see SqliteStore._close)


def _close_before_fork():
    for store in list(_OPEN):
        store._close()


os.register_at_fork(before=_close_before_fork)


def cache_dir(kind: str) -> Path:
    """Where a machine's shared caches live: $THOR_PICKUP_CACHE, else $XDG_CACHE_HOME/thor-pickup/<kind>
    (~/.cache/thor-pickup/<kind>). The callers name their files apart, so one directory can hold them all."""
    if os.environ.get("THOR_PICKUP_CACHE"):
        return Path(os.environ["THOR_PICKUP_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "thor-pickup" / kind


class SqliteStore:
    """The file `directory`/`prefix`-<digest of `namespace`>.sqlite, shared by concurrent processes (WAL journal; a
    writer waits up to `timeout` s for another). Entries are never evicted: delete the file (with its -wal and -shm
    files) to reclaim the space. On a cluster, give each node a local directory: SQLite's locks are not reliable on
    network file systems.

    `namespace` holds everything the values depend on besides their keys, so that other settings get another file. It
    and `format` are also written into the file when it is created and checked whenever it is opened, so that a file
    written for other settings, or by another version of the caller's format, is refused. `what` names the
    store in messages ("perception cache"), `fix` says what else the user can do when it cannot be opened, and
    `fallback` what happens when it fails mid-run. Opening raises ValueError with that message.

    A failure mid-run (disk full, a lock held too long, a damaged page or entry) costs the cache, not the run: off()
    says so once, and from then on get_many finds nothing and put_many stores nothing.
    """

    def __init__(self, directory, prefix: str, namespace: dict, format: int, what: str, fix: str, fallback: str,
                 timeout=120.0):  # fmt: skip
        self.settings, self.format = json.dumps(namespace, sort_keys=True, default=str), str(format)
        digest = hashlib.blake2b(self.settings.encode(), digest_size=8).hexdigest()
        self.path = Path(directory).expanduser() / f"{prefix}-{digest}.sqlite"
        self.what, self.fix, self.fallback, self.timeout = what, fix, fallback, timeout
        self.failed = None  # the error that switched the store off during a run
        self._db, self._pid = None, None
        self._connection()
        _OPEN.add(self)

    def _close(self):
        """Close the connection; the next call opens another. Run before every fork: SQLite's connections and its
        per-process lock records must not cross one, so parent and child each open their own afterwards."""
        if self._db is not None and self._pid == os.getpid():
            try:
                self._db.close()
            except sqlite3.Error:  # in use by another thread: leave it to that thread
                return
        self._db, self._pid = None, None

    def _connection(self):
        """The open connection, opened on first use in this process."""
        if self._pid == os.getpid():
            return self._db
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(self.path, timeout=self.timeout, isolation_level=None)  # autocommit; BEGIN below
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")  # WAL: a crash may lose the last entries, never corrupt
            self._db.execute("CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT)")
            self._db.execute("CREATE TABLE IF NOT EXISTS entries (key BLOB PRIMARY KEY, value BLOB) WITHOUT ROWID")
            stored = dict(self._db.execute("SELECT name, value FROM meta"))
            if not stored:  # a new file: its first opener writes the settings (later ones only read: no write lock)
                self._db.execute("INSERT OR IGNORE INTO meta VALUES ('settings', ?)", (self.settings,))
                self._db.execute("INSERT OR IGNORE INTO meta VALUES ('format', ?)", (self.format,))
                stored = dict(self._db.execute("SELECT name, value FROM meta"))
        except (OSError, sqlite3.Error) as e:
            raise ValueError(
                f"{self.what} {self.path}: {e} (if it is corrupt: stop the runs that use it, then delete it with its "
                f"-wal and -shm files; {self.fix})"
            ) from None
        if stored != {"settings": self.settings, "format": self.format}:
            raise ValueError(
                f"{self.what} {self.path} was written for other settings or by another version of its code: stop the "
                f"runs that use it, then delete it with its -wal and -shm files"
            )
        self._pid = os.getpid()
        return self._db

    def off(self, error):
        self.failed = f"{type(error).__name__}: {error}"
        self._close()  # releases any lock the failure left held, which would stall the other runs' writers
        warnings.warn(f"{self.what} {self.path} switched off for this run ({self.failed}); {self.fallback}")

    def get_many(self, keys) -> dict:
        """{key: value} for the keys that are stored."""
        keys = list(dict.fromkeys(keys))
        if not keys or self.failed:
            return {}
        try:
            rows = (
                self._connection()
                .execute(f"SELECT key, value FROM entries WHERE key IN ({','.join('?' * len(keys))})", keys)
                .fetchall()
            )
        except (sqlite3.Error, ValueError) as e:
            self.off(e)
            return {}
        return {bytes(k): bytes(v) for k, v in rows}

    def put_many(self, items: dict) -> None:
        """Store {key: value} in one transaction (a key another process stored first is kept as it is)."""
        if not items or self.failed:
            return
        try:
            db = self._connection()
            db.execute("BEGIN IMMEDIATE")
            try:
                db.executemany("INSERT OR IGNORE INTO entries VALUES (?, ?)", list(items.items()))
                db.execute("COMMIT")
            except BaseException:
                if db.in_transaction:  # after a full disk or an I/O error SQLite may have rolled back already
                    db.execute("ROLLBACK")
                raise
        except (sqlite3.Error, ValueError) as e:
            self.off(e)

    def __len__(self):
        """The number of entries; 0 once the store is off."""
        if self.failed:
            return 0
        try:
            return self._connection().execute("SELECT COUNT(*) FROM entries").fetchone()[0]
        except (sqlite3.Error, ValueError) as e:
            self.off(e)
            return 0

    def size_mb(self) -> float:
        """The file's size with its write-ahead log, MB (nan when they cannot be read: a figure to log, not to crash
        a run on)."""
        try:
            return sum(os.path.getsize(f) for f in (self.path, f"{self.path}-wal") if os.path.exists(f)) / 2**20
        except OSError:  # e.g. the -wal file checkpointed away between exists() and getsize()
            return float("nan")
