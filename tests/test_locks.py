"""The run lock across hosts: a heartbeat keeps it fresh, a lock whose heartbeat stopped is taken over.

Real lock files in ``tmp_path``; a lock of another host is a file holding another host name.
"""

from __future__ import annotations

import os
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest

from sb3_mqf.zoo import locks
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.locks import LOCK, RunLock

FOREIGN = "some-other-node"


def _foreign_lock(run: Path, age_s: float, pid: int = 4242) -> Path:
    """A lock file of process ``pid`` on another host, last touched ``age_s`` seconds ago."""
    path = run / LOCK
    path.write_text(f"{pid} {FOREIGN}\n")
    then = time.time() - age_s
    os.utime(path, (then, then))
    return path


def _heartbeats() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == locks._THREAD]


def test_a_foreign_lock_without_heartbeat_is_taken_over(tmp_path, capsys):
    path = _foreign_lock(tmp_path, age_s=10 * locks.STALE_AFTER_S)
    with RunLock(tmp_path):
        assert path.read_text().split() == [str(os.getpid()), socket.gethostname()]
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"taking over the stale lock {path} (left by process 4242 on host {FOREIGN}")
        assert "no heartbeat for" in err and "\n" not in err
    assert not path.exists()


def test_a_foreign_lock_with_a_fresh_heartbeat_is_refused(tmp_path):
    path = _foreign_lock(tmp_path, age_s=1)
    with pytest.raises(ZooError) as exc:
        RunLock(tmp_path).acquire()
    message = str(exc.value)
    assert "\n" not in message
    assert f"process 4242 on host {FOREIGN} ({path})" in message
    assert "taken over automatically once its heartbeat stops" in message
    assert path.read_text() == f"4242 {FOREIGN}\n"  # left alone


def test_lock_holder_agrees_with_the_heartbeat(tmp_path):
    assert RunLock(tmp_path).holder() is None
    _foreign_lock(tmp_path, age_s=1)
    assert RunLock(tmp_path).holder() == 4242
    _foreign_lock(tmp_path, age_s=10 * locks.STALE_AFTER_S)
    assert RunLock(tmp_path).holder() is None


def test_a_dead_local_process_loses_its_lock_whatever_its_mtime(tmp_path, capsys):
    dead = subprocess.Popen(["true"])
    dead.wait()
    path = tmp_path / LOCK
    path.write_text(f"{dead.pid} {socket.gethostname()}\n")  # fresh mtime, but no such process
    assert RunLock(tmp_path).holder() is None
    with RunLock(tmp_path):
        assert f"left by process {dead.pid}, which no longer exists" in capsys.readouterr().err


def test_the_heartbeat_refreshes_the_mtime_and_ends_on_release(tmp_path, monkeypatch):
    monkeypatch.setattr(locks, "HEARTBEAT_S", 0.05)
    lock = RunLock(tmp_path)
    lock.acquire()
    (beat,) = _heartbeats()
    assert beat.daemon  # never keeps the process alive
    then = time.time() - 1000
    os.utime(lock.path, (then, then))
    deadline = time.monotonic() + 5
    while time.time() - lock.path.stat().st_mtime > 60 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert time.time() - lock.path.stat().st_mtime < 60
    assert RunLock(tmp_path).holder() == os.getpid()
    lock.path.unlink()  # a file gone under the heartbeat does not stop it with an error
    time.sleep(0.15)
    assert beat.is_alive()
    lock.path.write_text(f"{os.getpid()} {socket.gethostname()}\n")
    lock.release()
    assert not beat.is_alive() and not _heartbeats()


def test_release_removes_the_file_and_the_lock_can_be_taken_again(tmp_path, monkeypatch):
    monkeypatch.setattr(locks, "HEARTBEAT_S", 0.05)
    lock = RunLock(tmp_path)
    lock.acquire()
    with pytest.raises(ZooError, match="is in use"):
        RunLock(tmp_path).acquire()
    lock.release()
    assert not lock.path.exists()
    with RunLock(tmp_path) as again:
        assert again.held and lock.path.read_text().split()[0] == str(os.getpid())
    assert not lock.path.exists() and not _heartbeats()


def test_a_retry_waits_for_a_foreign_heartbeat_to_stop(tmp_path, monkeypatch):
    """A Ray retry on another node comes before the dead node's lock is stale: it waits, not fails."""
    monkeypatch.setattr(locks, "STALE_AFTER_S", 0.6)
    monkeypatch.setattr(locks, "HEARTBEAT_S", 0.2)
    _foreign_lock(tmp_path, age_s=0.3)
    start = time.monotonic()
    assert RunLock(tmp_path).wait_for_foreign(poll_s=0.05) is None  # stale by now
    assert 0.2 < time.monotonic() - start < 2.0
    with RunLock(tmp_path):  # and the retry takes it over
        pass
    # a live holder on this host is returned at once, without waiting
    with RunLock(tmp_path):
        start = time.monotonic()
        assert RunLock(tmp_path).wait_for_foreign() == (os.getpid(), socket.gethostname())
        assert time.monotonic() - start < 0.5
