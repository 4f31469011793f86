"""The lock of a run folder: one training process per run at a time.

``train`` (a new run or ``--resume``) holds ``<run>/train.lock`` while it
writes the run. The file is created with ``O_CREAT | O_EXCL``, so of two
processes only one gets it, and it holds the owner's pid and host name. A
second ``train`` of the same run stops with one line naming that pid. A lock
left by a process that no longer exists (a SIGKILL, a crash of the machine) is
taken over with one line; one whose owner is alive, or on another host (whose
processes cannot be checked from here), is never taken over. The lock is
released when training ends, on Ctrl-C and on errors.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from pathlib import Path
from types import TracebackType

from sb3_mqf.zoo.errors import ZooError

__all__ = ["LOCK", "RunLock", "lock_holder"]

#: The lock file of a run folder.
LOCK = "train.lock"

#: A lock file without a readable pid this many seconds after it was created is left over, not
#: one being written (its owner writes the pid right after creating it).
_UNREADABLE_GRACE_S = 10.0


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


def lock_holder(run_dir: str | Path) -> int | None:
    """The pid of the live process on this host that holds the run's lock, else ``None``."""
    pid, host = _read(Path(run_dir) / LOCK)
    if pid is None:
        return None
    return pid if host not in (None, socket.gethostname()) or _pid_alive(pid) else None


class RunLock:
    """Exclusive lock of a run folder, as a context manager (or :meth:`acquire` / :meth:`release`).

    :param run_dir: the run folder
    :raises ZooError: from :meth:`acquire` when another live process holds the lock
    """

    def __init__(self, run_dir: str | Path):
        self.path = Path(run_dir) / LOCK
        self.held = False

    def acquire(self) -> None:
        """Create the lock file, taking over a stale one; refuse a live one."""
        me = f"{os.getpid()} {socket.gethostname()}\n"
        for _ in range(5):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                self._take_over_if_stale()
                continue
            except OSError as exc:
                raise ZooError(f"cannot create the lock file {self.path}: {exc.strerror}") from None
            with os.fdopen(fd, "w") as f:
                f.write(me)
            self.held = True
            return
        raise ZooError(f"cannot lock {self.path.parent}: its lock file {self.path} keeps changing")

    def _take_over_if_stale(self) -> None:
        pid, host = _read(self.path)
        run = self.path.parent
        if pid is None:
            try:
                age = time.time() - self.path.stat().st_mtime
            except FileNotFoundError:
                return  # released in the meantime: try again
            if age < _UNREADABLE_GRACE_S:
                raise ZooError(f"{run} is being locked by another process right now ({self.path})")
            owner = "no process"
        else:
            if host not in (None, socket.gethostname()):
                raise ZooError(
                    f"{run} is locked by process {pid} on host {host} ({self.path}); if no process "
                    "trains it any more, delete the lock file and try again"
                )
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
        moved, _ = _read(aside)
        if moved != pid:  # a fresh lock was created between reading and moving: put it back
            try:
                os.link(aside, self.path)
            except OSError:
                pass
            aside.unlink(missing_ok=True)
            return
        aside.unlink(missing_ok=True)
        print(f"taking over the stale lock {self.path} (left by {owner})", file=sys.stderr)

    def release(self) -> None:
        """Remove the lock file if this process holds it."""
        if self.held:
            self.held = False
            if _read(self.path)[0] == os.getpid():
                self.path.unlink(missing_ok=True)

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()
