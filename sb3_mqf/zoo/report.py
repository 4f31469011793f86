"""``sb3-mqf report``: the paper's Tables 1 and 2 as Markdown, from run folders, and a table
of any other env the folder holds runs of.

A cell is the mean over seeds of each run's final value, ``± `` the 95%
Student's t half-width over seeds, and the number of seeds: ``80.12 ± 1.03
(n=5)``. A run's final value is its ``final_evaluation.json`` (written by
``sb3-mqf evaluate``, the paper's protocol with ``-n 10000``) when present,
else the mean of its last training-time evaluation. The paper's scenarios get
the paper's columns; any other env (``mpe2.simple_spread_v3:parallel_env``, a
``module:callable`` of the user's) gets a table of its own with the metrics its
runs logged, team reward first. ``--paper`` adds the paper's number (mean ± 95%
CI over its runs) after ours, on the paper's scenarios only. Only complete runs
count: unfinished ones are left out with one line naming them, or, with
``--include-unfinished``, pooled in and their method marked ``*``. An interval
of a bounded metric (success and balance rates) that would leave ``[0, 1]`` is
clipped to it and written ``mean [low, high]``. Runs of one env built with
different ``--env-kwargs``, or of one method and env with different budgets, are
refused rather than pooled.

``--statistics`` adds (:mod:`sb3_mqf.zoo.stats`): each table again as the
interquartile mean over seeds, with its percentile bootstrap interval where a
cell has :data:`~sb3_mqf.zoo.stats.MIN_BOOTSTRAP_RUNS` seeds or more; per
scenario the env steps each method's mean greedy curve took to reach 90% of the
paper's final MQF team reward, and its training time; per scenario MQF against
IQF and against the paper's best DDPG-family method of the scenario (chosen from
the paper's Table alone), by Welch's t-test, the Mann-Whitney U test and
``P(MQF > other)``, each worded by its p; and across scenarios the probabilities
of improvement P(MQF > IQF) and P(MQF > that DDPG-family method), and each
method's IQM of normalised team rewards (``(score - random) / (paper's best -
random)``, a uniform random policy measured once per scenario and kept in
``<log_folder>/random_policy.json``) over the scenarios every method shares and
over each one's own, all with stratified bootstrap intervals. ``--per-seed``
adds each run's final values, one row per method and seed. ``-f`` may name several
folders, whose runs are pooled (one method on one env from two of them is refused);
``--against`` adds every method set against reference methods
(:mod:`sb3_mqf.zoo.against`), the table of an ablation.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sb3_mqf.zoo.against import render_against
from sb3_mqf.zoo.errors import DamagedFileError, ZooError
from sb3_mqf.zoo.files import write_output
from sb3_mqf.zoo.paper import (
    SCENARIOS,
    TABLES,
    scenario_order,
)
from sb3_mqf.zoo.report_statistics import (
    render_aggregates,
    render_comparisons,
    render_efficiency,
    render_statistics,
)
from sb3_mqf.zoo.runs import (
    Run,
    check_comparable,
    check_folders_apart,
    find_runs,
    one_run_per_seed,
    split_unfinished,
)
from sb3_mqf.zoo.tables import cell_values, layouts, metrics_of, render_per_seed, render_table

__all__ = [
    "cell_values",
    "layouts",
    "metrics_of",
    "render_aggregates",
    "render_comparisons",
    "render_efficiency",
    "render_per_seed",
    "render_report",
    "render_table",
    "report_command",
    "with_protocol",
]


def render_report(
    log_folder: str | Path | Sequence[str | Path],
    *,
    paper: bool = False,
    table: str = "all",
    envs: list[str] | None = None,
    statistics: bool = False,
    per_seed: bool = False,
    include_unfinished: bool = False,
    protocol: str = "starts",
    against: Sequence[str] = (),
) -> str:
    """The report's Markdown for the runs under ``log_folder``, or under several folders pooled
    (``sb3-mqf report``'s options as keywords).

    ``table="all"`` shows each of the paper's tables that has runs (every one with ``paper``,
    for the paper's numbers), then one table per other env with runs; ``1`` or ``2`` that table.
    ``against`` adds the table of every method against those methods (:mod:`sb3_mqf.zoo.against`).
    """
    folders = [log_folder] if isinstance(log_folder, str | Path) else list(log_folder)
    log_folder = " ".join(map(str, folders))  # in messages
    runs = find_runs(folders)
    if not runs:
        raise ZooError(f"no runs under {log_folder}")
    runs = readable_finals(runs, protocol)
    if protocol != "starts":
        runs = with_protocol(runs, protocol)
        if not runs:
            raise ZooError(f"no run under {log_folder} has a final evaluation of protocol {protocol!r}")
    runs = split_unfinished(runs, include_unfinished, "report")
    if not runs:
        raise ZooError(f"no finished runs under {log_folder} (--include-unfinished counts the others)")
    with_runs = {run.env for run in runs}
    if envs is not None:
        unknown = [env for env in envs if env not in SCENARIOS and env not in with_runs]
        if unknown:
            raise ZooError(
                f"--env {' '.join(unknown)}: no runs under {log_folder} and not one of the paper's scenarios; "
                f"envs with runs: {', '.join(sorted(with_runs, key=scenario_order))}; "
                f"the paper's: {', '.join(SCENARIOS)}"
            )
        # The checks and their messages concern the envs shown only.
        shown = [run for run in runs if run.env in envs]
        if not shown and not paper:
            raise ZooError(
                f"--env {' '.join(envs)}: no finished runs under {log_folder} (--paper shows the paper's "
                f"numbers alone); envs with runs: {', '.join(sorted(with_runs, key=scenario_order))}"
            )
        runs, with_runs = shown, {run.env for run in shown}
    if len(folders) > 1:
        check_folders_apart(runs, folders)
    runs = one_run_per_seed(runs, "report")
    check_comparable(runs)
    marked = {run.label for run in runs if not run.complete}
    values = cell_values(runs)
    if not values and not paper:
        raise ZooError(
            f"no run under {' '.join(map(str, folders))} has a value yet (named above): evaluate or train them, "
            "or add --paper for the paper's numbers alone"
        )
    layout = layouts(runs)
    if table == "all":
        tables = [
            t
            for t, (_, columns) in layout.items()
            if (paper and t in TABLES) or any(env in with_runs for env, _, _ in columns)
        ]
    else:
        tables = [table]
    if envs is not None:
        tables = [t for t in tables if any(env in envs for env, _, _ in layout[t][1])]
        if not tables:
            raise ZooError(f"--env {' '.join(envs)}: no column in table {table}")
    how = "" if protocol == "starts" else f" (protocol {protocol}: final_evaluation_{protocol}.json)"
    intro = (
        f"Final greedy evaluation{how}: mean ± 95% CI (Student's t over seeds; rates clipped to [0, 1] as [low, high]), n = seeds"
        + (
            "; after 'vs': the paper (mean ± 95% CI over its runs)."
            if paper and set(tables) & set(TABLES)
            else "."
        )
    )
    if marked:
        intro += " \\* counts unfinished runs (--include-unfinished)."
    sections = [render_table(t, values, paper, envs, marked, layout=layout[t]) for t in tables]
    if against:
        sections.append(render_against(runs, values, list(against)))
    if statistics:  # the random policy's scores are kept in the first folder
        sections += render_statistics(runs, values, tables, envs, folders[0], marked, layout)
    if per_seed:
        shown_envs = [env for t in tables for env, _, _ in layout[t][1] if envs is None or env in envs]
        sections.append(render_per_seed(runs, shown_envs))
    return intro + "\n\n" + "\n\n".join(sections) + "\n"


def readable_finals(runs: list[Run], protocol: str) -> list[Run]:
    """The runs whose ``protocol`` final evaluation, if any, can be read; a damaged one is left out
    (its training-time curve would mix protocols), named with why in one line on stderr."""
    kept: list[Run] = []
    damaged: list[str] = []
    for run in runs:
        candidate = dataclasses.replace(run, protocol=protocol)
        try:
            _ = candidate.final_evaluation  # read once and kept (a cached property)
        except DamagedFileError as exc:
            damaged.append(str(exc))
        else:
            kept.append(candidate)
    if damaged and not kept:
        raise ZooError("; ".join(damaged))
    if damaged:
        print(f"sb3-mqf report: leaving out {len(damaged)} run(s): {'; '.join(damaged)}", file=sys.stderr)
    return kept


def with_protocol(runs: list[Run], protocol: str) -> list[Run]:
    """The runs whose final value is their ``protocol`` evaluation; those without one are left out
    (a training-time evaluation would mix protocols), named in one line on stderr."""
    kept: list[Run] = []
    missing: list[Run] = []
    for run in runs:
        if run.protocol != protocol:  # runs from readable_finals carry it, their file read already
            run = dataclasses.replace(run, protocol=protocol)
        (kept if run.final_evaluation is not None else missing).append(run)
    if missing:
        names = ", ".join(str(run.path) for run in missing)
        print(
            f"sb3-mqf report: leaving out {len(missing)} run(s) without a {protocol!r} final evaluation "
            f"(sb3-mqf evaluate RUN --protocol {protocol}): {names}",
            file=sys.stderr,
        )
    return kept


def report_command(args: Any) -> int:
    """Run ``sb3-mqf report`` from parsed arguments."""
    text = render_report(
        args.log_folder,
        paper=args.paper,
        table=args.table,
        envs=args.env,
        statistics=args.statistics,
        per_seed=args.per_seed,
        include_unfinished=args.include_unfinished,
        protocol=getattr(args, "protocol", "starts"),
        against=getattr(args, "against", None) or (),
    )
    if args.output:
        write_output(args.output, lambda tmp: tmp.write_text(text))
        print(f"wrote {args.output}")
    else:
        print(text, end="")
    return 0
