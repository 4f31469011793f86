"""The Optuna study of ``sb3-mqf optimize``: its storage, the lock its workers create it under, its sampler and pruner.

Optuna is imported only here and only when a search runs (:func:`import_optuna`), so the
rest of the pipeline works without it.
"""

from __future__ import annotations

import importlib.util
import warnings
from pathlib import Path
from typing import Any

from filelock import FileLock

from sb3_mqf.zoo.errors import ZooError, one_line

__all__ = [
    "PRUNERS",
    "SAMPLERS",
    "STUDY_FILE",
    "creation_lock",
    "import_optuna",
    "make_pruner",
    "make_sampler",
    "open_storage",
    "storage_lock_folder",
]

SAMPLERS = ("tpe", "random", "cmaes")
PRUNERS = ("median", "halving", "none")
#: The default storage, an SQLite file in the search folder.
STUDY_FILE = "study.db"
#: The lock file of :func:`creation_lock`.
LOCK_FILE = ".create.lock"


def import_optuna() -> Any:
    """The ``optuna`` module.

    :raises ZooError: when Optuna is not installed
    """
    if importlib.util.find_spec("optuna") is None:
        raise ZooError("optimize needs Optuna, which is not installed: pip install -e '.[optuna]'")
    import optuna

    return optuna


def open_storage(spec: str | None, folder: str | Path) -> Any:
    """The Optuna storage of ``--storage``.

    :param spec: ``None`` (``<folder>/study.db``), an RDB URL (``sqlite:///x.db``,
        ``postgresql://...``), ``journal:PATH`` or a path ending in ``.log`` (a journal file), or a
        path ending in ``.db`` / ``.sqlite`` / ``.sqlite3`` (an SQLite file)
    :param folder: the search folder
    :raises ZooError: a storage that cannot be opened
    """
    optuna = import_optuna()
    from optuna.storages import JournalStorage, RDBStorage
    from optuna.storages.journal import JournalFileBackend

    if spec is None:
        Path(folder).mkdir(parents=True, exist_ok=True)
        spec = f"sqlite:///{Path(folder) / STUDY_FILE}"
    elif "://" not in spec and Path(spec).suffix in (".db", ".sqlite", ".sqlite3"):
        spec = f"sqlite:///{spec}"
    try:
        if spec.startswith("journal:") or ("://" not in spec and spec.endswith(".log")):
            path = spec.removeprefix("journal:")
            if not Path(path).parent.is_dir():
                raise ZooError(f"folder {Path(path).parent} does not exist")
            return JournalStorage(JournalFileBackend(path))
        if "://" not in spec:
            raise ZooError(
                "expected an RDB URL (sqlite:///study.db, postgresql://...), journal:PATH, "
                "or a file ending in .db or .log"
            )
        # SQLite: several workers write the same file; wait for each other's transactions.
        engine = {"connect_args": {"timeout": 120}} if spec.startswith("sqlite") else {}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return RDBStorage(spec, engine_kwargs=engine)
    except Exception as exc:  # sqlalchemy's and the database drivers' errors have no common base
        raise ZooError(f"cannot open storage {spec!r}: {one_line(exc)}") from None


def storage_lock_folder(spec: str | None, folder: Path) -> Path:
    """Where the workers of one storage meet to create it: the folder of its SQLite or journal file
    (several searches may share one file), else the search folder (a database server has its own
    transactions)."""
    if spec is None:
        return folder
    if spec.startswith("sqlite:///"):
        return Path(spec.removeprefix("sqlite:///")).parent
    if spec.startswith("journal:"):
        return Path(spec.removeprefix("journal:")).parent
    if "://" not in spec and Path(spec).suffix in (".db", ".sqlite", ".sqlite3", ".log"):
        return Path(spec).parent
    return folder  # a database server (its own transactions), or a spec open_storage refuses


def creation_lock(folder: Path) -> FileLock:
    """The lock under which the workers of one machine create a study (and SQLite's tables) one at a
    time: two creations at once fail with "already exists". Creates ``folder`` if need be."""
    folder.mkdir(parents=True, exist_ok=True)
    return FileLock(folder / LOCK_FILE)


def make_sampler(name: str, n_startup_trials: int, seed: int | None) -> Any:
    """``tpe`` (Optuna's TPE), ``random`` or ``cmaes`` (CMA-ES; categorical parameters drawn at random).

    :raises ZooError: an unknown name, or CMA-ES without the ``cmaes`` package
    """
    optuna = import_optuna()
    if name == "tpe":
        return optuna.samplers.TPESampler(n_startup_trials=n_startup_trials, seed=seed)
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if name == "cmaes":
        if importlib.util.find_spec("cmaes") is None:
            raise ZooError("--sampler cmaes needs the cmaes package: pip install cmaes")
        return optuna.samplers.CmaEsSampler(
            n_startup_trials=n_startup_trials, seed=seed, warn_independent_sampling=False
        )
    raise ZooError(f"unknown sampler {name!r}; valid samplers: {', '.join(SAMPLERS)}")


def make_pruner(name: str, n_startup_trials: int, n_evaluations: int, eval_freq: int) -> Any:
    """``median`` (stop a trial below the median of earlier trials at the same step, after a third of
    the evaluations), ``halving`` (successive halving, rungs from one evaluation) or ``none``.

    Trials report at environment steps, multiples of ``eval_freq``.

    :raises ZooError: an unknown name
    """
    optuna = import_optuna()
    if name == "median":
        return optuna.pruners.MedianPruner(
            n_startup_trials=n_startup_trials, n_warmup_steps=(n_evaluations // 3) * eval_freq
        )
    if name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(min_resource=eval_freq, reduction_factor=4)
    if name == "none":
        return optuna.pruners.NopPruner()
    raise ZooError(f"unknown pruner {name!r}; valid pruners: {', '.join(PRUNERS)}")
