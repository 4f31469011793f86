"""Greedy evaluations: the files that keep them.

The episodes are played by :func:`sb3_mqf.common.evaluation.collect_episodes`
(training-time evaluations, ``evaluate``, ``optimize`` and the random-policy
baseline all play through it). Here: the format of a run's ``evaluations.npz`` /
``evaluations.csv`` and of its ``final_evaluation.json``;
:class:`~sb3_mqf.zoo.run_folder.RunFolder` says where they lie. :func:`final_evaluation`
builds the last one's record from the episodes (:func:`summarize`: their means and 95%
intervals).
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.errors import DamagedFileError, ZooError, one_line
from sb3_mqf.zoo.stats import mean_ci

__all__ = [
    "file_writers",
    "final_evaluation",
    "final_evaluation_text",
    "parse_final_evaluation",
    "read_npz",
    "read_npz_curve",
    "summarize",
]

#: ``evaluations.npz`` keeps SB3's names for the two per-episode arrays; other arrays are metrics.
_NPZ_NAMES = {"reward": "results", "length": "ep_lengths"}
_NPZ_STEPS = ("timesteps", "sb3_timesteps")


# -- evaluations.npz / evaluations.csv -----------------------------------------------


def _stack(evaluations: Sequence[dict[str, np.ndarray]], name: str) -> np.ndarray:
    """``[n_evals, n_episodes]`` (NaN where an evaluation lacks the metric)."""
    width = max(len(e["reward"]) for e in evaluations)
    out = np.full((len(evaluations), width), np.nan)
    for i, e in enumerate(evaluations):
        if name in e:
            out[i, : len(e[name])] = e[name]
    return out


def file_writers(
    sb3_timesteps: Sequence[int], evaluations: Sequence[dict[str, np.ndarray]], indices_per_copy: int
) -> tuple[Callable[[Path], None], Callable[[Path], None]]:
    """The writers of ``evaluations.npz`` and ``evaluations.csv`` of all evaluations of a run so far.

    The npz has SB3's ``EvalCallback`` arrays (``timesteps`` here in environment
    steps, ``results``, ``ep_lengths``) plus ``sb3_timesteps`` and one
    ``[n_evaluations, n_episodes]`` array per scenario metric; the csv one row
    of means per evaluation.

    :param sb3_timesteps: SB3's step counter at each evaluation
    :param evaluations: per evaluation, ``{"reward": [n], "length": [n], <metric>: [n], ...}``
    :param indices_per_copy: VecEnv indices per env copy (SB3 timesteps per environment step)
    :return: ``(write_npz, write_csv)``, each writing its file to the path it is given
    """
    steps = np.array(sb3_timesteps, dtype=np.int64)
    metrics: list[str] = []
    for e in evaluations:
        metrics += [k for k in e if k not in metrics and k not in _NPZ_NAMES]
    # Any: numpy's stub checks every ** value against savez's allow_pickle: bool too
    arrays: dict[str, Any] = {"timesteps": steps // indices_per_copy, "sb3_timesteps": steps}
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

    return write_npz, write_csv


def read_npz(path: Path, up_to: int) -> tuple[list[int], list[dict[str, np.ndarray]]]:
    """The evaluations of an ``evaluations.npz`` at SB3 timesteps ``<= up_to``.

    :return: ``(sb3_timesteps, evaluations)`` as :func:`file_writers` takes them
    :raises DamagedFileError: when the file cannot be read
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            metrics = _metric_names(data.files)
            keep = np.flatnonzero(data["sb3_timesteps"] <= up_to)
            steps = [int(data["sb3_timesteps"][i]) for i in keep]
            evaluations = [
                {**{n: data[key][i] for n, key in _NPZ_NAMES.items()}, **{m: data[m][i] for m in metrics}}
                for i in keep
            ]
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        raise DamagedFileError(path, one_line(exc), "delete it to redo the evaluations") from None
    return steps, evaluations


def read_npz_curve(path: Path, metric: str, run: object) -> tuple[np.ndarray, np.ndarray]:
    """Environment steps and the mean of ``metric`` over each evaluation's episodes of an
    ``evaluations.npz`` (``run`` names the run in messages).

    :raises ZooError: a damaged file, or no such metric in it
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            key = _NPZ_NAMES.get(metric, metric)
            if key not in data.files:
                known = [*_NPZ_NAMES, *_metric_names(data.files)]
                raise ZooError(f"{run}: no metric {metric!r} in {path.name}; metrics: {', '.join(known)}")
            return data["timesteps"].astype(np.int64), np.nanmean(data[key], axis=1)
    except (KeyboardInterrupt, MemoryError, ZooError):
        raise
    except Exception as exc:
        raise DamagedFileError(path, one_line(exc), "move the run out of the log folder") from None


def _metric_names(files: Sequence[str]) -> list[str]:
    return [k for k in files if k not in _NPZ_STEPS and k not in _NPZ_NAMES.values()]


# -- final_evaluation.json -----------------------------------------------------------

#: A JSON list of numbers as ``indent`` spreads it, one number a line (10 000 episode returns).
_NUMBER = r"(?:-?(?:\d+(?:\.\d*)?(?:[eE][-+]?\d+)?|Infinity)|NaN)"
_NUMBER_LIST = re.compile(rf"\[\s*({_NUMBER}(?:,\s*{_NUMBER})*)\s*\]")


def summarize(episodes: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """``{name: {"mean", "ci95", "std", "n"}}`` of each per-episode array (Student's t interval), the
    ``metrics`` of ``final_evaluation.json``."""
    summary = {}
    for name, values in episodes.items():
        mean, half, n = mean_ci(values)
        summary[name] = {
            "mean": mean,
            "ci95": half,
            "std": float(np.std(values, ddof=1)) if n > 1 else math.nan,
            "n": n,
        }
    return summary


def final_evaluation(
    episodes: dict[str, np.ndarray], summary: dict[str, dict[str, float]], **fields: Any
) -> dict[str, Any]:
    """``evaluate``'s result: ``fields`` (how the episodes were played), their ``metrics`` (``summary``,
    of :func:`summarize`), and each episode's team return and metrics, so any interval can be recomputed."""
    return {
        **fields,
        "metrics": summary,
        "episode_returns": [float(r) for r in episodes["reward"]],
        "episode_metrics": {
            name: [float(v) for v in values] for name, values in episodes.items() if name != "reward"
        },
    }


def final_evaluation_text(result: dict[str, Any]) -> str:
    """``evaluate``'s result as JSON, indented, with each list of numbers on one line."""
    return _NUMBER_LIST.sub(_one_line, json.dumps(result, indent=2, allow_nan=True))


def _one_line(match: re.Match[str]) -> str:
    return "[" + ", ".join(x.strip() for x in match.group(1).split(",")) + "]"


def parse_final_evaluation(path: Path) -> dict[str, Any]:
    """A ``final_evaluation.json`` (or another ``evaluate`` result), checked.

    :raises DamagedFileError: when it is not readable JSON of that form
    """
    try:
        result = json.loads(path.read_text())
        if not isinstance(result, dict):
            raise ValueError("not a JSON object")
        metrics = result.get("metrics", {})
        if not isinstance(metrics, dict) or not all(isinstance(m, dict) for m in metrics.values()):
            raise ValueError("'metrics' is not a mapping of metric names to {mean, ci95, std, n}")
        return result
    except (ValueError, UnicodeDecodeError) as exc:
        raise DamagedFileError(path, one_line(exc), "run sb3-mqf evaluate on the run again") from None
