"""Finding run folders and reading their evaluations (shared by ``plot`` and ``report``).

A run is any folder under the log folder, at any depth, with a ``config.yml``
(``<log_folder>/<algo>/<env_id>_<n>/`` as ``train`` writes them, or one more
level such as ``docs/results/<scenario>/<algo>/<env_id>_<n>/``); its
method label (``MQF``, ``MADDPG-Team``, ...) comes from the config, so runs
are grouped by what ran, whatever folder they sit in.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.algos import method_label
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.train import CONFIG, load_config

__all__ = ["Run", "check_one_budget", "find_runs"]


@dataclass
class Run:
    """One run folder and its config."""

    path: Path
    config: dict[str, Any]

    @property
    def label(self) -> str:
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
        path = self.path / "evaluations.npz"
        if not path.is_file():
            raise ZooError(f"{self.path} has no evaluations.npz yet")
        with np.load(path) as data:
            key = {"reward": "results", "length": "ep_lengths"}.get(metric, metric)
            if key not in data.files:
                known = ["reward", "length"] + [
                    k for k in data.files if k not in ("timesteps", "sb3_timesteps", "results", "ep_lengths")
                ]
                raise ZooError(
                    f"{self.path}: no metric {metric!r} in evaluations.npz; metrics: {', '.join(known)}"
                )
            return data["timesteps"].astype(np.int64), np.nanmean(data[key], axis=1)

    def final(self, metric: str) -> float | None:
        """The run's final value of ``metric``: ``final_evaluation.json`` if ``evaluate`` wrote one,
        else the last training-time evaluation; ``None`` when the run has neither or lacks the metric."""
        final = self.path / "final_evaluation.json"
        if final.is_file():
            metrics = json.loads(final.read_text()).get("metrics", {})
            value = metrics.get(metric, {}).get("mean")
            return None if value is None or math.isnan(value) else float(value)
        try:
            _, values = self.curve(metric)
        except ZooError:
            return None
        return float(values[-1]) if len(values) else None


def find_runs(log_folder: str | Path, env_id: str | None = None) -> list[Run]:
    """All runs under ``log_folder`` (of ``env_id`` when given), sorted by algorithm and run number.

    :raises ZooError: when ``log_folder`` is not a folder
    """
    root = Path(log_folder)
    if not root.is_dir():
        raise ZooError(f"log folder {root} does not exist")
    runs = []
    for config_path in sorted(root.rglob(CONFIG)):
        config = load_config(config_path.parent)
        if env_id is None or config["env"] == env_id:
            runs.append(Run(config_path.parent, config))
    return runs


def check_one_budget(runs: list[Run]) -> None:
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
