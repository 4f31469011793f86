"""Finding run folders: numbering new ones, the latest of a method, every run under a folder.

A run is complete when its ``config.yml`` says ``status: complete``, which
``train`` writes last, after the final model. Runs written before the field
existed have no ``status`` at all; such a run counts as complete when its last
evaluation reached its budget (``evaluations.npz``'s last ``sb3_timesteps`` is
at least the config's ``n_timesteps`` in SB3 timesteps), which every
uninterrupted run did. :func:`split_unfinished` is how ``plot`` and ``report``
leave the others out.
"""

from __future__ import annotations

import math
import re
import sys
import uuid as _uuid
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.algos import method_label
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.run_folder import CONFIG, RunFolder, env_folder_name, evaluation_file, model_file

__all__ = [
    "Run",
    "allocate_run_dirs",
    "check_comparable",
    "env_kwargs_text",
    "find_run",
    "find_runs",
    "latest_run_of_each_seed",
    "numbered_runs",
    "one_run_per_seed",
    "run_number",
    "split_unfinished",
]


#: the suffix ``train -uuid`` appends to a run folder's name (rl-zoo's ``_<uuid4>``)
_UUID = r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}"


def _run_pattern(env_id: str) -> re.Pattern[str]:
    return re.compile(rf"^{re.escape(env_folder_name(env_id))}_(\d+)(?:_({_UUID}))?$")


def run_number(run_dir: str | Path) -> tuple[str, str | None]:
    """A run folder's number and its ``-uuid`` suffix (``None`` without one), from its name."""
    match = re.match(rf"^.*_(\d+)(?:_({_UUID}))?$", Path(run_dir).name)
    return (match.group(1), match.group(2)) if match else (Path(run_dir).name.rsplit("_", 1)[-1], None)


def numbered_runs(log_folder: str | Path, algo: str, env_id: str) -> list[tuple[int, Path]]:
    """``(n, folder)`` of every ``<log_folder>/<algo>/<env_id>_<n>`` (and ``<env_id>_<n>_<uuid>``, of
    ``train -uuid``), by ``n`` (``env_id`` as :func:`~sb3_mqf.zoo.run_folder.env_folder_name` writes it)."""
    root = Path(log_folder) / algo
    pattern = _run_pattern(env_id)
    found = ((m, p) for p in (root.iterdir() if root.is_dir() else []) if (m := pattern.match(p.name)))
    return sorted((int(m.group(1)), p) for m, p in found)


def allocate_run_dirs(
    log_folder: str | Path, algo: str, env_id: str, count: int, uuid: bool = False
) -> list[Path]:
    """Create ``count`` new run folders ``<log_folder>/<algo>/<env_id>_<n>`` with rl-zoo's numbering.

    Folders are created here, in the parent process, with ``exist_ok=False``,
    so parallel jobs (or two ``train`` commands) never share one. ``uuid`` (``train -uuid``) appends
    ``_<uuid4>`` as rl-zoo does, so that launches on machines sharing the folder, whose ``mkdir``
    may not be atomic, cannot pick the same name; such runs may share a number.

    :raises ZooError: when ``log_folder`` is a file or cannot be written
    """
    root = Path(log_folder) / algo
    for folder in (Path(log_folder), *Path(log_folder).parents):
        if folder.exists() and not folder.is_dir():
            raise ZooError(f"-f/--log-folder {log_folder}: {folder} is a file, not a folder; pass a folder")
    runs: list[Path] = []
    try:
        root.mkdir(parents=True, exist_ok=True)
        while len(runs) < count:
            used = numbered_runs(log_folder, algo, env_id)
            candidate = root / f"{env_folder_name(env_id)}_{used[-1][0] + 1 if used else 1}"
            if uuid:
                candidate = candidate.with_name(f"{candidate.name}_{_uuid.uuid4()}")
            try:
                candidate.mkdir()
            except FileExistsError:
                continue
            runs.append(candidate)
    except OSError as exc:
        for run in runs:
            run.rmdir()
        raise ZooError(
            f"-f/--log-folder {log_folder}: cannot create {exc.filename or root} ({exc.strerror}); "
            "pass a folder you can write to"
        ) from None
    return runs


def find_run(log_folder: str | Path, algo: str, env_id: str, exp_id: int = 0) -> Path:
    """rl-zoo's ``-f logs --algo A --env E --exp-id N``: the run folder (``exp_id`` 0: the latest).

    :raises ZooError: no such run (the message lists the runs there are)
    """
    runs = numbered_runs(log_folder, algo, env_id)
    root = Path(log_folder) / algo
    if not runs:
        raise ZooError(f"no runs of {algo} on {env_id} under {root}")
    if exp_id == 0:
        return runs[-1][1]
    found = [path for number, path in runs if number == exp_id]
    if len(found) > 1:  # parallel launches of train -uuid
        raise ZooError(
            f"runs {', '.join(p.name for p in found)} under {root} all have number {exp_id}; "
            "pass the run folder instead of --exp-id"
        )
    if found:
        return found[0]
    names = ", ".join(p.name for _, p in runs)
    raise ZooError(f"no run {env_folder_name(env_id)}_{exp_id} under {root}; runs: {names}")


def latest_run_of_each_seed(
    log_folder: str | Path, algo: str, env_id: str, seeds: Sequence[int] | None = None
) -> list[Path]:
    """The latest run of ``algo`` on ``env_id`` with each of ``seeds`` (in that order; ``None``:
    every seed that has a run, in increasing order).

    :raises ZooError: naming the seeds that have no run (or saying there is none)
    """
    found: dict[int, Path] = {}
    for _, path in numbered_runs(log_folder, algo, env_id):
        if (run := RunFolder(path)).is_run():
            found[int(run.load_config()["seed"])] = path  # later runs overwrite earlier ones
    root = Path(log_folder) / algo
    if seeds is None:
        if not found:
            raise ZooError(f"no run of {algo} on {env_id} under {root}")
        seeds = sorted(found)
    missing = [s for s in seeds if s not in found]
    if missing:
        raise ZooError(f"no run of {algo} on {env_id} with seed(s) {missing} under {root}")
    return [found[s] for s in seeds]


@dataclass
class Run:
    """One run folder and its config, as ``plot`` and ``report`` read it."""

    path: Path
    config: dict[str, Any]
    #: the final evaluation :meth:`final` reads: ``evaluate``'s protocol that wrote it
    protocol: str = "starts"

    @cached_property
    def folder(self) -> RunFolder:
        """The run folder's files."""
        return RunFolder(self.path)

    @property
    def label(self) -> str:
        """The method that ran (``MQF``, ``MADDPG-Team``, ...), from the config; the name given with
        ``train --label`` where one was."""
        if self.config.get("label_given"):
            return str(self.config["label"])
        return method_label(self.config["algo"], self.config.get("hyperparams", {}))

    @property
    def env(self) -> str:
        return str(self.config["env"])

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The env's keyword arguments (``--env-kwargs``) the run trained with."""
        return dict(self.config.get("hyperparams", {}).get("env_kwargs") or {})

    @property
    def budget(self) -> int | None:
        """Training budget in environment steps (``None`` when the config does not say)."""
        steps = self.config.get("timesteps", {}).get("env_steps", {}).get("n_timesteps")
        return None if steps is None else int(steps)

    @cached_property
    def status(self) -> str:
        """``complete``, or why the run is not (:meth:`RunFolder.status <sb3_mqf.zoo.run_folder.RunFolder.status>`)."""
        return self.folder.status(self.config)

    @property
    def complete(self) -> bool:
        return self.status == "complete"

    def curve(self, metric: str) -> tuple[np.ndarray, np.ndarray]:
        """Environment steps and the mean of ``metric`` over each evaluation's episodes.

        :raises ZooError: no evaluations, a damaged file, or no such metric in it
        """
        return self.folder.read_curve(metric)

    @cached_property
    def final_evaluation(self) -> dict[str, Any] | None:
        """``final_evaluation.json`` (``final_evaluation_<protocol>.json`` under another
        :attr:`protocol`), read once per run; ``None`` when ``evaluate`` wrote none."""
        return self.folder.read_final_evaluation(
            evaluation_file(model_file(self.env), self.env, self.protocol)
        )

    @cached_property
    def metrics(self) -> list[str]:
        """The metrics the run logged: those of its final evaluation, else of its last training-time
        evaluation (``reward``, ``length``, and its env's own); empty when it has neither."""
        if self.final_evaluation is not None:
            return list(self.final_evaluation.get("metrics", {}))
        try:
            _, evaluations = self.folder.read_evaluations(up_to=2**62)
        except ZooError:
            return []
        return list(evaluations[-1]) if evaluations else []

    def final(self, metric: str) -> float | None:
        """The run's final value of ``metric``: ``final_evaluation.json`` if ``evaluate`` wrote one,
        else the last training-time evaluation; ``None`` when the run has neither or lacks the metric."""
        final = self.final_evaluation
        if final is not None:
            value = final.get("metrics", {}).get(metric, {}).get("mean")
            return None if value is None or math.isnan(value) else float(value)
        try:
            _, values = self.curve(metric)
        except ZooError:
            return None
        return float(values[-1]) if len(values) else None


def split_unfinished(runs: Sequence[Run], include: bool, command: str) -> list[Run]:
    """The runs ``plot`` / ``report`` use: the complete ones, or all with ``include``.

    Prints one line to stderr naming the unfinished runs (left out, or kept).
    """
    unfinished = [(run, status) for run in runs if (status := run.status) != "complete"]
    if unfinished:
        names = ", ".join(f"{run.path} ({status})" for run, status in unfinished)
        n = len(unfinished)
        what = f"{n} unfinished run{'s' if n > 1 else ''}"
        if include:
            print(f"sb3-mqf {command}: including {what}, marked *: {names}", file=sys.stderr)
        else:
            them = "them" if n > 1 else "it"
            print(
                f"sb3-mqf {command}: leaving out {what} (--include-unfinished keeps {them}): {names}",
                file=sys.stderr,
            )
    return list(runs) if include else [run for run in runs if run.complete]


def one_run_per_seed(runs: Sequence[Run], command: str) -> list[Run]:
    """The runs with one run per method, env and seed: a repeated seed counts once (its last run by path).

    Two runs of one seed are one sample, not two: counted twice they shrink intervals. Prints
    one line to stderr naming each run left out.
    """
    kept: dict[tuple[str, str, Any], Run] = {}
    dropped = []
    for run in runs:
        key = (run.label, run.env, run.config.get("seed"))
        if key in kept:
            dropped.append(kept[key])
        kept[key] = run
    if dropped:
        names = ", ".join(str(run.path) for run in dropped)
        print(
            f"sb3-mqf {command}: leaving out {len(dropped)} run(s) of a seed counted already: {names}",
            file=sys.stderr,
        )
    keep = {id(run) for run in kept.values()}
    return [run for run in runs if id(run) in keep]


def find_runs(log_folder: str | Path | Sequence[str | Path], env_id: str | None = None) -> list[Run]:
    """Every run at any depth under ``log_folder``, or under each of several folders in turn (of
    ``env_id`` when given), sorted by path within each folder.

    :raises ZooError: when a folder does not exist
    """
    folders = [log_folder] if isinstance(log_folder, str | Path) else list(log_folder)
    runs = []
    for folder in map(Path, folders):
        if not folder.is_dir():
            raise ZooError(f"log folder {folder} does not exist")
        runs += [
            Run(path.parent, RunFolder(path.parent).load_config()) for path in sorted(folder.rglob(CONFIG))
        ]
    return [run for run in runs if env_id is None or run.env == env_id]


def check_comparable(runs: Sequence[Run]) -> None:
    """Refuse to pool runs that are not one experiment into one mean or one column: runs of one
    method and env trained for different budgets, or runs of one env built with different
    ``--env-kwargs`` (another task under the same id).

    :raises ZooError: naming the method or env, what differs and a folder of each
    """
    groups: dict[tuple[str, str], dict[int | None, Path]] = {}
    for run in runs:
        groups.setdefault((run.label, run.env), {}).setdefault(run.budget, run.path)
    for (label, env), budgets in groups.items():
        if len(budgets) > 1:
            found = ", ".join(f"{steps} steps ({path})" for steps, path in budgets.items())
            raise ZooError(
                f"{label} on {env} has runs of different budgets: {found}; "
                "keep each budget in its own log folder and pass that folder with -f"
            )
    settings: dict[str, dict[str, Path]] = {}
    for run in runs:
        settings.setdefault(run.env, {}).setdefault(env_kwargs_text(run.env_kwargs), run.path)
    for env, kwargs in settings.items():
        if len(kwargs) > 1:
            found = ", ".join(f"{text} ({path})" for text, path in kwargs.items())
            raise ZooError(
                f"{env} has runs with different --env-kwargs: {found}; "
                "keep each setting in its own log folder and pass that folder with -f"
            )


def check_folders_apart(runs: Sequence[Run], folders: Sequence[str | Path]) -> None:
    """Refuse to pool one method's runs on one env from several log folders: each folder is its own
    experiment (another budget, setting or code), so two of them under one name are not one sample.

    :raises ZooError: naming the method, the env and the folders, and what to do
    """
    roots = {Path(folder).resolve(): str(folder) for folder in folders}
    found: dict[tuple[str, str], set[str]] = {}
    for run in runs:
        path = run.path.resolve()
        root = next((given for r, given in roots.items() if path.is_relative_to(r)), str(run.path))
        found.setdefault((run.label, run.env), set()).add(root)
    for (label, env), where in found.items():
        if len(where) > 1:
            raise ZooError(
                f"{label} on {env} has runs under {' and '.join(sorted(where))}; each folder is "
                "one experiment: pass --env to leave that env out, or train one of them with its own --label"
            )


def env_kwargs_text(env_kwargs: dict[str, Any]) -> str:
    """``env_kwargs`` as ``--env-kwargs`` takes them (``none`` when empty)."""
    return " ".join(f"{key}:{value!r}" for key, value in sorted(env_kwargs.items())) or "none"
