"""``sb3-mqf optimize``: hyperparameter search with Optuna, as rl-baselines3-zoo's ``--optimize``.

Each trial draws hyperparameters from the algorithm's search space
(:mod:`sb3_mqf.zoo.search_spaces`) over its ``zoo_configs/`` entry (keys fixed
with ``--hyperparams`` are not searched), trains in this process for ``-n``
environment steps and runs ``--n-evaluations`` evenly spaced greedy
evaluations. Each evaluation's mean team reward (or ``--metric``) is reported
to the trial, so that the pruner can stop a bad trial early; the objective
is the mean of the last ``--last-evaluations`` of them. A trial whose
hyperparameters the algorithm refuses is recorded as failed, and the search
goes on.

The study lives in ``--storage``: by default the SQLite file ``study.db`` of
the search folder ``<log_folder>/optimize/<algo>_<env>_<study>/``, else any
RDB URL (``sqlite:///path.db``, ``postgresql://user:pass@host/db``) or a
journal file (``journal:PATH``, or a path ending in ``.log``). Workers
started with the same ``--study-name`` and ``--storage`` share one study: the
same command started on several machines (or several times on one) runs one
search. Every worker writes into its search folder, when it ends:

``best.yml``
    the best trial's hyperparameters as a ``zoo_configs`` entry:
    ``sb3-mqf train --conf-file best.yml --algo A --env E`` trains it;
``trials.csv``
    one row per trial of the study (state, value, parameters, seed, error);
``optimization_history.png``, ``param_importances.png``, ``intermediate_values.png``
    Optuna's plots (:mod:`optuna.visualization.matplotlib`);
``trials/trial_<n>/``
    each trial's evaluations (``evaluations.csv`` / ``.npz``, as in a run folder).
"""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import math
import os
import random
import sys
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_mqf.zoo.algos import get_algo
from sb3_mqf.zoo.build import EVAL_SEED_OFFSET, build_model, make_envs, memory_error, prepare
from sb3_mqf.zoo.callbacks import GreedyEvalCallback, collect_episodes
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.hyperparams import parse_overrides, validate_keys
from sb3_mqf.zoo.job import INTERRUPTED
from sb3_mqf.zoo.random_policy import UniformRandomPolicy
from sb3_mqf.zoo.run_folder import atomic_write, env_folder_name
from sb3_mqf.zoo.search_spaces import fixed_keys, sample

__all__ = [
    "BEST_FILE",
    "PLOTS",
    "PRUNERS",
    "SAMPLERS",
    "STUDY_FILE",
    "TRIALS_FILE",
    "Search",
    "make_pruner",
    "make_sampler",
    "open_storage",
    "optimize_command",
    "run_search",
    "search_folder",
]

SAMPLERS = ("tpe", "random", "cmaes")
PRUNERS = ("median", "halving", "none")
#: The files of a search folder.
STUDY_FILE = "study.db"
BEST_FILE = "best.yml"
TRIALS_FILE = "trials.csv"
PLOTS = ("optimization_history", "param_importances", "intermediate_values")


def _optuna() -> Any:
    if importlib.util.find_spec("optuna") is None:
        raise ZooError("optimize needs Optuna, which is not installed: pip install -e '.[optuna]'")
    import optuna

    return optuna


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text[:300]


def search_folder(log_folder: str | Path, algo: str, env_id: str, study_name: str) -> Path:
    """``<log_folder>/optimize/<algo>_<env>_<study>/``: the search's files (and its default storage)."""
    return Path(log_folder) / "optimize" / f"{algo}_{env_folder_name(env_id)}_{env_folder_name(study_name)}"


# ---------------------------------------------------------------------------
# storage, sampler, pruner
# ---------------------------------------------------------------------------


def open_storage(spec: str | None, folder: str | Path) -> Any:
    """The Optuna storage of ``--storage``.

    :param spec: ``None`` (``<folder>/study.db``), an RDB URL (``sqlite:///x.db``,
        ``postgresql://...``), ``journal:PATH`` or a path ending in ``.log`` (a journal file), or a
        path ending in ``.db`` / ``.sqlite`` / ``.sqlite3`` (an SQLite file)
    :param folder: the search folder
    :raises ZooError: a storage that cannot be opened
    """
    optuna = _optuna()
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
        reason = _one_line(exc.args[0] if isinstance(exc, ZooError) else exc)
        raise ZooError(f"cannot open storage {spec!r}: {reason}") from None


def make_sampler(name: str, n_startup_trials: int, seed: int | None) -> Any:
    """``tpe`` (Optuna's TPE), ``random`` or ``cmaes`` (CMA-ES; categorical parameters drawn at random).

    :raises ZooError: an unknown name, or CMA-ES without the ``cmaes`` package
    """
    optuna = _optuna()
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
    optuna = _optuna()
    if name == "median":
        return optuna.pruners.MedianPruner(
            n_startup_trials=n_startup_trials, n_warmup_steps=(n_evaluations // 3) * eval_freq
        )
    if name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(min_resource=eval_freq, reduction_factor=4)
    if name == "none":
        return optuna.pruners.NopPruner()
    raise ZooError(f"unknown pruner {name!r}; valid pruners: {', '.join(PRUNERS)}")


def _storage_lock_folder(spec: str | None, folder: Path) -> Path:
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


@contextlib.contextmanager
def _creation_lock(folder: Path) -> Iterator[None]:
    """Serialise the workers of one machine while they create the study (and SQLite's tables)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: the storage's own transactions only
        yield
        return
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".create.lock", "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


# ---------------------------------------------------------------------------
# trials
# ---------------------------------------------------------------------------


class _MetricMissing(ZooError):
    """``--metric`` is not among the evaluation's metrics: the whole search stops."""


class TrialEvalCallback(GreedyEvalCallback):
    """:class:`GreedyEvalCallback` that reports each evaluation to an Optuna trial and stops a pruned one.

    :param trial: the Optuna trial
    :param metric: ``reward`` (team reward) or a scenario metric such as ``success``
    """

    def __init__(self, trial: Any, metric: str, *args: Any, **kwargs: Any):
        super().__init__(*args, save_best=False, **kwargs)
        self.trial = trial
        self.metric = metric
        self.values: list[float] = []
        self.pruned = False

    def evaluate(self) -> dict[str, np.ndarray]:
        episodes = super().evaluate()
        if self.metric not in episodes:
            names = ", ".join(k for k in episodes if k != "length")
            raise _MetricMissing(f"--metric {self.metric!r} is not measured on this env; metrics: {names}")
        value = float(np.nanmean(episodes[self.metric]))
        self.values.append(value)
        self.trial.report(value, int(self.num_timesteps // self.indices_per_copy))
        self.pruned = bool(self.trial.should_prune())
        return episodes

    def _on_step(self) -> bool:
        return super()._on_step() and not self.pruned

    def _on_training_end(self) -> None:
        if not self.pruned:
            super()._on_training_end()


@dataclass
class Search:
    """One worker's search: everything a trial needs.

    :param algo: registered algorithm name
    :param env_id: env id
    :param entry: the merged entry trials start from (``--hyperparams`` applied; environment steps)
    :param conf_file: the YAML file of the entry
    :param fixed: keys not searched (:func:`~sb3_mqf.zoo.search_spaces.fixed_keys`)
    :param folder: the search folder
    :param n_evaluations: evaluations per trial, evenly spaced
    :param eval_episodes: greedy episodes per evaluation
    :param last_evaluations: the objective averages this many last evaluations
    :param metric: ``reward`` or a scenario metric
    :param seed: the training seed of this worker's trials
    :param device: torch device
    :param verbose: 1 prints one line per trial
    """

    algo: str
    env_id: str
    entry: dict[str, Any]
    conf_file: str
    fixed: set[str]
    folder: Path
    n_evaluations: int = 10
    eval_episodes: int = 5
    last_evaluations: int = 3
    metric: str = "reward"
    seed: int = 0
    device: str = "auto"
    verbose: int = 1
    fatal: list[BaseException] = field(default_factory=list)

    @property
    def eval_freq(self) -> int:
        """Environment steps between evaluations."""
        return max(1, math.ceil(int(self.entry["n_timesteps"]) / self.n_evaluations))

    def hyperparams(self, trial: Any) -> dict[str, Any]:
        """The trial's merged entry: the search space's draws over :attr:`entry`."""
        drawn = sample(trial, self.algo, self.entry, self.fixed)
        hyperparams = {**self.entry, **drawn}
        if hyperparams.get("mixer_kwargs") == {}:
            del hyperparams["mixer_kwargs"]
        cls = get_algo(self.algo).load_class()
        validate_keys(hyperparams, cls, self.env_id, self.conf_file, dict.fromkeys(drawn, "the search space"))
        return hyperparams

    def objective(self, trial: Any) -> float:
        """Train one trial; its objective, ``nan`` (failed) for hyperparameters the algorithm refuses.

        :raises optuna.TrialPruned: when the pruner stopped it
        """
        optuna = _optuna()
        try:
            hyperparams = self.hyperparams(trial)
            trial.set_user_attr("hyperparams", hyperparams)
            trial.set_user_attr("seed", self.seed)
            callback = self._train(trial, hyperparams)
        except _MetricMissing as exc:
            self.fatal.append(exc)
            trial.study.stop()
            return math.nan
        except (ZooError, ValueError) as exc:
            trial.set_user_attr("error", _one_line(exc))
            if self.verbose:
                print(f"trial {trial.number} failed: {_one_line(exc)}", file=sys.stderr)
            return math.nan
        last = callback.values[-self.last_evaluations :]
        steps = callback.num_timesteps // callback.indices_per_copy
        if callback.pruned:
            if self.verbose:
                print(f"trial {trial.number} pruned at {steps} env steps: {self.metric} {last[-1]:.3f}")
            raise optuna.TrialPruned(f"pruned at {steps} env steps")
        value = float(np.mean(last))
        if self.verbose:
            print(f"trial {trial.number} finished: {self.metric} {value:.3f} ({trial.params})")
        return value

    def _train(self, trial: Any, hyperparams: dict[str, Any]) -> TrialEvalCallback:
        from sb3_mqf.common.utils import indices_per_copy

        run_dir = self.folder / "trials" / f"trial_{trial.number}"
        run_dir.mkdir(parents=True, exist_ok=True)
        venv, eval_env = make_envs(self.algo, self.env_id, hyperparams, self.seed)
        try:
            model = build_model(self.algo, hyperparams, venv, self.seed, self.device)
            per_copy = indices_per_copy(venv)
            callback = TrialEvalCallback(
                trial, self.metric, eval_env, run_dir, self.eval_freq * per_copy, self.eval_episodes
            )
            try:
                model.learn(int(hyperparams["n_timesteps"]) * per_copy, callback=callback)
            except (RuntimeError, MemoryError) as exc:
                error = memory_error(exc, hyperparams, "training")
                if error is None:
                    raise
                raise error from None
            return callback
        finally:
            venv.close()
            eval_env.close()


# ---------------------------------------------------------------------------
# the search
# ---------------------------------------------------------------------------


def run_search(
    search: Search,
    study_name: str,
    storage: Any,
    sampler: Any,
    pruner: Any,
    n_trials: int,
    n_jobs: int = 1,
    lock_folder: Path | None = None,
) -> tuple[Any, int]:
    """Run ``n_trials`` trials of ``search`` in the study ``study_name`` of ``storage`` (created if new).

    ``lock_folder`` (default the search folder) holds the lock under which workers of one storage
    create the study one at a time.

    :return: the study and the exit status (0, or 130 after Ctrl-C)
    :raises ZooError: the study holds another search, or ``--metric`` is not measured
    """
    optuna = _optuna()
    try:
        with _creation_lock(lock_folder or search.folder):
            study = optuna.create_study(
                study_name=study_name,
                storage=storage,
                sampler=sampler,
                pruner=pruner,
                direction="maximize",
                load_if_exists=True,
            )
            what = {"algo": search.algo, "env": search.env_id, "metric": search.metric}
            for key, value in what.items():
                if study.user_attrs.get(key, value) != value:
                    raise ZooError(
                        f"study {study_name!r} in this storage searches {key} {study.user_attrs[key]!r}, "
                        f"not {value!r}; pick another --study-name"
                    )
                study.set_user_attr(key, value)
            study.set_user_attr("n_timesteps", int(search.entry["n_timesteps"]))
    except ValueError as exc:  # e.g. an existing study of another direction
        raise ZooError(f"study {study_name!r}: {_one_line(exc)}") from None
    status = 0
    try:
        study.optimize(search.objective, n_trials=n_trials, n_jobs=n_jobs, gc_after_trial=True)
    except KeyboardInterrupt:
        print("\ninterrupted: the study keeps its finished trials", file=sys.stderr)
        status = INTERRUPTED
    if search.fatal:
        raise ZooError(str(search.fatal[0]))
    return study, status


def _state(trial: Any) -> str:
    return str(trial.state.name).lower()


def write_trials(study: Any, path: Path) -> list[dict[str, Any]]:
    """``trials.csv``: one row per trial (number, state, value, last reported step, duration, parameters)."""
    trials = sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)
    params = sorted({name for t in trials for name in t.params})
    rows = []
    for t in trials:
        duration = t.duration.total_seconds() if t.duration is not None else None
        rows.append(
            {
                "number": t.number,
                "state": _state(t),
                "value": t.value,
                "last_step": t.last_step,
                "duration_s": None if duration is None else round(duration, 1),
                "seed": t.user_attrs.get("seed"),
                **{name: t.params.get(name) for name in params},
                "error": t.user_attrs.get("error", ""),
            }
        )

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="") as handle:
            writer = csv.DictWriter(
                handle, ["number", "state", "value", "last_step", "duration_s", "seed", *params, "error"]
            )
            writer.writeheader()
            writer.writerows(rows)

    atomic_write(path, write)
    return rows


def print_table(rows: list[dict[str, Any]], top: int = 10) -> None:
    """The ``top`` best trials (then the count of the others) as an aligned table."""
    done = sorted((r for r in rows if r["value"] is not None), key=lambda r: -r["value"])
    keys = [k for k in (rows[0] if rows else {}) if k not in ("error", "seed")]
    shown = [{k: _cell(r[k]) for k in keys} for r in done[:top]]
    counts = {state: sum(r["state"] == state for r in rows) for state in ("complete", "pruned", "fail")}
    print(
        f"{len(rows)} trials: {counts['complete']} complete, {counts['pruned']} pruned, {counts['fail']} failed"
    )
    if not shown:
        return
    widths = {k: max(len(k), *(len(r[k]) for r in shown)) for k in keys}
    print("  ".join(k.ljust(widths[k]) for k in keys))
    for r in shown:
        print("  ".join(r[k].ljust(widths[k]) for k in keys))


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def write_best(study: Any, search: Search, path: Path) -> Any | None:
    """``best.yml``: the best complete trial's merged entry under the env id (``None``: no complete trial)."""
    optuna = _optuna()
    complete = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    if not complete:
        return None
    best = max(complete, key=lambda t: t.value)
    entry = best.user_attrs["hyperparams"]
    what = "team reward" if search.metric == "reward" else search.metric
    header = (
        f"# sb3-mqf optimize: trial {best.number} of study {study.study_name!r}, the best of "
        f"{len(complete)} complete trials;\n"
        f"# objective (mean {what} of the last {min(search.last_evaluations, search.n_evaluations)} greedy "
        "evaluations) "
        f"{best.value:.6g} after {entry['n_timesteps']} env steps, seed {best.user_attrs.get('seed')}.\n"
        f"# Train it as the trial trained (its seed, budget, schedules and evaluations):\n"
        f"#   sb3-mqf train --algo {search.algo} --env {search.env_id} --conf-file {path} "
        f"--seed {best.user_attrs.get('seed')} --eval-freq {search.eval_freq} --eval-episodes {search.eval_episodes}\n"
        "# A longer run (-n N) keeps the schedules' lengths in env steps: epsilon decays over the\n"
        "# trial's env steps, lin_ schedules over full_n_timesteps, as a cut of that run.\n"
    )
    text = header + yaml.safe_dump({search.env_id: entry}, sort_keys=False, default_flow_style=None)
    atomic_write(path, lambda tmp: tmp.write_text(text))
    return best


def write_plots(study: Any, folder: Path) -> list[Path]:
    """Optuna's optimisation history, parameter importances and intermediate values as PNG files.

    A plot that the study cannot give yet (importances need two complete trials) is skipped with a note.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    optuna = _optuna()
    from optuna.visualization import matplotlib as vis

    written = []
    for name in PLOTS:
        path = folder / f"{name}.png"
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ax = getattr(vis, f"plot_{name}")(study)
            fig = (ax.flat[0] if isinstance(ax, np.ndarray) else ax).figure
            fig.tight_layout()
            atomic_write(path, lambda tmp, fig=fig: fig.savefig(tmp, dpi=120))
            plt.close(fig)
            written.append(path)
        except (ValueError, RuntimeError, ZeroDivisionError, optuna.exceptions.OptunaError) as exc:
            plt.close("all")
            print(f"no {name} plot yet: {_one_line(exc)}", file=sys.stderr)
    return written


def _check_env(algo: str, env_id: str, entry: dict[str, Any], seed: int, metric: str) -> None:
    """Build the envs and play one random episode: a bad env or an unmeasured ``--metric`` is one error.

    :raises ZooError: as :func:`~sb3_mqf.zoo.build.make_envs`, or ``metric`` not measured on the env
    """
    venv, eval_env = make_envs(algo, env_id, entry, seed)
    try:
        policy = UniformRandomPolicy(eval_env.action_space, seed)
        episodes = collect_episodes(policy, eval_env, 1)  # type: ignore[arg-type]
    finally:
        venv.close()
        eval_env.close()
    if metric not in episodes:
        names = ", ".join(k for k in episodes if k != "length")
        raise ZooError(f"--metric {metric!r} is not measured on {env_id}; metrics: {names}")


def optimize_command(args: Any, pruner: Any | None = None) -> int:
    """Run ``sb3-mqf optimize`` from parsed arguments (see :func:`sb3_mqf.zoo.cli.build_parser`).

    :param pruner: an Optuna pruner instead of ``--pruner`` (for tests and embedding)
    """
    optuna = _optuna()
    for flag, value, low in (
        ("--n-trials", args.n_trials, 1),
        ("--n-evaluations", args.n_evaluations, 1),
        ("--eval-episodes", args.eval_episodes, 1),
        ("--last-evaluations", args.last_evaluations, 1),
        ("--n-jobs", args.n_jobs, 1),
        ("--n-startup-trials", args.n_startup_trials, 0),
    ):
        if value < low:
            raise ZooError(f"{flag} must be >= {low}, got {value}")
    seed = args.seed if args.seed >= 0 else random.SystemRandom().randrange(2**31 - EVAL_SEED_OFFSET)
    sampler = make_sampler(args.sampler, args.n_startup_trials, seed)
    entry, path = prepare(
        args.algo, args.env, args.hyperparams, args.conf_file, args.n_timesteps, args.env_kwargs
    )
    if args.n_evaluations > int(entry["n_timesteps"]):
        raise ZooError(
            f"--n-evaluations {args.n_evaluations} is above the budget of {entry['n_timesteps']} env steps"
        )
    folder = search_folder(args.log_folder, args.algo, args.env, args.study_name)
    lock_folder = _storage_lock_folder(args.storage, folder)
    if not lock_folder.is_dir():  # never create the storage's folder: a missing one is the user's to fix
        lock_folder = folder
    with _creation_lock(lock_folder):  # RDBStorage creates its tables on first use: one worker at a time
        storage = open_storage(args.storage, folder)
    _check_env(args.algo, args.env, entry, seed, args.metric)  # one error, not N failed trials
    search = Search(
        algo=args.algo,
        env_id=args.env,
        entry=entry,
        conf_file=str(path),
        fixed=fixed_keys(parse_overrides(args.hyperparams)),
        folder=folder,
        n_evaluations=args.n_evaluations,
        eval_episodes=args.eval_episodes,
        last_evaluations=args.last_evaluations,
        metric=args.metric,
        seed=seed,
        device=args.device,
        verbose=args.verbose,
    )
    if pruner is None:
        pruner = make_pruner(args.pruner, args.n_startup_trials, args.n_evaluations, search.eval_freq)
    # Optuna's own lines (each trial's parameters) with --verbose 2; this module prints one line a trial.
    optuna.logging.set_verbosity(optuna.logging.INFO if args.verbose > 1 else optuna.logging.ERROR)
    if args.n_jobs > 1:
        import torch

        torch.set_num_threads(max(1, (os.cpu_count() or 1) // args.n_jobs))
    print(
        f"{args.algo} on {args.env}: study {args.study_name!r}, {args.n_trials} trials of "
        f"{entry['n_timesteps']} env steps, seed {seed}; files in {folder}"
    )
    search.folder.mkdir(parents=True, exist_ok=True)
    study, status = run_search(
        search,
        args.study_name,
        storage,
        sampler,
        pruner,
        args.n_trials,
        args.n_jobs,
        lock_folder=lock_folder,
    )
    rows = write_trials(study, folder / TRIALS_FILE)
    print_table(rows)
    best = write_best(study, search, folder / BEST_FILE)
    if best is None:
        print("no complete trial yet: no best.yml")
    else:
        print(f"best: trial {best.number}, {args.metric} {best.value:.4g}: {folder / BEST_FILE}")
    write_plots(study, folder)
    return status
