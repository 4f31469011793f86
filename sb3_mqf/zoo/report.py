"""``sb3-mqf report``: the paper's Tables 1 and 2 as Markdown, from run folders.

A cell is the mean over seeds of each run's final value, ``± `` the 95%
Student's t half-width over seeds, and the number of seeds: ``80.12 ± 1.03
(n=5)``. A run's final value is its ``final_evaluation.json`` (written by
``sb3-mqf evaluate``, the paper's protocol with ``-n 10000``) when present,
else the mean of its last training-time evaluation. ``--paper`` adds the
paper's number (mean ± 95% CI over its runs) after ours. Only complete runs
count: unfinished ones are left out with one line naming them, or, with
``--include-unfinished``, pooled in and their method marked ``*``.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

from sb3_mqf.zoo.algos import ALGOS
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.paper import METHODS, METRIC_NAMES, PAPER, TABLES
from sb3_mqf.zoo.runs import Run, check_one_budget, find_runs, split_unfinished
from sb3_mqf.zoo.stats import mean_ci

__all__ = ["cell_values", "render_table", "report_command"]


def cell_values(runs: list[Run]) -> dict[tuple[str, str, str], list[float]]:
    """``(label, env_id, metric) -> [final value of each seed]`` for every metric of the paper's tables."""
    metrics_of = {env: metrics for _, columns in TABLES.values() for env, _, metrics in columns}
    out: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    for run in runs:
        for metric in metrics_of.get(run.env, []):
            value = run.final(metric)
            if value is not None:
                out[(run.label, run.env, metric)].append(value)
    return out


#: Labels of the methods the paper does not compare.
BEYOND_PAPER = {spec.label for spec in ALGOS.values() if spec.beyond_paper}


def _fmt(mean: float, half: float) -> str:
    return f"{mean:.2f}" if math.isnan(half) else f"{mean:.2f} ± {half:.2f}"


def render_table(
    table: str,
    values: dict[tuple[str, str, str], list[float]],
    paper: bool = False,
    envs: list[str] | None = None,
    marked: set[str] | None = None,
) -> str:
    """One of the paper's tables as Markdown (rows: methods; columns: env x metric), only the
    columns of ``envs`` when given; methods in ``marked`` (with unfinished runs) get a ``*``."""
    title, columns = TABLES[table]
    if envs is not None:
        columns = [column for column in columns if column[0] in envs]
    labels = {label for (label, env, _) in values if any(env == c[0] for c in columns)}
    rows = [m for m in METHODS if m in labels or paper] + sorted(labels - set(METHODS))
    header = ["method"] + [f"{short} {METRIC_NAMES[m]}" for _, short, metrics in columns for m in metrics]
    lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for label in rows:
        cells = [f"{label}*" if label in (marked or set()) else label]
        for env, _, metrics in columns:
            for metric in metrics:
                seeds = values.get((label, env, metric), [])
                mean, half, n = mean_ci(seeds)
                ours = f"{_fmt(mean, half)} (n={n})" if n else "–"
                if paper:
                    ref = PAPER.get(label, {}).get((env, metric))
                    ours += f" vs {_fmt(*ref)}" if ref is not None else " vs –"
                cells.append(ours)
        lines.append("| " + " | ".join(cells) + " |")
    if not rows:
        lines.append("| _no runs_ |" + " |" * (len(header) - 1))
    beyond = [label for label in rows if label in BEYOND_PAPER]
    if beyond:
        lines += ["", f"Beyond the paper's methods (no paper number): {', '.join(beyond)}."]
    return "\n".join(lines)


def report_command(args: Any) -> int:
    """Run ``sb3-mqf report`` from parsed arguments."""
    runs = find_runs(args.log_folder)
    if not runs:
        raise ZooError(f"no runs under {args.log_folder}")
    runs = split_unfinished(runs, args.include_unfinished, "report")
    if not runs:
        raise ZooError(f"no finished runs under {args.log_folder} (--include-unfinished counts the others)")
    check_one_budget(runs)
    marked = {run.label for run in runs if not run.complete}
    values = cell_values(runs)
    tables = ["1", "2"] if args.table == "all" else [args.table]
    envs = args.env
    if envs is not None:
        known = [env for _, columns in TABLES.values() for env, _, _ in columns]
        unknown = [env for env in envs if env not in known]
        if unknown:
            raise ZooError(f"--env {' '.join(unknown)}: not in the paper's tables; valid: {', '.join(known)}")
        tables = [t for t in tables if any(env in envs for env, _, _ in TABLES[t][1])]
        if not tables:
            raise ZooError(f"--env {' '.join(envs)}: no column in table {args.table}")
    intro = "Final greedy evaluation: mean ± 95% CI (Student's t over seeds), n = seeds" + (
        "; after 'vs': the paper (mean ± 95% CI over its runs)." if args.paper else "."
    )
    if marked:
        intro += " \\* counts unfinished runs (--include-unfinished)."
    text = (
        intro + "\n\n" + "\n\n".join(render_table(t, values, args.paper, envs, marked) for t in tables) + "\n"
    )
    if args.output:
        Path(args.output).write_text(text)
        print(f"wrote {args.output}")
    else:
        print(text, end="")
    return 0
