"""Run folders: their file names, and every read and write of them.

``train`` lays a run out as rl-baselines3-zoo does,
``<log_folder>/<algo>/<env_id>_<n>/``, with ``<n>`` one more than the
largest existing::

    <env_id>.zip           the final model (also written on Ctrl-C)
    config.yml             the exact configuration: hyperparameters in environment steps,
                           the same counts in SB3 timesteps, seed, command, versions
    evaluations.npz/.csv   greedy evaluations during training
    0.monitor.csv          training episodes of each env copy (SB3's monitor format)
    checkpoint.zip         the latest checkpoint (model + step counter)
    replay_buffer.pkl      its replay buffer (kept after the end with --save-replay-buffer)
    final_evaluation.json  written by ``sb3-mqf evaluate``
    tb/                    TensorBoard events (with bare -tb)

Files that a kill could leave half-written go through :func:`atomic_write`.
``plot`` and ``report`` read runs at any depth under a folder
(:func:`find_runs`), grouped by the method that ran, whatever folder they sit in.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sb3_mqf.zoo.algos import method_label
from sb3_mqf.zoo.errors import ZooError

__all__ = [
    "CHECKPOINT",
    "CONFIG",
    "EVALUATIONS_CSV",
    "EVALUATIONS_NPZ",
    "FINAL_EVALUATION",
    "REPLAY_BUFFER",
    "Run",
    "allocate_run_dirs",
    "atomic_write",
    "check_one_budget",
    "find_run",
    "find_runs",
    "latest_run_of_each_seed",
    "load_config",
    "model_file",
    "numbered_runs",
    "read_evaluations",
    "save_checkpoint",
    "write_config",
    "write_evaluations",
    "write_final_evaluation",
]

CONFIG = "config.yml"
CHECKPOINT = "checkpoint.zip"
REPLAY_BUFFER = "replay_buffer.pkl"
EVALUATIONS_NPZ = "evaluations.npz"
EVALUATIONS_CSV = "evaluations.csv"
FINAL_EVALUATION = "final_evaluation.json"

#: ``evaluations.npz`` keeps SB3's names for the two per-episode arrays; other arrays are metrics.
_NPZ_NAMES = {"reward": "results", "length": "ep_lengths"}
_NPZ_STEPS = ("timesteps", "sb3_timesteps")


def model_file(env_id: str) -> str:
    """The final model's file name, ``<env_id>.zip``."""
    return f"{env_id}.zip"


# -- writing -----------------------------------------------------------------------


def atomic_write(path: str | Path, write: Callable[[Path], Any]) -> None:
    """Call ``write(tmp_path)`` and move the result onto ``path`` atomically.

    The temporary file lies in the same folder (``os.replace`` is atomic only
    within one file system) and keeps ``path``'s suffix, because SB3 appends
    ``.zip`` / ``.pkl`` to paths without it.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def save_checkpoint(model: Any, run_dir: str | Path, model_path: str | Path | None = None) -> None:
    """Write ``checkpoint.zip`` and ``replay_buffer.pkl`` (and ``model_path`` if given) atomically.

    The replay buffer is written first: a checkpoint is only ever newer than
    the buffer beside it by the time between the two replaces, never older.
    """
    run_dir = Path(run_dir)
    if getattr(model, "replay_buffer", None) is not None:
        atomic_write(run_dir / REPLAY_BUFFER, model.save_replay_buffer)
    atomic_write(run_dir / CHECKPOINT, model.save)
    if model_path is not None:
        atomic_write(model_path, model.save)


def write_config(run_dir: str | Path, config: dict[str, Any]) -> None:
    """Write ``config.yml`` (atomically: it is rewritten on resume)."""
    atomic_write(Path(run_dir) / CONFIG, lambda tmp: tmp.write_text(yaml.safe_dump(config, sort_keys=False)))


def write_final_evaluation(run_dir: str | Path, result: dict[str, Any]) -> None:
    """Write ``final_evaluation.json``, which ``report`` prefers over the training-time evaluations."""
    text = json.dumps(result, indent=2, allow_nan=True)
    atomic_write(Path(run_dir) / FINAL_EVALUATION, lambda tmp: tmp.write_text(text))


def _stack(evaluations: Sequence[dict[str, np.ndarray]], name: str) -> np.ndarray:
    """``[n_evals, n_episodes]`` (NaN where an evaluation lacks the metric)."""
    width = max(len(e["reward"]) for e in evaluations)
    out = np.full((len(evaluations), width), np.nan)
    for i, e in enumerate(evaluations):
        if name in e:
            out[i, : len(e[name])] = e[name]
    return out


def write_evaluations(
    run_dir: str | Path,
    sb3_timesteps: Sequence[int],
    evaluations: Sequence[dict[str, np.ndarray]],
    indices_per_copy: int,
) -> None:
    """Write all evaluations of a run so far to ``evaluations.npz`` and ``evaluations.csv``.

    The npz has SB3's ``EvalCallback`` arrays (``timesteps`` here in environment
    steps, ``results``, ``ep_lengths``) plus ``sb3_timesteps`` and one
    ``[n_evaluations, n_episodes]`` array per scenario metric; the csv one row
    of means per evaluation.

    :param sb3_timesteps: SB3's step counter at each evaluation
    :param evaluations: per evaluation, ``{"reward": [n], "length": [n], <metric>: [n], ...}``
    :param indices_per_copy: VecEnv indices per env copy (SB3 timesteps per environment step)
    """
    steps = np.array(sb3_timesteps, dtype=np.int64)
    metrics: list[str] = []
    for e in evaluations:
        metrics += [k for k in e if k not in metrics and k not in _NPZ_NAMES]
    arrays = {"timesteps": steps // indices_per_copy, "sb3_timesteps": steps}
    arrays.update({key: _stack(evaluations, name) for name, key in _NPZ_NAMES.items()})
    arrays.update({name: _stack(evaluations, name) for name in metrics})

    def write_npz(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    def write_csv(tmp: Path) -> None:
        with open(tmp, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(
                [*_NPZ_STEPS, "reward_mean", "reward_std", "length_mean", *(f"{n}_mean" for n in metrics)]
            )
            for i in range(len(steps)):
                rewards = arrays["results"][i]
                row = [int(arrays["timesteps"][i]), int(steps[i]), np.mean(rewards), np.std(rewards)]
                row += [np.mean(arrays["ep_lengths"][i]), *(np.nanmean(arrays[n][i]) for n in metrics)]
                writer.writerow(row[:2] + [f"{v:.6g}" for v in row[2:]])

    atomic_write(Path(run_dir) / EVALUATIONS_NPZ, write_npz)
    atomic_write(Path(run_dir) / EVALUATIONS_CSV, write_csv)


# -- reading -----------------------------------------------------------------------


def read_evaluations(run_dir: str | Path, up_to: int) -> tuple[list[int], list[dict[str, np.ndarray]]]:
    """The evaluations of ``evaluations.npz`` at SB3 timesteps ``<= up_to`` (none if there is no file).

    :return: ``(sb3_timesteps, evaluations)`` as :func:`write_evaluations` takes them
    """
    path = Path(run_dir) / EVALUATIONS_NPZ
    if not path.exists():
        return [], []
    with np.load(path) as data:
        metrics = _metric_names(data.files)
        keep = np.flatnonzero(data["sb3_timesteps"] <= up_to)
        steps = [int(data["sb3_timesteps"][i]) for i in keep]
        evaluations = [
            {**{name: data[key][i] for name, key in _NPZ_NAMES.items()}, **{m: data[m][i] for m in metrics}}
            for i in keep
        ]
    return steps, evaluations


def _metric_names(files: Sequence[str]) -> list[str]:
    return [k for k in files if k not in _NPZ_STEPS and k not in _NPZ_NAMES.values()]


def load_config(run_dir: str | Path) -> dict[str, Any]:
    """The ``config.yml`` of a run folder.

    Older configs call ``indices_per_copy`` ``timestep_factor``; it is returned under its new name.

    :raises ZooError: when ``run_dir`` is not a run folder
    """
    path = Path(run_dir) / CONFIG
    if not path.is_file():
        raise ZooError(
            f"{run_dir} is not a run folder (no {CONFIG}); expected <log_folder>/<algo>/<env_id>_<n>/"
        )
    try:
        config = yaml.safe_load(path.read_text())
    except yaml.YAMLError:
        config = None
    if not isinstance(config, dict) or not {"algo", "env", "hyperparams"} <= set(config):
        raise ZooError(f"{path} is not a sb3-mqf run config (needs algo, env and hyperparams)")
    if "timestep_factor" in config:
        config.setdefault("indices_per_copy", config.pop("timestep_factor"))
    return config


# -- finding runs ------------------------------------------------------------------


def _run_pattern(env_id: str) -> re.Pattern[str]:
    return re.compile(rf"^{re.escape(env_id)}_(\d+)$")


def numbered_runs(log_folder: str | Path, algo: str, env_id: str) -> list[tuple[int, Path]]:
    """``(n, folder)`` of every ``<log_folder>/<algo>/<env_id>_<n>``, by ``n``."""
    root = Path(log_folder) / algo
    pattern = _run_pattern(env_id)
    found = ((m, p) for p in (root.iterdir() if root.is_dir() else []) if (m := pattern.match(p.name)))
    return sorted((int(m.group(1)), p) for m, p in found)


def allocate_run_dirs(log_folder: str | Path, algo: str, env_id: str, count: int) -> list[Path]:
    """Create ``count`` new run folders ``<log_folder>/<algo>/<env_id>_<n>`` with rl-zoo's numbering.

    Folders are created here, in the parent process, with ``exist_ok=False``,
    so parallel jobs (or two ``train`` commands) never share one.
    """
    root = Path(log_folder) / algo
    root.mkdir(parents=True, exist_ok=True)
    runs: list[Path] = []
    while len(runs) < count:
        used = numbered_runs(log_folder, algo, env_id)
        candidate = root / f"{env_id}_{used[-1][0] + 1 if used else 1}"
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        runs.append(candidate)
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
    for number, path in runs:
        if number == exp_id:
            return path
    raise ZooError(f"no run {env_id}_{exp_id} under {root}; runs: {', '.join(p.name for _, p in runs)}")


def latest_run_of_each_seed(
    log_folder: str | Path, algo: str, env_id: str, seeds: Sequence[int]
) -> list[Path]:
    """The latest run of ``algo`` on ``env_id`` with each of ``seeds`` (in that order).

    :raises ZooError: naming the seeds that have no run
    """
    found: dict[int, Path] = {}
    for _, path in numbered_runs(log_folder, algo, env_id):
        if (path / CONFIG).is_file():
            found[int(load_config(path)["seed"])] = path  # later runs overwrite earlier ones
    missing = [s for s in seeds if s not in found]
    if missing:
        root = Path(log_folder) / algo
        raise ZooError(f"no run of {algo} on {env_id} with seed(s) {missing} under {root}")
    return [found[s] for s in seeds]


@dataclass
class Run:
    """One run folder and its config, as ``plot`` and ``report`` read it."""

    path: Path
    config: dict[str, Any]

    @property
    def label(self) -> str:
        """The method that ran (``MQF``, ``MADDPG-Team``, ...), from the config."""
        return method_label(self.config["algo"], self.config.get("hyperparams", {}))

    @property
    def env(self) -> str:
        return str(self.config["env"])

    @property
    def budget(self) -> int | None:
        """Training budget in environment steps (``None`` when the config does not say)."""
        steps = self.config.get("timesteps", {}).get("env_steps", {}).get("n_timesteps")
        return None if steps is None else int(steps)

    def curve(self, metric: str) -> tuple[np.ndarray, np.ndarray]:
        """Environment steps and the mean of ``metric`` over each evaluation's episodes.

        :raises ZooError: no evaluations, or no such metric in them
        """
        path = self.path / EVALUATIONS_NPZ
        if not path.is_file():
            raise ZooError(f"{self.path} has no {EVALUATIONS_NPZ} yet")
        with np.load(path) as data:
            key = _NPZ_NAMES.get(metric, metric)
            if key not in data.files:
                known = [*_NPZ_NAMES, *_metric_names(data.files)]
                raise ZooError(
                    f"{self.path}: no metric {metric!r} in {EVALUATIONS_NPZ}; metrics: {', '.join(known)}"
                )
            return data["timesteps"].astype(np.int64), np.nanmean(data[key], axis=1)

    def final(self, metric: str) -> float | None:
        """The run's final value of ``metric``: ``final_evaluation.json`` if ``evaluate`` wrote one,
        else the last training-time evaluation; ``None`` when the run has neither or lacks the metric."""
        final = self.path / FINAL_EVALUATION
        if final.is_file():
            value = json.loads(final.read_text()).get("metrics", {}).get(metric, {}).get("mean")
            return None if value is None or math.isnan(value) else float(value)
        try:
            _, values = self.curve(metric)
        except ZooError:
            return None
        return float(values[-1]) if len(values) else None


def find_runs(log_folder: str | Path, env_id: str | None = None) -> list[Run]:
    """Every run at any depth under ``log_folder`` (of ``env_id`` when given), sorted by path.

    :raises ZooError: when ``log_folder`` is not a folder
    """
    root = Path(log_folder)
    if not root.is_dir():
        raise ZooError(f"log folder {root} does not exist")
    runs = [Run(path.parent, load_config(path.parent)) for path in sorted(root.rglob(CONFIG))]
    return [run for run in runs if env_id is None or run.env == env_id]


def check_one_budget(runs: Sequence[Run]) -> None:
    """Refuse to pool runs of one method and env trained for different budgets into one mean.

    :raises ZooError: naming the method, env, budgets and folders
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
