"""The exception types of the experiment pipeline.

Every mistake a user can make on the command line (an unknown algorithm or env
id, a YAML key the algorithm does not take, a malformed ``--hyperparams``
entry, a folder that is not a run, a damaged file) raises :class:`ZooError`
with a one-line message; :func:`sb3_mqf.zoo.cli.main` prints it to stderr and
exits non-zero without a traceback. Library callers can catch it like any
other exception.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from pathlib import Path

__all__ = ["DamagedFileError", "RunFailedError", "ZooError", "did_you_mean", "one_line"]

#: the longest message :func:`one_line` keeps of an exception
MESSAGE_CHARS = 300


class ZooError(Exception):
    """A user error of the experiment pipeline; the message is one line meant for the user."""


class RunFailedError(ZooError):
    """A run that stopped because training went wrong (a non-finite loss); its folder, marked
    ``status: failed``, is kept as the record of what happened."""


class DamagedFileError(ZooError):
    """A run's file that cannot be read (truncated, corrupt, or not what its name says).

    :param path: the file
    :param reason: what is wrong with it (one line)
    :param advice: what the user can do (one line)
    """

    def __init__(self, path: str | Path, reason: str, advice: str = ""):
        self.path = Path(path)
        self.reason = " ".join(str(reason).split())[:200]
        self.advice = advice
        super().__init__(f"{self.path} is damaged ({self.reason})" + (f"; {advice}" if advice else ""))

    def with_advice(self, advice: str) -> DamagedFileError:
        """The same damage with other advice."""
        return DamagedFileError(self.path, self.reason, advice)


def one_line(exc: BaseException) -> str:
    """``exc`` for a one-line message: ``Type: message``, whitespace collapsed and the message cut
    at ``MESSAGE_CHARS``; a :class:`ZooError` is its message alone, already written for the user.

    Libraries' errors (SB3's, Optuna's, a database driver's, an env's) span lines and their type
    often says more than their text (``KeyError: 'x'``).
    """
    text = " ".join(str(exc).split())[:MESSAGE_CHARS]
    if isinstance(exc, ZooError):
        return text or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """``" (did you mean X?)"`` for the closest of ``known`` to a misspelled ``name``, else ``""``."""
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean {close[0]}?)" if close else ""
