"""Checkpoints of a run: writing them, and finding the one to resume from.

A checkpoint is ``checkpoint.zip`` (SB3's model file: weights, optimiser
state, step counter) and ``replay_buffer.npz`` (:mod:`~sb3_mqf.zoo.replay_buffer`;
it records the step counter too, so a model and a buffer are paired by
their step). Writing one first moves the current pair to
``checkpoint.prev.zip`` / ``replay_buffer.prev.npz``, so a run always keeps
its previous good checkpoint; every file is written to a temporary file and
moved into place with ``os.replace``, so a kill at any moment leaves complete
files only.

``--resume`` (:func:`resume_candidates`, :func:`load_for_resume`) tries the
latest checkpoint, then the previous one, and says why when it skips one. A
damaged file (truncated, corrupt) becomes a :class:`DamagedFileError` naming
it, never a traceback.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sb3_mqf.zoo.errors import DamagedFileError, ZooError, one_line
from sb3_mqf.zoo.replay_buffer import buffer_steps, load_replay_buffer, save_replay_buffer
from sb3_mqf.zoo.run_folder import (
    CHECKPOINT,
    CHECKPOINT_PREV,
    LEGACY_REPLAY_BUFFER,
    REPLAY_BUFFER,
    REPLAY_BUFFER_PREV,
    atomic_write,
    damaged_name,
    history_file,
    temporary_path,
)

__all__ = [
    "checkpoint_steps",
    "discard_replay_buffers",
    "drop_history_after",
    "history",
    "load_algorithm",
    "load_for_resume",
    "resume_candidates",
    "save_checkpoint",
    "save_history",
]

_HISTORY_RE = re.compile(r"^rl_model_(\d+)_steps\.zip$")


def load_algorithm(cls: type, path: str | Path, advice: str = "", **kwargs: Any) -> Any:
    """``cls.load(path, **kwargs)``, with a damaged or foreign file as one :class:`DamagedFileError`.

    :param cls: the algorithm class
    :param path: the model file
    :param advice: what the user can do about a damaged file (for the message)
    """
    from sb3_mqf.common.utils import WrongAlgorithmError

    try:
        return cls.load(path, **kwargs)  # type: ignore[attr-defined]
    except (KeyboardInterrupt, MemoryError, ZooError):
        raise
    except WrongAlgorithmError as exc:
        raise ZooError(f"{exc}; the run's config.yml names another algorithm than its model's") from None
    except Exception as exc:  # SB3 raises AssertionError, ValueError, KeyError, BadZipFile, pickle errors...
        if "spaces do not match" in str(exc):  # an intact model, an env of other spaces
            raise ZooError(
                f"{path} was trained on an env of other spaces than the one the run's config.yml builds "
                f"({one_line(exc)}): the config names another env or other env_kwargs than the model's"
            ) from None
        raise DamagedFileError(path, one_line(exc), advice) from None


def checkpoint_steps(path: str | Path) -> int:
    """The SB3 step counter of a model file (reads and checks all of it, without building the model).

    :raises DamagedFileError: when the file cannot be read
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    try:
        data, _, _ = load_from_zip_file(path, device="cpu", load_data=True)
        return int(data["num_timesteps"])  # type: ignore[index]
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        raise DamagedFileError(path, one_line(exc)) from None


def save_checkpoint(
    model: Any, run_dir: str | Path, model_path: str | Path | None = None, replay_buffer: bool = True
) -> None:
    """Write a checkpoint (and the model to ``model_path`` if given), keeping the previous one.

    ``replay_buffer=False`` writes the model only (the end of a run that does not keep its buffer).

    The new model and buffer are written completely to temporary files before
    anything is moved; then the current pair becomes the previous pair and the
    new files take their place. A kill between any two steps leaves at least
    one complete pair whose model and buffer have the same step counter.
    """
    run_dir = Path(run_dir)
    steps = int(model.num_timesteps)
    buffer = getattr(model, "replay_buffer", None)
    pending: list[tuple[Path, Path]] = []
    try:
        if buffer is not None and replay_buffer:
            pending.append(
                _write_tmp(run_dir / REPLAY_BUFFER, lambda p: save_replay_buffer(buffer, p, steps))
            )
        pending.append(_write_tmp(run_dir / CHECKPOINT, model.save))
        for current, previous in ((CHECKPOINT, CHECKPOINT_PREV), (REPLAY_BUFFER, REPLAY_BUFFER_PREV)):
            if (run_dir / current).exists():
                os.replace(run_dir / current, run_dir / previous)
        for tmp, final in pending:
            os.replace(tmp, final)
    finally:
        for tmp, _ in pending:
            tmp.unlink(missing_ok=True)
    (run_dir / LEGACY_REPLAY_BUFFER).unlink(missing_ok=True)  # superseded by replay_buffer.npz
    if model_path is not None:
        atomic_write(model_path, model.save)


def history(run_dir: str | Path) -> list[tuple[int, Path]]:
    """The run's ``rl_model_<N>_steps.zip`` files as ``(N, path)``, N (environment steps) ascending."""
    found = ((_HISTORY_RE.match(p.name), p) for p in Path(run_dir).iterdir() if p.is_file())
    return sorted((int(m.group(1)), p) for m, p in found if m)


def save_history(run_dir: str | Path, env_steps: int, keep: int) -> Path:
    """Copy ``checkpoint.zip`` to ``rl_model_<env_steps>_steps.zip`` (atomically), keeping the last ``keep``.

    :param keep: how many history files to keep (0: all of them)
    """
    run_dir = Path(run_dir)
    path = run_dir / history_file(env_steps)
    atomic_write(path, lambda tmp: shutil.copyfile(run_dir / CHECKPOINT, tmp))
    if keep > 0:
        for _, old in history(run_dir)[:-keep]:
            old.unlink(missing_ok=True)
    return path


def drop_history_after(run_dir: str | Path, env_steps: int) -> None:
    """Remove history files saved after ``env_steps`` (by a killed run, past the checkpoint it resumes from)."""
    for steps, path in history(run_dir):
        if steps > env_steps:
            path.unlink(missing_ok=True)


def _write_tmp(path: Path, write: Callable[[Path], Any]) -> tuple[Path, Path]:
    tmp = temporary_path(path)
    try:
        write(tmp)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp, path


def discard_replay_buffers(run_dir: str | Path) -> None:
    """Remove the replay buffers and the previous checkpoint (at the end of a completed run)."""
    for name in (REPLAY_BUFFER, REPLAY_BUFFER_PREV, LEGACY_REPLAY_BUFFER, CHECKPOINT_PREV):
        (Path(run_dir) / name).unlink(missing_ok=True)


def resume_candidates(run_dir: str | Path) -> list[Path]:
    """The run's checkpoints, latest first (``checkpoint.zip``, ``checkpoint.prev.zip``, those that exist)."""
    return [Path(run_dir) / n for n in (CHECKPOINT, CHECKPOINT_PREV) if (Path(run_dir) / n).is_file()]


def _buffer_of(checkpoint: Path, steps: int) -> Path | None:
    """The replay buffer file saved with ``checkpoint`` (the one of the same step), if there is one.

    :raises DamagedFileError: when the buffer that belongs to it is damaged
    """
    run_dir, latest = checkpoint.parent, checkpoint.name == CHECKPOINT
    for name in (REPLAY_BUFFER, REPLAY_BUFFER_PREV):
        path = run_dir / name
        if not path.is_file():
            continue
        try:
            if buffer_steps(path) == steps:
                return path
        except DamagedFileError:
            if name == (REPLAY_BUFFER if latest else REPLAY_BUFFER_PREV):
                raise
    legacy = run_dir / LEGACY_REPLAY_BUFFER
    return legacy if latest and legacy.is_file() else None


def _restore_buffer(model: Any, path: Path) -> None:
    if path.suffix == ".npz":
        load_replay_buffer(model.replay_buffer, path)
        return
    try:  # a run written before replay_buffer.npz: SB3's pickle
        model.load_replay_buffer(path)
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        raise DamagedFileError(path, one_line(exc)) from None


def load_for_resume(
    cls: type, run_dir: str | Path, make_envs: Callable[[int], tuple[Any, Any]], **load_kwargs: Any
) -> tuple[Any, Any, Any]:
    """Load the latest good checkpoint of a run and its replay buffer, onto fresh envs.

    Tries ``checkpoint.zip``, then ``checkpoint.prev.zip``; a damaged model or
    buffer makes it fall back to the previous pair, with one line on stderr.
    After a fallback the damaged files are renamed ``*.damaged.*`` and the good
    pair becomes the latest, so the next checkpoint keeps it as the previous one.

    :param cls: the algorithm class
    :param run_dir: the run folder (locked by the caller)
    :param make_envs: SB3 step counter of the checkpoint -> (training VecEnv, evaluation VecEnv)
    :param load_kwargs: for ``cls.load`` (``device``, ``tensorboard_log``)
    :return: ``(model, venv, eval_env)``
    :raises ZooError: no checkpoint, or none that can be read (naming the damaged file)
    """
    run_dir = Path(run_dir)
    candidates = resume_candidates(run_dir)
    if not candidates:
        raise ZooError(f"--resume: {run_dir} has no {CHECKPOINT} to continue from")
    damaged: list[DamagedFileError] = []
    for checkpoint in candidates:
        try:
            steps = checkpoint_steps(checkpoint)
            buffer = _buffer_of(checkpoint, steps)
        except DamagedFileError as exc:
            damaged.append(exc)
            continue
        venv, eval_env = make_envs(steps)
        try:
            model = load_algorithm(cls, checkpoint, env=venv, **load_kwargs)
            if buffer is not None:
                _restore_buffer(model, buffer)
        except DamagedFileError as exc:
            venv.close()
            eval_env.close()
            damaged.append(exc)
            continue
        except BaseException:
            venv.close()
            eval_env.close()
            raise
        if damaged:
            _set_aside(damaged)
        _make_latest(checkpoint, buffer)
        if buffer is None:
            print(
                f"warning: {run_dir} has no replay buffer of its checkpoint; continuing with an empty one",
                file=sys.stderr,
            )
        return model, venv, eval_env
    first = damaged[0]
    if first.path.name in (REPLAY_BUFFER, LEGACY_REPLAY_BUFFER) and len(candidates) == 1:
        advice = "delete it to resume with an empty replay buffer, or start a new run"
    else:
        advice = "no earlier checkpoint to fall back on; start a new run"
    raise first.with_advice(advice)


def _set_aside(damaged: list[DamagedFileError]) -> None:
    """Rename the damaged files ``*.damaged.*`` and say that the run resumes from an earlier checkpoint."""
    for exc in damaged:
        if exc.path.exists():
            os.replace(exc.path, exc.path.with_name(damaged_name(exc.path.name)))
    names = ", ".join(f"{e.path.name} ({e.reason})" for e in damaged)
    print(
        f"warning: {damaged[0].path.parent}: damaged {names}, renamed *.damaged.*; "
        "resuming from the previous checkpoint",
        file=sys.stderr,
    )


def _make_latest(checkpoint: Path, buffer: Path | None) -> None:
    """Give the pair a run resumes from the latest names, so the next checkpoint keeps it as the previous."""
    run_dir = checkpoint.parent
    if checkpoint.name != CHECKPOINT:
        os.replace(checkpoint, run_dir / CHECKPOINT)
    if buffer is not None and buffer.name == REPLAY_BUFFER_PREV:
        os.replace(buffer, run_dir / REPLAY_BUFFER)
