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
    each trial's evaluations (``evaluations.csv`` / ``.npz``, as in a run folder); with
    ``--optimization-log-path PATH`` (rl-zoo's) each trial's run goes to ``PATH/trial_<n>/`` instead:
    its evaluations, monitor files (``<copy>.monitor.csv``), final model (``<env>.zip``, also of a
    pruned trial) and ``trial.yml`` (algo, env, seed, hyperparameters).

This module runs the trials; the study's storage, sampler and pruner are
:mod:`sb3_mqf.zoo.study`'s, the files :mod:`sb3_mqf.zoo.search_files`' and the
trial's evaluation callback :mod:`sb3_mqf.zoo.callbacks`'.
"""

from __future__ import annotations

import math
import os
import random
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.common.evaluation import collect_episodes
from sb3_mqf.zoo.algos import get_algo
from sb3_mqf.zoo.build import EVAL_SEED_OFFSET, build_model, build_vec_envs, memory_error, prepare
from sb3_mqf.zoo.callbacks import MetricMissingError, TrialEvalCallback
from sb3_mqf.zoo.errors import ZooError, one_line
from sb3_mqf.zoo.files import atomic_write
from sb3_mqf.zoo.hyperparams import parse_overrides, validate_keys
from sb3_mqf.zoo.job import INTERRUPTED
from sb3_mqf.zoo.random_policy import UniformRandomPolicy
from sb3_mqf.zoo.run_folder import RunFolder
from sb3_mqf.zoo.search_files import (
    BEST_FILE,
    TRIALS_FILE,
    print_table,
    search_folder,
    write_best,
    write_plots,
    write_trials,
)
from sb3_mqf.zoo.search_spaces import fixed_keys, sample
from sb3_mqf.zoo.study import (
    PRUNERS,
    SAMPLERS,
    creation_lock,
    import_optuna,
    make_pruner,
    make_sampler,
    open_storage,
    storage_lock_folder,
)

# PRUNERS and SAMPLERS are the choices of the command line's --pruner and --sampler.
__all__ = ["PRUNERS", "SAMPLERS", "TRIAL_FILE", "Search", "optimize_command", "run_search"]

#: what an ``--optimization-log-path`` trial trained, in its folder
TRIAL_FILE = "trial.yml"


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
    :param log_path: ``--optimization-log-path``: each trial's whole run in ``<log_path>/trial_<n>/``
        (``None``: its evaluations only, in ``<folder>/trials/trial_<n>/``)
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
    log_path: Path | None = None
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
        optuna = import_optuna()
        try:
            hyperparams = self.hyperparams(trial)
            trial.set_user_attr("hyperparams", hyperparams)
            trial.set_user_attr("seed", self.seed)
            callback = self._train(trial, hyperparams)
        except MetricMissingError as exc:
            self.fatal.append(exc)
            trial.study.stop()
            return math.nan
        except (ZooError, ValueError) as exc:
            trial.set_user_attr("error", one_line(exc))
            if self.verbose:
                print(f"trial {trial.number} failed: {one_line(exc)}", file=sys.stderr)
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

        name = f"trial_{trial.number}"
        run_dir = self.folder / "trials" / name if self.log_path is None else self.log_path / name
        run_dir.mkdir(parents=True, exist_ok=True)
        run = RunFolder(run_dir)
        venv, eval_env = build_vec_envs(self.algo, self.env_id, hyperparams, self.seed)
        try:
            model = build_model(self.algo, hyperparams, venv, self.seed, self.device)
            per_copy = indices_per_copy(venv)
            callback = TrialEvalCallback(
                trial, self.metric, eval_env, run, self.eval_freq * per_copy, self.eval_episodes
            )
            callbacks: list[Any] = [callback]
            if self.log_path is not None:
                from sb3_mqf.zoo.monitors import MonitorCallback

                _write_trial(run, self, trial.number, hyperparams)
                callbacks.insert(0, MonitorCallback(run, self.env_id))
            try:
                model.learn(int(hyperparams["n_timesteps"]) * per_copy, callback=callbacks)
            except (RuntimeError, MemoryError) as exc:
                error = memory_error(exc, hyperparams, "training")
                if error is None:
                    raise
                raise error from None
            finally:
                if self.log_path is not None:
                    callbacks[0].close()
            if self.log_path is not None:
                atomic_write(run.model(self.env_id), model.save)
            return callback
        finally:
            venv.close()
            eval_env.close()


def _write_trial(run: RunFolder, search: Search, number: int, hyperparams: dict[str, Any]) -> None:
    """``trial.yml`` of an ``--optimization-log-path`` trial: what it trained (not a ``config.yml``, so
    that ``report`` and ``plot`` do not count trials as runs)."""
    import yaml

    what = {"trial": number, "algo": search.algo, "env": search.env_id, "seed": search.seed}
    text = yaml.safe_dump({**what, "hyperparams": hyperparams}, sort_keys=False)
    atomic_write(run.path / TRIAL_FILE, lambda tmp: tmp.write_text(text))


def run_search(
    search: Search,
    study_name: str,
    storage: Any,
    sampler: Any,
    pruner: Any,
    n_trials: int,
    n_jobs: int = 1,
    lock_folder: Path | None = None,
    max_total_trials: int | None = None,
) -> tuple[Any, int]:
    """Run ``n_trials`` trials of ``search`` in the study ``study_name`` of ``storage`` (created if new).

    ``lock_folder`` (default the search folder) holds the lock under which workers of one storage
    create the study one at a time. ``max_total_trials`` caps the study's finished (complete or
    pruned) trials over all its workers, rl-zoo's ``--max-total-trials``: this worker runs at most
    the trials left, and stops when another worker's trial fills the count (Optuna's
    ``MaxTrialsCallback``).

    :return: the study and the exit status (0, or 130 after Ctrl-C)
    :raises ZooError: the study holds another search, or ``--metric`` is not measured
    """
    optuna = import_optuna()
    try:
        with creation_lock(lock_folder or search.folder):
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
        raise ZooError(f"study {study_name!r}: {one_line(exc)}") from None
    status = 0
    callbacks = []
    if max_total_trials is not None:
        finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
        done = len(study.get_trials(deepcopy=False, states=finished))
        n_trials = max(0, min(n_trials, max_total_trials - done))
        if not n_trials:
            print(
                f"study {study_name!r} has {done} finished trials, --max-total-trials {max_total_trials}: none to run"
            )
        callbacks.append(optuna.study.MaxTrialsCallback(max_total_trials, states=finished))
    try:
        if n_trials:
            study.optimize(
                search.objective, n_trials=n_trials, n_jobs=n_jobs, gc_after_trial=True, callbacks=callbacks
            )
    except KeyboardInterrupt:
        print("\ninterrupted: the study keeps its finished trials", file=sys.stderr)
        status = INTERRUPTED
    if search.fatal:
        raise ZooError(str(search.fatal[0]))
    return study, status


def _check_env(algo: str, env_id: str, entry: dict[str, Any], seed: int, metric: str) -> None:
    """Build the envs and play one random episode: a bad env or an unmeasured ``--metric`` is one error.

    :raises ZooError: as :func:`~sb3_mqf.zoo.build.build_vec_envs`, or ``metric`` not measured on the env
    """
    venv, eval_env = build_vec_envs(algo, env_id, entry, seed)
    try:
        policy = UniformRandomPolicy(eval_env.action_space, seed)
        episodes = collect_episodes(policy, eval_env, 1)  # type: ignore[arg-type]
    finally:
        venv.close()
        eval_env.close()
    if metric not in episodes:
        names = ", ".join(k for k in episodes if k != "length")
        raise ZooError(f"--metric {metric!r} is not measured on {env_id}; metrics: {names}")


def _log_path(path: str | None) -> Path | None:
    """``--optimization-log-path``, created; ``None`` without it.

    :raises ZooError: a path that is a file or cannot be created
    """
    if path is None:
        return None
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ZooError(
            f"--optimization-log-path {path}: cannot create {exc.filename or path} ({exc.strerror}); "
            "pass a folder you can write to"
        ) from None
    return Path(path)


def optimize_command(args: Any, pruner: Any | None = None) -> int:
    """Run ``sb3-mqf optimize`` from parsed arguments (see :func:`sb3_mqf.zoo.cli.build_parser`).

    :param pruner: an Optuna pruner instead of ``--pruner`` (for tests and embedding)
    """
    optuna = import_optuna()
    for flag, value, low in (
        ("--n-trials", args.n_trials, 1),
        ("--n-evaluations", args.n_evaluations, 1),
        ("--eval-episodes", args.eval_episodes, 1),
        ("--last-evaluations", args.last_evaluations, 1),
        ("--n-jobs", args.n_jobs, 1),
        ("--n-startup-trials", args.n_startup_trials, 0),
        ("--max-total-trials", args.max_total_trials if args.max_total_trials is not None else 1, 1),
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
    lock_folder = storage_lock_folder(args.storage, folder)
    if not lock_folder.is_dir():  # never create the storage's folder: a missing one is the user's to fix
        lock_folder = folder
    with creation_lock(lock_folder):  # RDBStorage creates its tables on first use: one worker at a time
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
        log_path=_log_path(getattr(args, "optimization_log_path", None)),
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
        max_total_trials=args.max_total_trials,
    )
    rows = write_trials(study, folder / TRIALS_FILE)
    print_table(rows)
    best = write_best(
        study,
        folder / BEST_FILE,
        algo=search.algo,
        env_id=search.env_id,
        metric=search.metric,
        objective_evaluations=min(search.last_evaluations, search.n_evaluations),
        eval_freq=search.eval_freq,
        eval_episodes=search.eval_episodes,
    )
    if best is None:
        print("no complete trial yet: no best.yml")
    else:
        print(f"best: trial {best.number}, {args.metric} {best.value:.4g}: {folder / BEST_FILE}")
    if args.optim_plots:
        write_plots(study, folder)
    return status
