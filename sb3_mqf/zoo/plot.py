"""``sb3-mqf plot``: learning curves like the paper's figures.

For one env, each method's curve is the mean over its seeds of the greedy
evaluation (team reward, or ``--metric``) against environment steps, with a
95% confidence band over seeds (Student's t; no band for a single seed).
Seeds are aligned on the evaluation steps they all have. Unfinished runs
(interrupted, killed, still training) are left out, with one line naming them;
``--include-unfinished`` keeps them, and marks their method ``*`` in the legend
(such a run shortens its method's curve instead of skewing it).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.paper import METHODS, METRIC_NAMES
from sb3_mqf.zoo.run_folder import EVALUATIONS_NPZ, env_folder_name
from sb3_mqf.zoo.runs import Run, check_one_budget, find_runs, split_unfinished
from sb3_mqf.zoo.stats import mean_ci

__all__ = ["curves", "plot_command", "plot_curves"]


def curves(runs: list[Run], metric: str) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, int]]:
    """``label -> (env steps, mean over seeds, CI half-width, n seeds)`` on the steps all seeds share."""
    by_label: dict[str, list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)
    for run in runs:
        by_label[run.label].append(run.curve(metric))
    out = {}
    for label, items in by_label.items():
        common = items[0][0]
        for steps, _ in items[1:]:
            common = np.intersect1d(common, steps)
        if common.size == 0:
            continue
        table = np.stack([values[np.searchsorted(steps, common)] for steps, values in items])  # [seeds, T]
        stats = [mean_ci(table[:, t]) for t in range(common.size)]
        out[label] = (common, np.array([s[0] for s in stats]), np.array([s[1] for s in stats]), len(items))
    return out


def _order(label: str) -> tuple[int, str]:
    return (METHODS.index(label) if label in METHODS else len(METHODS), label)


def plot_curves(runs: list[Run], metric: str, output: str | Path, title: str | None = None) -> Path:
    """Draw the curves of ``runs`` into a PNG at ``output``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = curves(runs, metric)
    if not data:
        raise ZooError("the runs share no evaluation steps; nothing to plot")
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    unfinished = {run.label for run in runs if not run.complete}
    for label in sorted(data, key=_order):
        steps, mean, half, n = data[label]
        name = f"{label}{'*' if label in unfinished else ''} ({n} seed{'s' if n > 1 else ''})"
        (line,) = ax.plot(steps, mean, label=name, linewidth=1.6)
        if n > 1:
            ax.fill_between(steps, mean - half, mean + half, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(METRIC_NAMES.get(metric, metric))
    ax.set_title(title or f"{runs[0].env}: greedy evaluation, mean and 95% CI over seeds", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="* with unfinished runs" if unfinished else None, title_fontsize=7)
    fig.tight_layout()
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(output)
    plt.close(fig)
    return output


def plot_command(args: Any) -> int:
    """Run ``sb3-mqf plot`` from parsed arguments."""
    runs = find_runs(args.log_folder, args.env)
    if args.algos:
        runs = [r for r in runs if r.config["algo"] in args.algos]
    runs = [r for r in runs if (r.path / EVALUATIONS_NPZ).is_file()]
    runs = split_unfinished(runs, args.include_unfinished, "plot")
    if not runs:
        raise ZooError(f"no finished, evaluated runs of {args.env} under {args.log_folder}")
    check_one_budget(runs)
    output = args.output or Path(args.log_folder) / f"{env_folder_name(args.env)}_{args.metric}.png"
    path = plot_curves(runs, args.metric, output, args.title)
    print(f"wrote {path} ({len(runs)} runs)")
    return 0
