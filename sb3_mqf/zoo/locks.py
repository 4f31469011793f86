"""The lock of a run folder: one training process per run at a time.

``train`` (a new run or ``--resume``) holds ``<run>/train.lock`` while it
writes the run. The file is created with ``O_CREAT | O_EXCL``, so of two
processes only one gets it, and it holds the owner's pid and host name. While
the lock is held, a daemon thread touches the file every :data:`HEARTBEAT_S`
seconds, so its mtime says the owner is alive even where its pid cannot be
checked. A second ``train`` of the same run stops with one line naming that
pid. A stale lock is taken over with one line: on this host, one whose process
no longer exists (a SIGKILL, a crash of the machine); from another host (a
Ray task retried on another node of a shared file system), one whose mtime is
older than :data:`STALE_AFTER_S`. That compares the other host's mtime with
the local clock, so the hosts' clocks are assumed in sync (as NTP keeps them
on clusters). The lock is released when training ends, on Ctrl-C and on
errors.
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time
from pathlib import Path
from types import TracebackType

from sb3_mqf.zoo.errors import ZooError

__all__ = ["HEARTBEAT_S", "LOCK", "STALE_AFTER_S", "RunLock"]

#: The lock file of a run folder.
LOCK = "train.lock"

#: Seconds between two touches of a held lock file (read at each beat, so tests can shorten it).
HEARTBEAT_S = 30.0

#: A lock of another host whose mtime is older than this many seconds is stale: its owner missed
#: four heartbeats, so it (or its machine) is gone.
STALE_AFTER_S = 4 * HEARTBEAT_S

#: A lock file without a readable pid this many seconds after it was created is left over, not
#: one being written (its owner writes the pid right after creating it).
_UNREADABLE_GRACE_S = 10.0

#: The name of the heartbeat threads.
_THREAD = "sb3-mqf lock heartbeat"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def _read(path: Path) -> tuple[int | None, str | None]:
    """``(pid, host)`` of a lock file; ``(None, None)`` when it holds neither (or is gone)."""
    try:
        words = path.read_text().split()
    except (FileNotFoundError, UnicodeDecodeError):
        return None, None
    if not words or not words[0].isdigit():
        return None, None
    return int(words[0]), (words[1] if len(words) > 1 else None)


def _age(path: Path) -> float | None:
    """Seconds since the lock file was last touched; ``None`` when it is gone."""
    try:
        return time.time() - path.stat().st_mtime
    except FileNotFoundError:
        return None


def _foreign(host: str | None) -> bool:
    """Whether a lock's host is another one (a lock without a host is from before hosts, local)."""
    return host not in (None, socket.gethostname())


class RunLock:
    """Exclusive lock of a run folder, as a context manager (or :meth:`acquire` / :meth:`release`),
    and who holds it (:meth:`owner`).

    :param run_dir: the run folder (:meth:`RunFolder.lock <sb3_mqf.zoo.run_folder.RunFolder.lock>`)
    :raises ZooError: from :meth:`acquire` when another live process holds the lock
    """

    def __init__(self, run_dir: str | Path):
        self.path = Path(run_dir) / LOCK
        self.held = False
        self._stop = threading.Event()
        self._heartbeat: threading.Thread | None = None

    def owner(self) -> tuple[int, str | None] | None:
        """``(pid, host)`` of the holder of the lock, else ``None``.

        A holder is a live process of this host, or one of another host whose
        heartbeat is fresh (its pid cannot be checked from here).
        """
        pid, host = _read(self.path)
        if pid is None:
            return None
        if _foreign(host):
            age = _age(self.path)
            return (pid, host) if age is not None and age <= STALE_AFTER_S else None
        return (pid, host) if _pid_alive(pid) else None

    def holder(self) -> int | None:
        """The pid of the holder of the lock (see :meth:`owner`), else ``None``."""
        owner = self.owner()
        return None if owner is None else owner[0]

    def wait_for_foreign(self, poll_s: float = 5.0) -> tuple[int, str | None] | None:
        """Wait while another host's lock on the run still has a fresh heartbeat, at most until it
        would be stale; return the holder then (``None``: free, or stale and ready to be taken over).

        A Ray task retried on another node comes within seconds of its node's death, before the dead
        owner's lock goes stale; waiting here turns that retry into a take-over instead of a refusal.
        """
        deadline = time.monotonic() + STALE_AFTER_S + HEARTBEAT_S
        owner = self.owner()
        while owner is not None and _foreign(owner[1]) and time.monotonic() < deadline:
            time.sleep(poll_s)
            owner = self.owner()
        return owner

    def acquire(self) -> None:
        """Create the lock file, taking over a stale one; refuse a live one."""
        me = f"{os.getpid()} {socket.gethostname()}\n"
        for _ in range(5):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                if self.path.is_dir():
                    raise ZooError(
                        f"{self.path} is a folder, not a lock file: remove it (no sb3-mqf process makes one)"
                    ) from None
                self._take_over_if_stale()
                continue
            except OSError as exc:
                raise ZooError(f"cannot create the lock file {self.path}: {exc.strerror}") from None
            try:
                with os.fdopen(fd, "w") as f:
                    f.write(me)
            except OSError as exc:  # a full disk: leave no empty lock behind for the next try to wait on
                self.path.unlink(missing_ok=True)
                raise ZooError(f"cannot write the lock file {self.path}: {exc.strerror}") from None
            self.held = True
            self._stop.clear()
            self._heartbeat = threading.Thread(target=self._beat, name=_THREAD, daemon=True)
            self._heartbeat.start()
            return
        raise ZooError(f"cannot lock {self.path.parent}: its lock file {self.path} keeps changing")

    def _beat(self) -> None:
        """Touch the lock file until released, so other hosts see its owner is alive."""
        while not self._stop.wait(HEARTBEAT_S):
            try:
                os.utime(self.path)
            except OSError:  # gone or unreachable for now: the next beat tries again
                pass

    def _take_over_if_stale(self) -> None:
        pid, host = _read(self.path)
        run = self.path.parent
        if pid is None:
            age = _age(self.path)
            if age is None:
                return  # released in the meantime: try again
            if age < _UNREADABLE_GRACE_S:
                raise ZooError(f"{run} is being locked by another process right now ({self.path})")
            owner = "no process"
        elif _foreign(host):
            age = _age(self.path)
            if age is None:
                return
            if age <= STALE_AFTER_S:
                raise ZooError(
                    f"{run} is locked by process {pid} on host {host} ({self.path}); it is taken over "
                    f"automatically once its heartbeat stops for {STALE_AFTER_S:g} s, or delete the "
                    "lock file if no process trains it any more"
                )
            owner = f"process {pid} on host {host}, no heartbeat for {age:.0f} s"
        else:
            if _pid_alive(pid):
                raise ZooError(
                    f"{run} is in use: process {pid} is training it (lock {self.path}); wait for it to "
                    "end or stop it"
                )
            owner = f"process {pid}, which no longer exists"
        # Move the stale file aside first: of two processes taking it over, only one moves it.
        aside = self.path.with_name(f".{LOCK}.stale.{os.getpid()}")
        try:
            os.replace(self.path, aside)
        except FileNotFoundError:
            return
        # A fresh lock created, or a foreign one touched, between reading and moving: put it back.
        age = _age(aside)
        if _read(aside) != (pid, host) or (_foreign(host) and age is not None and age <= STALE_AFTER_S):
            try:
                os.link(aside, self.path)
            except OSError:
                pass
            aside.unlink(missing_ok=True)
            return
        aside.unlink(missing_ok=True)
        print(f"taking over the stale lock {self.path} (left by {owner})", file=sys.stderr)

    def release(self) -> None:
        """Stop the heartbeat and remove the lock file if this process holds it."""
        if self.held:
            self.held = False
            self._stop.set()
            if self._heartbeat is not None:
                self._heartbeat.join()
                self._heartbeat = None
            if _read(self.path)[0] == os.getpid():
                self.path.unlink(missing_ok=True)

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()
