"""The one exception type of the experiment pipeline.

Every mistake a user can make on the command line (an unknown algorithm or env
id, a YAML key the algorithm does not take, a malformed ``--hyperparams``
entry, a folder that is not a run) raises :class:`ZooError` with a one-line
message; :func:`sb3_mqf.zoo.cli.main` prints it to stderr and exits non-zero
without a traceback. Library callers can catch it like any other exception.
"""

from __future__ import annotations

__all__ = ["ZooError"]


class ZooError(Exception):
    """A user error of the experiment pipeline; the message is one line meant for the user."""
