"""``sb3-mqf plot``: learning curves like the paper's figures.

For one env (``--env``; without it, one PNG per env of the folder), each
method's curve is the mean over its seeds of the greedy evaluation (team
reward, or ``--metric``) against environment steps, with the 95% Student's t
band over seeds (no band for a single seed; a rate's band kept in [0, 1]), and the paper's final
value of the method, where it has one, as a marker with its interval at the
right edge. The value axis spans what was measured (every seed's values and the paper's
markers): a band wider than that, as at two seeds (t = 12.7), is cut at the axis rather than
flattening every curve. Seeds are aligned on the evaluation steps they all have. Unfinished runs
(interrupted, killed, still training) are left out, with one line naming them;
``--include-unfinished`` keeps them, and marks their method ``*`` in the legend
(such a run shortens its method's curve instead of skewing it).
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.files import write_output
from sb3_mqf.zoo.formats import BOUNDED
from sb3_mqf.zoo.paper import METRIC_NAMES, PAPER, method_order
from sb3_mqf.zoo.run_folder import env_folder_name
from sb3_mqf.zoo.runs import Run, check_comparable, check_folders_apart, find_runs, split_unfinished
from sb3_mqf.zoo.stats import mean_band

__all__ = ["curves", "plot_command", "plot_curves", "value_limits"]


def curves(runs: list[Run], metric: str) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, int]]:
    """``label -> (env steps, mean over seeds, seeds [n, T], n seeds)`` on the steps all seeds share."""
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
        out[label] = (common, table.mean(axis=0), table, len(items))
    return out


def value_limits(tables: list[np.ndarray], marks: list[tuple[float, float]]) -> tuple[float, float]:
    """The value axis: every seed's values and each paper marker ``(value, half-width)``, 5% margins."""
    values = np.concatenate([t.ravel() for t in tables] + [np.array([v - e, v + e]) for v, e in marks])
    values = values[np.isfinite(values)]
    low, high = float(values.min()), float(values.max())
    margin = 0.05 * (high - low) if high > low else 1.0
    return low - margin, high + margin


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
    right = max(float(steps[-1]) for steps, _, _, _ in data.values())
    marks: list[tuple[float, float]] = []
    for label in sorted(data, key=method_order):
        steps, mean, table, n = data[label]
        name = f"{label}{'*' if label in unfinished else ''} ({n} seed{'s' if n > 1 else ''})"
        (line,) = ax.plot(steps, mean, label=name, linewidth=1.6)
        if n > 1:
            low, high = mean_band(table)
            if metric in BOUNDED:
                low, high = np.clip(low, 0.0, 1.0), np.clip(high, 0.0, 1.0)
            ax.fill_between(steps, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
        paper = PAPER.get(label, {}).get((runs[0].env, metric))
        if paper is not None:
            marks.append((float(paper[0]), float(paper[1])))
            ax.errorbar(
                [right * 1.02],
                [paper[0]],
                yerr=[paper[1]],
                fmt="D",
                color=line.get_color(),
                markersize=4,
                capsize=2,
            )
    ax.set_ylim(*value_limits([table for _, _, table, _ in data.values()], marks))
    ax.set_xlabel(
        "environment steps" + ("  (◆ the paper's final values, at its full budget)" if marks else "")
    )
    ax.set_ylabel(METRIC_NAMES.get(metric, metric))
    ax.set_title(title or f"{runs[0].env}: greedy evaluation, mean and 95% t interval over seeds", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="* with unfinished runs" if unfinished else None, title_fontsize=7)
    fig.tight_layout()
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    try:
        write_output(output, fig.savefig)
    finally:
        plt.close(fig)
    return output


def is_image_file(output: str | Path) -> bool:
    """Whether ``-o`` names one image (a suffix matplotlib writes: .png, .pdf, .svg, ...), not a folder."""
    from matplotlib.backend_bases import FigureCanvasBase

    return Path(output).suffix.lower().lstrip(".") in FigureCanvasBase.get_supported_filetypes()


def _has(run: Run, metric: str) -> bool:
    try:
        run.curve(metric)
    except ZooError:
        return False
    return True


def plot_command(args: Any) -> int:
    """Run ``sb3-mqf plot`` from parsed arguments."""
    folders = [args.log_folder] if isinstance(args.log_folder, str) else list(args.log_folder)
    runs = find_runs(folders, args.env)
    if args.algos:
        have = sorted({r.config["algo"] for r in runs})
        missing = [algo for algo in args.algos if algo not in have]
        if missing:
            raise ZooError(
                f"--algos {' '.join(missing)}: no such runs under {' '.join(folders)}"
                f" (runs of: {', '.join(have) or 'none'})"
            )
        runs = [r for r in runs if r.config["algo"] in args.algos]
    runs = [r for r in runs if r.folder.evaluations_npz.is_file()]
    runs = split_unfinished(runs, args.include_unfinished, "plot")
    if not runs:
        which = args.env or "any env"
        raise ZooError(f"no finished, evaluated runs of {which} under {' '.join(folders)}")
    check_comparable(runs)
    check_folders_apart(runs, folders)
    envs = sorted({run.env for run in runs})
    to_file = args.output is not None and is_image_file(args.output)
    if args.env is None and to_file and len(envs) > 1:
        raise ZooError(f"-o {args.output}: one image for {len(envs)} envs; pass --env, or a folder as -o")
    if args.env is None:  # every env: those whose runs do not log the metric are passed over
        logged = {env for env in envs if all(_has(run, args.metric) for run in runs if run.env == env)}
        skipped = [env for env in envs if env not in logged]
        if skipped:
            print(
                f"sb3-mqf plot: no {args.metric!r} in the runs of {', '.join(skipped)}; not plotted",
                file=sys.stderr,
            )
        envs = [env for env in envs if env in logged]
        if not envs:
            raise ZooError(f"no runs under {' '.join(folders)} log the metric {args.metric!r}")
    for env in envs:
        of_env = [run for run in runs if run.env == env]
        name = f"{env_folder_name(env)}_{args.metric}.png"
        if args.output is None:
            output = Path(folders[0]) / name
        elif to_file:
            output = Path(args.output)
        else:
            output = Path(args.output) / name
        path = plot_curves(of_env, args.metric, output, args.title)
        print(f"wrote {path} ({len(of_env)} runs)")
    return 0
