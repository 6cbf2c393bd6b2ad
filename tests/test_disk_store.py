"""envs/disk_store.SqliteStore: the SQLite file behind perception's detection cache and MiniThor's pose answers."""

import os
import sqlite3

import pytest

from envs.disk_store import SqliteStore


def open_store(directory, format=1, timeout=5.0, namespace=None):
    return SqliteStore(directory, "test", namespace or {"a": 1}, format, what="test store", fix="or not",
                       fallback="computed instead", timeout=timeout)  # fmt: skip


def test_file_named_by_namespace_and_refused_for_another_format(tmp_path):
    store = open_store(tmp_path)
    store.put_many({b"k": b"v"})
    assert open_store(tmp_path).get_many([b"k", b"x"]) == {b"k": b"v"}
    assert open_store(tmp_path, namespace={"a": 2}).path != store.path and store.path.parent == tmp_path
    with pytest.raises(ValueError, match="another version of its code"):
        open_store(tmp_path, format=2)  # same namespace, so the same file, but written by format 1


def test_opening_a_file_needs_no_write_lock(tmp_path):
    """Runs open the shared file at start-up; another run busy writing must not stall them."""
    store = open_store(tmp_path)
    writer = sqlite3.connect(store.path, isolation_level=None)
    writer.execute("BEGIN IMMEDIATE")  # holds the write lock
    writer.execute("INSERT INTO entries VALUES (x'01', x'02')")
    other = open_store(tmp_path, timeout=0.1)
    assert other.get_many([b"\x01"]) == {} and not other.failed  # not committed yet
    writer.execute("COMMIT")
    assert other.get_many([b"\x01"]) == {b"\x01": b"\x02"}


def test_a_failure_switches_the_store_off_and_releases_its_lock(tmp_path):
    store = open_store(tmp_path)
    with pytest.warns(UserWarning, match="switched off for this run"):
        store.put_many({b"k": object()})  # not bytes: fails inside the write transaction
    assert store.failed and store.get_many([b"k"]) == {} and len(store) == 0
    store.put_many({b"k": b"v"})  # off: stores nothing, raises nothing
    other = open_store(tmp_path, timeout=0.1)
    other.put_many({b"j": b"w"})
    assert not other.failed and other.get_many([b"j", b"k"]) == {b"j": b"w"}


def test_switching_off_releases_a_lock_the_failure_left_held(tmp_path):
    """A write lock left held by a failed run would make every other run's writers wait out their timeout."""
    store, other = open_store(tmp_path), open_store(tmp_path, timeout=0.1)
    store._connection().execute("BEGIN IMMEDIATE")  # as a failure mid-transaction can leave it
    with pytest.warns(UserWarning, match="switched off"):
        store.off(sqlite3.OperationalError("disk I/O error"))
    other.put_many({b"j": b"w"})
    assert not other.failed and other.get_many([b"j"]) == {b"j": b"w"}


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_parent_and_forked_child_each_use_their_own_connection(tmp_path):
    store = open_store(tmp_path)
    store.put_many({b"parent": b"1"})
    pid = os.fork()
    if pid == 0:  # the child: reads the parent's entry, writes its own, through a connection of its own
        ok = store.get_many([b"parent"]) == {b"parent": b"1"}
        store.put_many({b"child": b"2"})
        os._exit(0 if ok and not store.failed and store._pid == os.getpid() else 1)
    assert os.waitpid(pid, 0)[1] == 0
    assert store.get_many([b"child"]) == {b"child": b"2"}
    store.put_many({b"after": b"3"})
    assert not store.failed and len(store) == 3 and store._pid == os.getpid()
