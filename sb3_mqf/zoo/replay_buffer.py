"""``replay_buffer.npz``: the filled part of an SB3 replay buffer, for checkpoints.

SB3's ``save_replay_buffer`` pickles the whole buffer object, its arrays at
their preallocated size (``buffer_size`` rows, however few are filled): 68 MB
for MQF on 2A2L after 600 steps. This format keeps only the rows written so
far (all of them once the buffer is full) as ``.npy`` members of an
uncompressed npz, plus a JSON header (``pos``, ``full``, the buffer's class,
size and array shapes, and the model's step counter at the save, which pairs
a buffer with its checkpoint). Loading fills the rows of the model's own,
freshly allocated buffer and sets ``pos`` and ``full``, so a resumed run
samples from exactly the buffer it saved; rows past ``pos`` of a buffer that
is not full were never written and stay zero. Nothing is unpickled.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.errors import DamagedFileError, ZooError, one_line

__all__ = [
    "buffer_steps",
    "load_replay_buffer",
    "restore_replay_buffer",
    "save_replay_buffer",
    "storage_arrays",
]

FORMAT = "sb3_mqf.replay_buffer.v1"
_HEADER = "__header__"
_SEP = "::"  # joins a dict attribute's name and key (dict observations)


def storage_arrays(buffer: Any) -> dict[str, np.ndarray]:
    """The buffer's storage: every array attribute with one row per buffer slot (dict attributes by key)."""
    size = int(buffer.buffer_size)
    out: dict[str, np.ndarray] = {}
    for name, value in vars(buffer).items():
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == size:
            out[name] = value
        elif isinstance(value, dict) and value:
            arrays = {k: v for k, v in value.items() if isinstance(v, np.ndarray) and v.shape[:1] == (size,)}
            if len(arrays) == len(value):
                out.update({f"{name}{_SEP}{k}": v for k, v in arrays.items()})
    return out


def _filled_rows(buffer: Any) -> int:
    if buffer.full:
        return int(buffer.buffer_size)
    # With optimize_memory_usage the row at pos already holds the last next-observation.
    extra = 1 if getattr(buffer, "optimize_memory_usage", False) else 0
    return min(int(buffer.pos) + extra, int(buffer.buffer_size))


def save_replay_buffer(buffer: Any, path: str | Path, num_timesteps: int) -> None:
    """Write the filled rows of ``buffer`` and its header to ``path`` (an ``.npz``).

    :param buffer: an SB3 ``ReplayBuffer`` (or subclass)
    :param path: the file to write (the caller makes the write atomic)
    :param num_timesteps: the model's SB3 step counter, recorded to pair the buffer with its checkpoint
    """
    rows = _filled_rows(buffer)
    arrays = storage_arrays(buffer)
    header = {
        "format": FORMAT,
        "class": type(buffer).__name__,
        "buffer_size": int(buffer.buffer_size),
        "n_envs": int(buffer.n_envs),
        "pos": int(buffer.pos),
        "full": bool(buffer.full),
        "rows": rows,
        "num_timesteps": int(num_timesteps),
        "arrays": {name: [list(a.shape[1:]), a.dtype.str] for name, a in arrays.items()},
    }
    with open(path, "wb") as f:
        # numpy's stub checks every ** value against savez's allow_pickle: bool too
        np.savez(f, **{_HEADER: np.array(json.dumps(header))}, **{k: a[:rows] for k, a in arrays.items()})  # type: ignore[arg-type]


def _header(data: Any, path: Path) -> dict[str, Any]:
    header = json.loads(str(data[_HEADER]))
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ValueError(f"not a {FORMAT} file")
    return header


def buffer_steps(path: str | Path) -> int:
    """The step counter recorded in a replay buffer file (reads its header only).

    :raises DamagedFileError: when the file cannot be read
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            return int(_header(data, path)["num_timesteps"])
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        raise DamagedFileError(path, f"{type(exc).__name__}: {exc}") from None


def load_replay_buffer(buffer: Any, path: str | Path) -> int:
    """Fill ``buffer`` (freshly allocated by the model) from ``path``; returns the recorded step counter.

    :raises DamagedFileError: unreadable file
    :raises ZooError: a buffer of another shape or class (not this run's)
    """
    path = Path(path)
    targets = storage_arrays(buffer)
    try:
        with np.load(path, allow_pickle=False) as data:
            header = _header(data, path)
            mine = {name: [list(a.shape[1:]), a.dtype.str] for name, a in targets.items()}
            expected = (type(buffer).__name__, int(buffer.buffer_size), int(buffer.n_envs), mine)
            found = (header["class"], header["buffer_size"], header["n_envs"], header["arrays"])
            if found != expected:
                raise ZooError(
                    f"{path} is a replay buffer of another shape ({found[0]}, {found[1]} x {found[2]}) than "
                    f"this run's ({expected[0]}, {expected[1]} x {expected[2]}); delete it to resume with "
                    "an empty replay buffer"
                )
            rows = int(header["rows"])
            for name, target in targets.items():
                saved = data[name]
                if saved.shape != (rows, *target.shape[1:]):
                    raise ValueError(f"{name} has {saved.shape[0]} rows, the header says {rows}")
                target[:rows] = saved
    except (KeyboardInterrupt, MemoryError, ZooError):
        raise
    except Exception as exc:
        raise DamagedFileError(path, f"{type(exc).__name__}: {exc}") from None
    buffer.pos, buffer.full = int(header["pos"]), bool(header["full"])
    return int(header["num_timesteps"])


def restore_replay_buffer(model: Any, path: Path) -> None:
    """Fill ``model``'s replay buffer from ``path``: a ``replay_buffer.npz``, or SB3's pickle of the
    whole buffer (``replay_buffer.pkl``, as runs wrote it before this format).

    :raises DamagedFileError: when the file cannot be read
    """
    if path.suffix == ".npz":
        load_replay_buffer(model.replay_buffer, path)
        return
    try:
        model.load_replay_buffer(path)
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        raise DamagedFileError(path, one_line(exc)) from None
