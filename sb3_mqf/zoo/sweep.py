"""``sb3-mqf sweep``: a grid of ``train`` runs (algorithms x envs x seeds, and x the values of
``--grid`` hyperparameters) as Ray tasks.

Each grid cell (algorithm, env, seed, hyperparameters and budget) is one
ordinary run folder ``<log_folder>/<algo>/<env>_<n>/``, trained by the same
job as ``train`` (:func:`~sb3_mqf.zoo.job.run_job`), so a finished folder is
what ``train`` writes. The driver allocates the folders before any task
starts and writes each cell into its ``config.yml`` (``status: queued``); a
re-launched sweep finds every cell's folder again by its config, skips the
complete ones and resumes the others from their last checkpoint, so
launching the same command again until it reports nothing left converges the
grid to done. A ``--grid`` point's runs are named by it in plots and reports
(``MQF [loss=huber]``, ``train --label``'s field), so each point is a row.

A task whose worker process or node dies is retried by Ray (``max_retries``);
the retry continues from the run's last checkpoint, which the sweep's runs
write every ``--save-freq`` env steps (default: a tenth of the budget), and
takes over the dead worker's run lock (:mod:`~sb3_mqf.zoo.locks`; from another node, once the
lock's heartbeat has stopped, which the retry waits for). Errors of
the run itself (a :class:`~sb3_mqf.zoo.errors.ZooError`, a crash of the
training code) are not retried: they would happen again.

An env of the user's (``--envs mypackage.myenv:parallel_env``) whose module is
not an installed package is shipped to the workers with each task (Ray's
``runtime_env`` ``py_modules``), so a worker that does not share the driver's
``sys.path`` imports it too; installed packages (sb3-mqf itself, PettingZoo)
must be installed on every node.

Ray is an optional dependency (``pip install 'sb3-mqf[distributed]'``) and is
imported only when a sweep starts (:mod:`~sb3_mqf.zoo.ray_tasks`).
"""

from __future__ import annotations

import itertools
import os
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from sb3_mqf.zoo.algos import method_label
from sb3_mqf.zoo.build import check_buildable, prepare
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.hyperparams import entry_key, parse_overrides
from sb3_mqf.zoo.job import INTERRUPTED, TrainJob, check_job_options, run_job
from sb3_mqf.zoo.ray_tasks import check_address, connect, import_ray, run_tasks, user_modules
from sb3_mqf.zoo.run_folder import RunFolder, env_folder_name
from sb3_mqf.zoo.runs import allocate_run_dirs, numbered_runs

__all__ = [
    "Cell",
    "cell_jobs",
    "find_cell_run",
    "grid_points",
    "run_cell",
    "sweep",
    "sweep_command",
]

#: ``config.yml``'s ``status`` of a folder the driver allocated and no task has started yet.
QUEUED = "queued"

#: Default retries of a task whose worker died (Ray's ``max_retries``).
DEFAULT_MAX_RETRIES = 3


@dataclass(frozen=True)
class Cell:
    """One grid cell: what makes a run folder the run of this cell."""

    algo: str
    env_id: str
    seed: int
    #: the ``--grid`` point: ``(key, value as given)`` pairs
    point: tuple[tuple[str, str], ...] = ()

    def __str__(self) -> str:
        return f"{self.algo} on {self.env_id}, seed {self.seed}" + "".join(
            f", {k}={v}" for k, v in self.point
        )


def _split_values(text: str) -> list[str]:
    """``"1e-3,5e-4"`` -> ``["1e-3", "5e-4"]``, splitting only at commas outside brackets and quotes,
    so a value may be ``dict(net_arch=[64, 64])``."""
    values, depth, quote, start = [], 0, "", 0
    for i, char in enumerate(text):
        if quote:
            quote = "" if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char in "([{":
            depth += 1
        elif char in ")]}":
            depth -= 1
        elif char == "," and depth == 0:
            values.append(text[start:i])
            start = i + 1
    return [*values, text[start:]]


def grid_points(
    entries: list[str] | None, fixed: list[str] | None = None
) -> list[tuple[tuple[str, str], ...]]:
    """The points of ``--grid KEY:V1,V2 ...``: every combination of the keys' values, in order
    (one empty point without a grid); each value is checked as ``--hyperparams`` checks it.

    :raises ZooError: a malformed entry, a key given twice, or a key ``--hyperparams`` fixes
    """
    fixed_keys = set(parse_overrides(fixed))
    axes: list[list[tuple[str, str]]] = []
    keys: list[str] = []
    for entry in entries or ():
        key, sep, text = entry.partition(":")
        key = key.strip()
        values = [value.strip() for value in _split_values(text)] if sep else []
        if not key or not values or not all(values):
            raise ZooError(
                f"malformed --grid entry {entry!r}: expected key:value1,value2, e.g. loss:mse,huber"
            )
        if key in keys or key in fixed_keys:
            where = "--grid" if key in keys else "--hyperparams"
            raise ZooError(f"--grid {key}: the key is given in {where} too; give it once")
        for value in values:
            parse_overrides([f"{key}:{value}"], "--grid")
        keys.append(key)
        axes.append([(key, value) for value in values])
    return list(itertools.product(*axes))


def _same(a: Any, b: Any) -> bool:
    """Hyperparameters compared as ``config.yml`` stores them (a YAML round trip)."""
    return yaml.safe_load(yaml.safe_dump(a)) == yaml.safe_load(yaml.safe_dump(b))


def find_cell_run(log_folder: str | Path, cell: Cell, hyperparams: dict[str, Any]) -> Path | None:
    """The run folder of ``cell`` with exactly these hyperparameters (budget included), if any.

    Of several, a complete one wins, else the latest.
    """
    found: list[tuple[bool, Path]] = []
    for _, path in numbered_runs(log_folder, cell.algo, cell.env_id):
        if not (run := RunFolder(path)).is_run():
            continue
        try:
            config = run.load_config()
        except ZooError:
            continue
        if (
            config.get("algo") == cell.algo
            and config.get("env") == cell.env_id
            and config.get("seed") == cell.seed
            and _same(config.get("hyperparams"), hyperparams)
        ):
            found.append((config.get("status") == "complete", path))
    if not found:
        return None
    complete = [path for done, path in found if done]
    return (complete or [path for _, path in found])[-1]


def _queue(log_folder: str | Path, cell: Cell, hyperparams: dict[str, Any], conf_file: str) -> Path:
    """A new run folder for ``cell``, its config naming the cell (``status: queued``)."""
    (run_dir,) = allocate_run_dirs(log_folder, cell.algo, cell.env_id, 1)
    RunFolder(run_dir).write_config(
        {
            "algo": cell.algo,
            "env": cell.env_id,
            "env_folder": env_folder_name(cell.env_id),
            "seed": cell.seed,
            "run": run_dir.name.rsplit("_", 1)[-1],
            "conf_file": conf_file,
            "hyperparams": hyperparams,
            "status": QUEUED,
        },
    )
    return run_dir


def run_cell(job: TrainJob) -> dict[str, Any]:
    """The Ray task of one cell: train the run, or continue it from its last checkpoint.

    A retry after a dead worker finds the checkpoint the worker wrote and the
    lock it left: on the same node its process no longer exists, so it is taken
    over; from another node it is taken over once its heartbeat has stopped
    long enough, which this task waits for.
    """
    start = time.monotonic()
    run = RunFolder(job.run_dir)
    owner = run.lock().wait_for_foreign()
    if owner is not None:  # checked first: a new run's job removes its folder on errors
        where = f" on host {owner[1]}" if owner[1] else ""
        return _result(
            2, f"{job.run_dir} is in use: process {owner[0]}{where} holds its lock", None, False, start
        )
    resume = bool(run.resume_candidates())
    try:
        code, message = run_job(job, resume=resume), None
    except ZooError as exc:
        code, message = 2, str(exc)
    except KeyboardInterrupt:
        code, message = INTERRUPTED, "interrupted"
    return _result(code, message, job.run_dir, resume, start)


def _result(
    code: int, message: str | None, run_dir: str | None, resumed: bool, start: float
) -> dict[str, Any]:
    """What a task reports back: its exit code and message, and the run's status and budget."""
    status, steps = None, None
    if run_dir is not None:
        try:
            config = RunFolder(run_dir).load_config()
            status = config.get("status")
            steps = config.get("timesteps", {}).get("env_steps", {}).get("n_timesteps")
        except ZooError:
            status = "removed"
    return {
        "code": code,
        "message": message,
        "status": status,
        "resumed": resumed,
        "env_steps": steps,
        "seconds": time.monotonic() - start,
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }


def _cell_jobs(args: Any, command: str) -> tuple[list[tuple[Cell, TrainJob]], list[tuple[Cell, Path]]]:
    """Every cell's job (allocating the folders of new cells), and the cells already complete or failed.

    Everything is checked (hyperparameters, buildable models) before any folder is created.
    """
    prepared = {}
    grid = itertools.product(
        args.algos, args.envs, grid_points(getattr(args, "grid", None), args.hyperparams)
    )
    for algo, env_id, point in grid:
        overrides = [*(args.hyperparams or []), *(f"{key}:{value}" for key, value in point)]
        env_kwargs = getattr(args, "env_kwargs", None)
        hyperparams, path = prepare(algo, env_id, overrides or None, None, args.n_timesteps, env_kwargs)
        check_buildable(algo, env_id, hyperparams, args.device)
        prepared[(algo, env_id, point)] = hyperparams, path
    todo: list[tuple[Cell, TrainJob]] = []
    done: list[tuple[Cell, Path]] = []
    for (algo, env_id, point), (hyperparams, path) in prepared.items():
        label = None
        if point:
            label = f"{method_label(algo, hyperparams)} [{', '.join(f'{k}={v}' for k, v in point)}]"
        jobs, complete = cell_jobs(
            algo,
            env_id,
            args.seeds,
            hyperparams,
            path,
            log_folder=args.log_folder,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            save_freq=args.save_freq,
            device=args.device,
            command=command,
            callbacks=list(getattr(args, "callbacks", None) or []),
            label=label,
            point=point,
        )
        todo += jobs
        done += complete
    return todo, done


def cell_jobs(
    algo: str,
    env_id: str,
    seeds: list[int],
    hyperparams: dict[str, Any],
    conf_file: str | Path,
    *,
    log_folder: str | Path,
    eval_freq: int,
    eval_episodes: int,
    save_freq: int | None,
    device: str,
    command: str,
    callbacks: list[Any] | None = None,
    label: str | None = None,
    point: tuple[tuple[str, str], ...] = (),
) -> tuple[list[tuple[Cell, TrainJob]], list[tuple[Cell, Path]]]:
    """The jobs of one algorithm's cells with these merged ``hyperparams``, one per seed (a new
    cell's folder is allocated, ``status: queued``), and the cells already complete or failed.

    ``save_freq`` ``None`` checkpoints every tenth of the budget, so a retried task loses little.
    """
    log_folder = Path(log_folder).resolve()  # workers on other hosts and folders read it too
    budget = int(hyperparams["n_timesteps"])
    todo: list[tuple[Cell, TrainJob]] = []
    done: list[tuple[Cell, Path]] = []
    for seed in seeds:
        cell = Cell(algo, env_id, seed, point)
        run_dir = find_cell_run(log_folder, cell, hyperparams)
        if run_dir is not None and RunFolder(run_dir).load_config().get("status") in ("complete", "failed"):
            done.append((cell, run_dir))  # a failed run is kept as the record, not trained again
            continue
        if run_dir is None:
            run_dir = _queue(log_folder, cell, hyperparams, str(conf_file))
        job = TrainJob(
            algo=algo,
            env_id=env_id,
            seed=seed,
            run_dir=str(run_dir),
            hyperparams=dict(hyperparams),
            conf_file=str(conf_file),
            conf_entry=entry_key(algo, env_id),
            eval_freq=eval_freq,
            eval_episodes=eval_episodes,
            save_freq=save_freq if save_freq is not None else max(1, budget // 10),
            device=device,
            verbose=0,
            n_threads=1,  # one CPU per run
            command=command,
            callbacks=list(callbacks or []),
            label=label,
        )
        todo.append((cell, job))
    return todo, done


def sweep(args: Any) -> int:
    """Run ``sb3-mqf sweep`` from parsed arguments: 0 when every cell is complete, else 1."""
    from tqdm import tqdm

    command = "sb3-mqf sweep " + " ".join(args.argv) if getattr(args, "argv", None) else "sb3-mqf sweep"
    ray = import_ray()
    if args.address is not None:
        check_address(args.address)  # before any run folder is queued
    todo, done = _cell_jobs(args, command)
    total = len(todo) + len(done)
    failed: list[str] = []
    kept: list[str] = []  # failed for good: status failed, why in config.yml and traceback.txt
    for cell, run_dir in done:
        config = RunFolder(run_dir).load_config()
        if config.get("status") == "failed":
            print(
                f"failed: {cell}: {run_dir}: {config.get('failed_by', 'status failed')} (kept, not run again)"
            )
            failed.append(str(run_dir))
            kept.append(str(run_dir))
        else:
            print(f"complete: {cell}: {run_dir}")
    if not todo:
        if failed:
            return _summary(args, total, failed, kept)
        print(f"sweep: all {total} runs complete, nothing to do")
        return _report(args, 0)
    started = connect(ray, args.address, args.num_cpus, user_modules(args.envs))
    try:
        print(f"sweep: {len(done)} of {total} runs complete, {len(todo)} submitted")
        calls = {i: (job,) for i, (_, job) in enumerate(todo)}
        with tqdm(total=total, initial=len(done), unit="run", file=sys.stderr, disable=None) as bar:
            for i, result in run_tasks(ray, run_cell, calls, args.max_retries):
                cell, job = todo[i]
                bar.write(_line(cell, job, result))
                if result["code"] != 0 or result["status"] != "complete":
                    failed.append(job.run_dir)
                    if result["status"] == "failed":
                        kept.append(job.run_dir)
                bar.update(1)
    except KeyboardInterrupt:
        print(
            "\nsweep interrupted: run the same command again to resume the unfinished runs",
            file=sys.stderr,
        )
        return INTERRUPTED
    finally:
        if started:
            ray.shutdown()
    return _summary(args, total, failed, kept)


def _summary(args: Any, total: int, failed: list[str], kept: list[str]) -> int:
    """The closing lines: what did not finish and what to do about it, then the report."""
    if not failed:
        print(f"sweep: all {total} runs complete")
        return _report(args, 0)
    resumable = [run for run in failed if run not in kept]
    print(
        f"sweep: {len(failed)} of {total} runs did not finish ({', '.join(failed)})"
        + (f"; run the same command again to resume {', '.join(resumable)}" if resumable else "")
        + (
            f"; {', '.join(kept)} failed (status failed; the error in config.yml's failed_by, the "
            "traceback in traceback.txt): fix the cause and move the folder away to run it anew"
            if kept
            else ""
        ),
        file=sys.stderr,
    )
    return _report(args, 1)


def _line(cell: Cell, job: TrainJob, result: dict[str, Any]) -> str:
    """One line for a finished task."""
    if result["code"] == 0 and result["status"] == "complete":
        how = " (resumed from its checkpoint)" if result.get("resumed") else ""
        return (
            f"done: {cell}: {job.run_dir}, {result['env_steps']} env steps in {result['seconds']:.0f} s "
            f"on {result['host']}{how}"
        )
    return f"failed: {cell}: {job.run_dir}: {result['message'] or 'status ' + str(result['status'])}"


def _report(args: Any, code: int) -> int:
    """``sb3-mqf report`` over the sweep's log folder (its problems are one line, not a failure)."""
    from sb3_mqf.zoo.report import render_report

    try:
        print(render_report(args.log_folder), end="")
    except ZooError as exc:
        print(f"sb3-mqf sweep: report: {exc}", file=sys.stderr)
    return code


def sweep_command(args: Any) -> int:
    """Check ``sb3-mqf sweep``'s arguments, then run it."""
    for flag, values in (("--algos", args.algos), ("--envs", args.envs), ("--seeds", args.seeds)):
        if len(set(values)) != len(values):
            raise ZooError(f"{flag} lists a value twice: {' '.join(map(str, values))}")
    if any(seed < 0 for seed in args.seeds):
        raise ZooError(f"--seeds must be >= 0 (a sweep's cells need fixed seeds), got {args.seeds}")
    check_job_options(args.eval_episodes, args.save_freq)
    grid_points(args.grid, args.hyperparams)  # a malformed grid is refused before Ray starts
    if args.max_retries < 0:
        raise ZooError(f"--max-retries must be >= 0, got {args.max_retries}")
    if args.num_cpus is not None:
        if args.num_cpus < 1:
            raise ZooError(f"--num-cpus must be >= 1, got {args.num_cpus}")
        if args.address is not None:
            raise ZooError("--num-cpus sizes the local Ray; a cluster's nodes set theirs in `ray start`")
    return sweep(args)
