"""Run folders: their layout, and :class:`RunFolder`, the owner of one run's files and state.

``train`` lays a run out as rl-baselines3-zoo does,
``<log_folder>/<algo>/<env_id>_<n>/``, with ``<n>`` one more than the
largest existing (``<env_id>`` as :func:`env_folder_name` writes it: ``:`` of a
``module:callable`` id becomes ``-``)::

    <env_id>.zip           the final model (also written on Ctrl-C)
    config.yml             the exact configuration: hyperparameters in environment steps,
                           the same counts in SB3 timesteps, seed, command, versions, and
                           ``status`` (running / interrupted / complete, written last)
    evaluations.npz/.csv   greedy evaluations during training
    0.monitor.csv          training episodes of each env copy (SB3's monitor format)
    checkpoint.zip         the latest checkpoint (model + step counter)
    replay_buffer.npz      its replay buffer (kept after the end with --save-replay-buffer)
    checkpoint.prev.zip    the checkpoint before it, and its replay_buffer.prev.npz
    rl_model_<N>_steps.zip checkpoint history with --keep-checkpoints (N in environment steps)
    best_model.zip         the model of the best evaluation so far (mean team reward)
    train.lock             held while a process trains the run (:mod:`~sb3_mqf.zoo.locks`)
    final_evaluation.json  written by ``sb3-mqf evaluate`` of the final model (``report`` reads it)
    evaluation_<model>.json  ``evaluate --load-best`` / ``--load-checkpoint`` (``report`` does not)
    final_evaluation_authors.json  ``evaluate --protocol authors`` (and ``evaluation_<model>_authors.json``;
                           ``report --protocol authors`` reads the first)
    tb/                    TensorBoard events (with bare -tb)

Every read and write of these goes through :class:`RunFolder` (files a kill could leave
half-written through :func:`~sb3_mqf.zoo.files.atomic_write`). A checkpoint is a model file and a replay buffer
(:mod:`~sb3_mqf.zoo.replay_buffer`) of the same step counter; writing one first makes the current
pair the previous one, and ``--resume`` falls back on it when the latest is damaged, saying why.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_mqf.zoo import evaluations as _evaluations
from sb3_mqf.zoo.checkpoints import checkpoint_steps, load_algorithm
from sb3_mqf.zoo.errors import DamagedFileError, ZooError, one_line
from sb3_mqf.zoo.files import atomic_write, temporary_path
from sb3_mqf.zoo.locks import RunLock
from sb3_mqf.zoo.replay_buffer import buffer_steps, restore_replay_buffer, save_replay_buffer

__all__ = [
    "BEST_MODEL",
    "CHECKPOINT",
    "CHECKPOINT_PREV",
    "CONFIG",
    "EVALUATIONS_CSV",
    "EVALUATIONS_NPZ",
    "FINAL_EVALUATION",
    "LEGACY_REPLAY_BUFFER",
    "REPLAY_BUFFER",
    "REPLAY_BUFFER_PREV",
    "STATUS",
    "TRACEBACK",
    "RunFolder",
    "atomic_write",
    "damaged_name",
    "env_folder_name",
    "evaluation_file",
    "history_file",
    "load_config",
    "model_file",
    "monitor_file",
    "temporary_path",
]

CONFIG = "config.yml"
#: a failed run's traceback (``status: failed``; ``failed_by`` in the config says it in one line)
TRACEBACK = "traceback.txt"
CHECKPOINT = "checkpoint.zip"
CHECKPOINT_PREV = "checkpoint.prev.zip"
REPLAY_BUFFER = "replay_buffer.npz"
REPLAY_BUFFER_PREV = "replay_buffer.prev.npz"
#: SB3's pickle of the whole buffer, as runs wrote it before ``replay_buffer.npz``; still read on resume.
LEGACY_REPLAY_BUFFER = "replay_buffer.pkl"
EVALUATIONS_NPZ = "evaluations.npz"
EVALUATIONS_CSV = "evaluations.csv"
FINAL_EVALUATION = "final_evaluation.json"
BEST_MODEL = "best_model.zip"

#: ``config.yml``'s ``status``: ``running`` from the start, ``interrupted`` after Ctrl-C,
#: ``complete`` (written last) once the run reached its budget and saved its final model.
STATUS = ("running", "interrupted", "complete")

_HISTORY_RE = re.compile(r"^rl_model_(\d+)_steps\.zip$")


def env_folder_name(env_id: str) -> str:
    """``env_id`` as run folders and model files name it: ``module:callable`` -> ``module-callable``.

    Characters a folder name cannot hold on every system (``:``, ``/``, ``\\``, spaces) become ``-``;
    the six scenarios and gymnasium ids keep their names. ``config.yml`` keeps the exact id.
    """
    return re.sub(r"[:/\\\s]", "-", env_id)


def model_file(env_id: str) -> str:
    """The final model's file name, ``<env_id>.zip`` (see :func:`env_folder_name`)."""
    return f"{env_folder_name(env_id)}.zip"


def history_file(env_steps: int) -> str:
    """A checkpoint of the history (``--keep-checkpoints``): ``rl_model_<env_steps>_steps.zip``."""
    return f"rl_model_{int(env_steps)}_steps.zip"


def monitor_file(copy: int) -> str:
    """The monitor file of env copy ``copy``, ``<copy>.monitor.csv``."""
    return f"{copy}.monitor.csv"


def evaluation_file(model: str, env_id: str, protocol: str = "starts") -> str:
    """Where ``evaluate`` writes the evaluation of the model file ``model`` under ``protocol``.

    The final model (and ``checkpoint.zip``, the latest state of an unfinished
    run) go to ``final_evaluation.json``, which ``report`` reads; any other
    model (``best_model.zip``, ``rl_model_<N>_steps.zip``) to
    ``evaluation_<stem>.json``, which ``report`` does not read. Any protocol but
    the default ``starts`` adds ``_<protocol>`` to the stem
    (``final_evaluation_authors.json``), so a run keeps both; ``report`` reads the
    default one, ``report --protocol authors`` the other.
    """
    final = model in (model_file(env_id), CHECKPOINT)
    stem = Path(FINAL_EVALUATION).stem if final else f"evaluation_{Path(model).stem}"
    return f"{stem}.json" if protocol == "starts" else f"{stem}_{protocol}.json"


def damaged_name(name: str) -> str:
    """Where a damaged file is moved: ``checkpoint.zip`` -> ``checkpoint.damaged.zip``."""
    stem, dot, suffix = name.partition(".")
    return f"{stem}.damaged{dot}{suffix}"


def load_config(run_dir: str | Path) -> dict[str, Any]:
    """The ``config.yml`` of a run folder (:meth:`RunFolder.load_config`)."""
    return RunFolder(run_dir).load_config()


class RunFolder:
    """One run folder: where its files lie, and every read and write of them (see the module's layout).

    :param path: the folder, ``<log_folder>/<algo>/<env_id>_<n>``
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.config_file = self.path / CONFIG
        self.checkpoint = self.path / CHECKPOINT
        self.checkpoint_prev = self.path / CHECKPOINT_PREV
        self.replay_buffer = self.path / REPLAY_BUFFER
        self.replay_buffer_prev = self.path / REPLAY_BUFFER_PREV
        self.legacy_replay_buffer = self.path / LEGACY_REPLAY_BUFFER
        self.evaluations_npz = self.path / EVALUATIONS_NPZ
        self.evaluations_csv = self.path / EVALUATIONS_CSV
        self.best_model = self.path / BEST_MODEL
        self.traceback = self.path / TRACEBACK

    def __str__(self) -> str:
        return str(self.path)

    def model(self, env_id: str) -> Path:
        """The final model, ``<env_id>.zip``."""
        return self.path / model_file(env_id)

    def monitor(self, copy: int) -> Path:
        """The monitor file of env copy ``copy`` (:mod:`~sb3_mqf.zoo.monitors` writes and trims them)."""
        return self.path / monitor_file(copy)

    def lock(self) -> RunLock:
        """The run's lock (:class:`~sb3_mqf.zoo.locks.RunLock`): hold it while training the run."""
        return RunLock(self.path)

    # -- config and status ----------------------------------------------------------

    def is_run(self) -> bool:
        """Whether the folder has a ``config.yml``."""
        return self.config_file.is_file()

    def load_config(self) -> dict[str, Any]:
        """The run's ``config.yml``.

        Older configs call ``indices_per_copy`` ``timestep_factor``; it is returned under its new name.

        :raises ZooError: when the folder is not a run folder
        """
        path = self.config_file
        if not path.is_file():
            raise ZooError(
                f"{self} is not a run folder (no {CONFIG}); expected <log_folder>/<algo>/<env_id>_<n>/"
            )
        try:
            config = yaml.safe_load(path.read_text())
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise DamagedFileError(
                path, one_line(exc), "restore it from a copy (without one, train a new run)"
            ) from None
        if not isinstance(config, dict) or not {"algo", "env", "hyperparams", "seed"} <= set(config):
            raise ZooError(f"{path} is not a sb3-mqf run config (needs algo, env, hyperparams and seed)")
        hyperparams, steps = config["hyperparams"], config.get("timesteps", {})  # absent in old configs
        env_steps = steps.get("env_steps", {}) if isinstance(steps, dict) else None
        budget = env_steps.get("n_timesteps", 1) if isinstance(env_steps, dict) else None
        if (
            not isinstance(hyperparams, dict)
            or not isinstance(config["seed"], int)
            or type(budget) is not int
        ):
            budget = 0
        if budget < 1 or not isinstance(hyperparams.get("env_kwargs") or {}, dict):
            raise ZooError(
                f"{path}: hyperparams must be a mapping (its env_kwargs too), seed an integer and "
                "timesteps.env_steps.n_timesteps a positive integer; restore them from the run's command"
            )
        if "timestep_factor" in config:
            config.setdefault("indices_per_copy", config.pop("timestep_factor"))
        return config

    def write_config(self, config: dict[str, Any]) -> None:
        """Write ``config.yml`` (atomically: it is rewritten on resume)."""
        atomic_write(self.config_file, lambda tmp: tmp.write_text(yaml.safe_dump(config, sort_keys=False)))

    def status(self, config: dict[str, Any]) -> str:
        """``"complete"``, or a few words on why the run is not.

        ``config["status"]`` decides; a config without the field (written before
        it existed) is complete when its last evaluation reached its budget.
        """
        status = config.get("status")
        if status in ("complete", "interrupted"):
            return str(status)
        if status == "running":
            pid = self.lock().holder()
            return f"still training (process {pid})" if pid is not None else "stopped while training"
        if status is not None:
            return f"status {status!r}"
        steps = config.get("timesteps", {})
        budget = steps.get("sb3_timesteps", {}).get("n_timesteps")
        per_copy = int(config.get("indices_per_copy", 1))
        if budget is None and steps.get("env_steps", {}).get("n_timesteps") is not None:
            budget = int(steps["env_steps"]["n_timesteps"]) * per_copy
        try:
            evaluated, _ = self.read_evaluations(up_to=2**62)
        except ZooError:
            evaluated = []
        if budget is not None and evaluated and evaluated[-1] >= int(budget):
            return "complete"
        reached = evaluated[-1] // per_copy if evaluated else 0
        total = "?" if budget is None else int(budget) // per_copy
        return f"no completion mark, evaluated up to {reached} of {total} env steps"

    # -- evaluations ----------------------------------------------------------------

    def write_evaluations(
        self,
        sb3_timesteps: Sequence[int],
        evaluations: Sequence[dict[str, np.ndarray]],
        indices_per_copy: int,
    ) -> None:
        """Write all evaluations of the run so far to ``evaluations.npz`` and ``evaluations.csv``
        (:func:`~sb3_mqf.zoo.evaluations.file_writers` says what they hold)."""
        write_npz, write_csv = _evaluations.file_writers(sb3_timesteps, evaluations, indices_per_copy)
        atomic_write(self.evaluations_npz, write_npz)
        atomic_write(self.evaluations_csv, write_csv)

    def read_evaluations(self, up_to: int) -> tuple[list[int], list[dict[str, np.ndarray]]]:
        """The evaluations of ``evaluations.npz`` at SB3 timesteps ``<= up_to`` (none if there is no file).

        :return: ``(sb3_timesteps, evaluations)`` as :meth:`write_evaluations` takes them
        """
        if not self.evaluations_npz.exists():
            return [], []
        return _evaluations.read_npz(self.evaluations_npz, up_to)

    def read_curve(self, metric: str) -> tuple[np.ndarray, np.ndarray]:
        """Environment steps and the mean of ``metric`` over each evaluation's episodes.

        :raises ZooError: no evaluations, a damaged file, or no such metric in it
        """
        if not self.evaluations_npz.is_file():
            raise ZooError(f"{self} has no {EVALUATIONS_NPZ} yet")
        return _evaluations.read_npz_curve(self.evaluations_npz, metric, self)

    def write_final_evaluation(self, result: dict[str, Any], name: str = FINAL_EVALUATION) -> None:
        """Write ``final_evaluation.json`` (or ``name``, see :func:`evaluation_file`); ``report`` prefers
        the former over the training-time evaluations."""
        text = _evaluations.final_evaluation_text(result)
        atomic_write(self.path / name, lambda tmp: tmp.write_text(text))

    def read_final_evaluation(self, name: str = FINAL_EVALUATION) -> dict[str, Any] | None:
        """``final_evaluation.json``, or the file ``name`` (:func:`evaluation_file`); ``None`` when there
        is none.

        Files written before ``evaluate`` recorded them lack ``protocol`` (they are ``starts``),
        ``n_envs``, ``candidate_set`` and ``episode_returns``.

        :raises DamagedFileError: when it is not readable JSON
        """
        path = self.path / name
        return _evaluations.parse_final_evaluation(path) if path.is_file() else None

    # -- checkpoints ----------------------------------------------------------------

    def remove_temporaries(self) -> list[Path]:
        """Delete temporary files a killed process left in the folder (call it holding the run's lock)."""
        leftovers = [p for p in self.path.glob(".*.tmp*") if p.is_file()]
        for path in leftovers:
            path.unlink(missing_ok=True)
        return leftovers

    def save_checkpoint(
        self, model: Any, model_path: str | Path | None = None, replay_buffer: bool = True
    ) -> None:
        """Write a checkpoint (and the model to ``model_path`` if given), keeping the previous one.

        ``replay_buffer=False`` writes the model only (the end of a run that does not keep its buffer).

        The new model and buffer are written completely to temporary files before
        anything is moved; then the current pair becomes the previous pair and the
        new files take their place. A kill between any two steps leaves at least
        one complete pair whose model and buffer have the same step counter.
        """
        steps = int(model.num_timesteps)
        buffer = getattr(model, "replay_buffer", None)
        pending: list[tuple[Path, Path]] = []
        try:
            if buffer is not None and replay_buffer:
                pending.append(_write_tmp(self.replay_buffer, lambda p: save_replay_buffer(buffer, p, steps)))
            pending.append(_write_tmp(self.checkpoint, model.save))
            for current, previous in ((CHECKPOINT, CHECKPOINT_PREV), (REPLAY_BUFFER, REPLAY_BUFFER_PREV)):
                if (self.path / current).exists():
                    os.replace(self.path / current, self.path / previous)
            for tmp, final in pending:
                os.replace(tmp, final)
        finally:
            for tmp, _ in pending:
                tmp.unlink(missing_ok=True)
        self.legacy_replay_buffer.unlink(missing_ok=True)  # superseded by replay_buffer.npz
        if model_path is not None:
            atomic_write(model_path, model.save)

    def history(self) -> list[tuple[int, Path]]:
        """The run's ``rl_model_<N>_steps.zip`` files as ``(N, path)``, N (environment steps) ascending."""
        found = ((_HISTORY_RE.match(p.name), p) for p in self.path.iterdir() if p.is_file())
        return sorted((int(m.group(1)), p) for m, p in found if m)

    def save_history(self, env_steps: int, keep: int) -> Path:
        """Copy ``checkpoint.zip`` to ``rl_model_<env_steps>_steps.zip`` (atomically), keeping the last
        ``keep`` (0: all of them)."""
        path = self.path / history_file(env_steps)
        atomic_write(path, lambda tmp: shutil.copyfile(self.checkpoint, tmp))
        if keep > 0:
            for _, old in self.history()[:-keep]:
                old.unlink(missing_ok=True)
        return path

    def drop_history_after(self, env_steps: int) -> None:
        """Remove history files saved after ``env_steps`` (by a killed run, past the checkpoint it resumes
        from)."""
        for steps, path in self.history():
            if steps > env_steps:
                path.unlink(missing_ok=True)

    def discard_replay_buffers(self) -> None:
        """Remove the replay buffers and the previous checkpoint (at the end of a completed run)."""
        for name in (REPLAY_BUFFER, REPLAY_BUFFER_PREV, LEGACY_REPLAY_BUFFER, CHECKPOINT_PREV):
            (self.path / name).unlink(missing_ok=True)

    def resume_candidates(self) -> list[Path]:
        """The run's checkpoints, latest first (``checkpoint.zip``, ``checkpoint.prev.zip``, those that exist)."""
        return [path for path in (self.checkpoint, self.checkpoint_prev) if path.is_file()]

    def load_for_resume(
        self, cls: type, build_vec_envs: Callable[[int], tuple[Any, Any]], **load_kwargs: Any
    ) -> tuple[Any, Any, Any]:
        """Load the latest good checkpoint of the run and its replay buffer, onto fresh envs.

        Tries ``checkpoint.zip``, then ``checkpoint.prev.zip``; a damaged model or
        buffer makes it fall back to the previous pair, with one line on stderr.
        After a fallback the damaged files are renamed ``*.damaged.*`` and the good
        pair becomes the latest, so the next checkpoint keeps it as the previous one.
        Call it holding the run's lock.

        :param cls: the algorithm class
        :param build_vec_envs: SB3 step counter of the checkpoint -> (training VecEnv, evaluation VecEnv)
        :param load_kwargs: for ``cls.load`` (``device``, ``tensorboard_log``)
        :return: ``(model, venv, eval_env)``
        :raises ZooError: no checkpoint, or none that can be read (naming the damaged file)
        """
        candidates = self.resume_candidates()
        if not candidates:
            raise ZooError(f"--resume: {self} has no {CHECKPOINT} to continue from")
        damaged: list[DamagedFileError] = []
        for checkpoint in candidates:
            try:
                steps = checkpoint_steps(checkpoint)
                buffer = self._buffer_of(checkpoint, steps)
            except DamagedFileError as exc:
                damaged.append(exc)
                continue
            venv, eval_env = build_vec_envs(steps)
            try:
                model = load_algorithm(cls, checkpoint, env=venv, **load_kwargs)
                if buffer is not None:
                    restore_replay_buffer(model, buffer)
            except BaseException as exc:
                venv.close()
                eval_env.close()
                if not isinstance(exc, DamagedFileError):
                    raise
                damaged.append(exc)
                continue
            if damaged:
                _set_aside(damaged)
            # The pair resumed from takes the latest names, so the next checkpoint keeps it as the previous.
            if checkpoint != self.checkpoint:
                os.replace(checkpoint, self.checkpoint)
            if buffer == self.replay_buffer_prev:
                os.replace(buffer, self.replay_buffer)
            if buffer is None:  # the warm-up again: no gradient step on a nearly empty buffer
                model.learning_starts += model.num_timesteps
                print(
                    f"warning: {self} has no replay buffer of its checkpoint; an empty one fills with "
                    "warm-up actions for learning_starts steps before training goes on",
                    file=sys.stderr,
                )
            return model, venv, eval_env
        first = damaged[0]
        if first.path.name in (REPLAY_BUFFER, LEGACY_REPLAY_BUFFER) and len(candidates) == 1:
            advice = "delete it to resume with an empty replay buffer, or start a new run"
        else:
            advice = "no earlier checkpoint to fall back on; start a new run"
        raise first.with_advice(advice)

    def _buffer_of(self, checkpoint: Path, steps: int) -> Path | None:
        """The replay buffer file saved with ``checkpoint`` (the one of the same step), if there is one.

        :raises DamagedFileError: when the buffer that belongs to it is damaged
        """
        latest = checkpoint == self.checkpoint
        for path in (self.replay_buffer, self.replay_buffer_prev):
            if not path.is_file():
                continue
            try:
                if buffer_steps(path) == steps:
                    return path
            except DamagedFileError:
                if path == (self.replay_buffer if latest else self.replay_buffer_prev):
                    raise
        legacy = self.legacy_replay_buffer
        return legacy if latest and legacy.is_file() else None


def _write_tmp(path: Path, write: Callable[[Path], Any]) -> tuple[Path, Path]:
    tmp = temporary_path(path)
    try:
        write(tmp)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp, path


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
