"""``sb3-mqf report``: the paper's Tables 1 and 2 as Markdown, from run folders.

A cell is the mean over seeds of each run's final value, ``± `` the 95%
Student's t half-width over seeds, and the number of seeds: ``80.12 ± 1.03
(n=5)``. A run's final value is its ``final_evaluation.json`` (written by
``sb3-mqf evaluate``, the paper's protocol with ``-n 10000``) when present,
else the mean of its last training-time evaluation. ``--paper`` adds the
paper's number (mean ± 95% CI over its runs) after ours. Only complete runs
count: unfinished ones are left out with one line naming them, or, with
``--include-unfinished``, pooled in and their method marked ``*``. An interval
of a bounded metric (success and balance rates) that would leave ``[0, 1]`` is
clipped to it and written ``mean [low, high]``.

``--statistics`` adds (:mod:`sb3_mqf.zoo.stats`): each table again as the
interquartile mean over seeds with its percentile bootstrap interval; per
scenario the env steps each method's mean greedy curve took to reach 90% of the
paper's final MQF team reward, and its training time; and across scenarios the
probabilities of improvement P(MQF > IQF) and P(MQF > the best DDPG-family
method of each scenario), and each method's IQM of normalised team rewards
(``(score - random) / (paper's best - random)``, a uniform random policy measured
once per scenario and kept in ``<log_folder>/random_policy.json``), both with
stratified bootstrap intervals. ``--per-seed`` adds each run's final values, one row per
method and seed.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.algos import ALGOS
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.paper import METHODS, METRIC_NAMES, PAPER, TABLES, method_order
from sb3_mqf.zoo.random_policy import cached_random_scores
from sb3_mqf.zoo.runs import Run, check_one_budget, find_runs, one_run_per_seed, split_unfinished
from sb3_mqf.zoo.stats import (
    bootstrap_ci,
    clipped_interval,
    end_trend,
    iqm,
    mean_ci,
    pooled_iqm,
    probability_of_improvement,
)

__all__ = [
    "cell_values",
    "render_aggregates",
    "render_efficiency",
    "render_per_seed",
    "render_report",
    "render_table",
    "report_command",
]


def cell_values(runs: list[Run]) -> dict[tuple[str, str, str], list[float]]:
    """``(label, env_id, metric) -> [final value of each seed]`` for every metric of the paper's tables."""
    metrics_of = {env: metrics for _, columns in TABLES.values() for env, _, metrics in columns}
    out: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    left_out = []
    for run in runs:
        found = False
        for metric in metrics_of.get(run.env, []):
            value = run.final(metric)
            if value is not None:
                out[(run.label, run.env, metric)].append(value)
                found = True
        if not found and run.env in metrics_of:
            left_out.append(f"{run.path} ({_why_no_value(run)})")
    if left_out:
        print(
            f"sb3-mqf report: leaving out {len(left_out)} run(s) without a value: {', '.join(left_out)}",
            file=sys.stderr,
        )
    return out


def _why_no_value(run: Run) -> str:
    """Why a run gives the report no value: no final evaluation, and its evaluations cannot say."""
    if run.final_evaluation is not None:
        return "its final evaluation has none of the scenario's metrics"
    try:
        run.curve("reward")
    except ZooError as exc:
        return f"no final evaluation, and {exc}"
    return "no final evaluation, and no evaluation in evaluations.npz"


#: Metrics that are rates in [0, 1]: their intervals stay inside it.
BOUNDED = {"success", "balanced"}

#: The paper's actor-critic baselines, against which claim (a) compares MQF.
DDPG_FAMILY = ("CDDPG", "IDDPG", "MADDPG-Ind", "MADDPG-Team")

#: Labels of the methods the paper does not compare.
BEYOND_PAPER = {spec.label for spec in ALGOS.values() if spec.beyond_paper}


def _fmt(mean: float, half: float, metric: str = "reward") -> str:
    if math.isnan(half):
        return f"{mean:.2f}"
    low, high = clipped_interval(mean, half, (0.0, 1.0) if metric in BOUNDED else None)
    if (low, high) != (mean - half, mean + half):
        return f"{mean:.2f} [{low:.2f}, {high:.2f}]"
    return f"{mean:.2f} ± {half:.2f}"


def _fmt_iqm(seeds: list[float]) -> str:
    if not seeds:
        return "–"
    low, high = bootstrap_ci([seeds], pooled_iqm)
    interval = "" if math.isnan(low) else f" [{low:.2f}, {high:.2f}]"
    return f"{iqm(seeds):.2f}{interval} (n={len(seeds)})"


def render_table(
    table: str,
    values: dict[tuple[str, str, str], list[float]],
    paper: bool = False,
    envs: list[str] | None = None,
    marked: set[str] | None = None,
    cell: Callable[[list[float], str], str] | None = None,
) -> str:
    """One of the paper's tables as Markdown (rows: methods; columns: env x metric), only the
    columns of ``envs`` when given; methods in ``marked`` (with unfinished runs) get a ``*``.
    ``cell(seeds, metric)`` writes a cell (default: mean ± t interval and the number of seeds)."""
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
                if cell is not None:
                    ours = cell(seeds, metric)
                else:
                    mean, half, n = mean_ci(seeds)
                    ours = f"{_fmt(mean, half, metric)} (n={n})" if n else "–"
                if paper:
                    ref = PAPER.get(label, {}).get((env, metric))
                    ours += f" vs {_fmt(*ref, metric)}" if ref is not None else " vs –"
                cells.append(ours)
        lines.append("| " + " | ".join(cells) + " |")
    if not rows:
        lines.append("| _no runs_ |" + " |" * (len(header) - 1))
    beyond = [label for label in rows if label in BEYOND_PAPER]
    if beyond:
        lines += ["", f"Beyond the paper's methods (no paper number): {', '.join(beyond)}."]
    return "\n".join(lines)


def render_per_seed(runs: list[Run], envs: list[str]) -> str:
    """Each run's final values, one row per method and seed, one table per scenario: the
    paper's metrics of the scenario, then any other metric its final evaluations hold (a
    walker's fall rate), then what the final values come from."""
    metrics_of = {env: metrics for _, columns in TABLES.values() for env, _, metrics in columns}
    sections = []
    for env in envs:
        scenario = sorted(
            (run for run in runs if run.env == env),
            key=lambda run: (method_order(run.label), run.config["seed"]),
        )
        if not scenario:
            continue
        finals = [run.final_evaluation for run in scenario]
        extra = sorted(
            {m for final in finals if final for m in final.get("metrics", {})}
            - set(metrics_of[env])
            - {"length"}
        )
        metrics = metrics_of[env] + extra
        header = ["method", "seed"] + [METRIC_NAMES.get(m, m) for m in metrics] + ["from"]
        lines = [
            f"### Per seed: {_short(env)}",
            "",
            "| " + " | ".join(header) + " |",
            "|" + "---|" * len(header),
        ]
        for run, final in zip(scenario, finals, strict=True):
            cells = [run.label, str(run.config["seed"])]
            for metric in metrics:
                value = run.final(metric)
                cells.append("–" if value is None else f"{value:.2f}")
            cells.append(f"{final['n_episodes']} final episodes" if final else "last training evaluation")
            lines.append("| " + " | ".join(cells) + " |")
        sections.append("\n".join(lines))
    return "\n\n".join(sections)


def _short(env: str) -> str:
    return next((short for _, columns in TABLES.values() for e, short, _ in columns if e == env), env)


def _labels(values: dict[tuple[str, str, str], list[float]]) -> list[str]:
    labels = {label for label, _, _ in values}
    return [m for m in METHODS if m in labels] + sorted(labels - set(METHODS))


def _envs(values: dict[tuple[str, str, str], list[float]]) -> list[str]:
    order = [env for _, columns in TABLES.values() for env, _, _ in columns]
    return [env for env in order if any(e == env for _, e, _ in values)]


def _first_at(steps: np.ndarray, curve: np.ndarray, threshold: float) -> str:
    """The first of ``steps`` where ``curve`` is at or above ``threshold``, or "not reached"."""
    hit = np.flatnonzero(curve >= threshold)
    return f"{int(steps[hit[0]]):,}" if hit.size else "not reached"


def render_efficiency(runs: list[Run]) -> str:
    """Per scenario and method: env steps for the mean greedy curve to reach 90% of the paper's
    final MQF team reward, and to 90% of the curve's own best (where it levels off), its best
    and last values, whether it is still rising when the budget ends, and the mean training
    time of a run."""
    from sb3_mqf.zoo.plot import curves

    lines = [
        "### Sample efficiency and training time",
        "",
        "Mean greedy evaluation curve over seeds (team reward, on the steps all seeds share). "
        "'90% of paper MQF': the first evaluation at or above 0.9 x the paper's final MQF team reward. "
        "'90% of own best': the first at or above 90% of the way from the curve's first to its best value. "
        "'Rising at the end': each seed's least-squares slope over the last quarter of the budget, "
        "their mean as the change over that quarter, and a one-sided t-test of the slopes > 0; "
        "'yes' at p < 0.05. "
        "Time: mean wall-clock minutes of `learn` per run (evaluations included), on the hosts named.",
        "",
        "| scenario | method | seeds | 90% of paper MQF at | 90% of own best at | best (at) | last "
        "| rising at the end | time per run | hosts |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    by_env: dict[str, list[Run]] = defaultdict(list)
    for run in runs:
        by_env[run.env].append(run)
    order = [env for _, columns in TABLES.values() for env, _, _ in columns]
    for env in sorted(by_env, key=lambda e: (order.index(e) if e in order else len(order), e)):
        paper_mqf = PAPER["MQF"].get((env, "reward"))
        for label, (steps, mean, table, n) in sorted(
            curves(by_env[env], "reward").items(), key=lambda kv: method_order(kv[0])
        ):
            timed = [r for r in by_env[env] if r.label == label and "training_seconds" in r.config]
            to_paper = "–" if paper_mqf is None else _first_at(steps, mean, 0.9 * paper_mqf[0])
            best = int(np.argmax(mean))
            own = _first_at(steps, mean, mean[0] + 0.9 * (mean[best] - mean[0]))
            hosts = (
                ", ".join(sorted({str(r.config.get("machine", {}).get("host", "?")) for r in timed})) or "–"
            )
            time = "–"
            if timed:
                time = f"{np.mean([float(r.config['training_seconds']) for r in timed]) / 60:.1f} min"
                time += f" (n={len(timed)})" if len(timed) != n else ""
            trend = end_trend(steps, table)
            rising = "–"
            if trend is not None:
                rising = f"{'yes' if trend[1] < 0.05 else 'no'} ({trend[0]:+.2f}, p={trend[1]:.2f})"
            lines.append(
                f"| {_short(env)} | {label} | {n} | {to_paper} | {own} | {mean[best]:.2f} ({int(steps[best]):,}) "
                f"| {mean[-1]:.2f} | {rising} | {time} | {hosts} |"
            )
    return "\n".join(lines)


def render_aggregates(
    values: dict[tuple[str, str, str], list[float]], random: dict[str, dict[str, Any]]
) -> str:
    """Across scenarios: probabilities of improvement of MQF and each method's IQM of normalised
    team rewards, with stratified bootstrap intervals (over each scenario's seeds)."""
    envs = _envs(values)
    reward = {
        (label, env): np.asarray(v) for (label, env, metric), v in values.items() if metric == "reward" and v
    }
    lines = ["### Across scenarios", ""]

    def poi(name: str, pairs: list[tuple[str, np.ndarray, np.ndarray]]) -> None:
        if not pairs:
            lines.append(f"| {name} | – | no scenario with runs of both |")
            return
        p, low, high = probability_of_improvement([x for _, x, _ in pairs], [y for _, _, y in pairs])
        interval = "" if math.isnan(low) else f" [{low:.2f}, {high:.2f}]"
        lines.append(f"| {name} | {p:.2f}{interval} | {', '.join(scen for scen, _, _ in pairs)} |")

    lines += [
        "Probability of improvement: the chance that a run of the first method beats one of the second on "
        "the same scenario's final team reward (ties count half), averaged over the scenarios named; "
        "95% stratified bootstrap interval.",
        "",
        "| comparison | P | scenarios |",
        "|---|---|---|",
    ]
    poi(
        "P(MQF > IQF)",
        [
            (_short(e), reward[("MQF", e)], reward[("IQF", e)])
            for e in envs
            if ("MQF", e) in reward and ("IQF", e) in reward
        ],
    )
    best_ddpg = []
    for env in envs:
        family = [(float(reward[(m, env)].mean()), m) for m in DDPG_FAMILY if (m, env) in reward]
        if ("MQF", env) in reward and family:
            _, method = max(family)
            best_ddpg.append((f"{_short(env)} ({method})", reward[("MQF", env)], reward[(method, env)]))
    poi("P(MQF > best DDPG-family method)", best_ddpg)

    lines += [
        "",
        "Normalised team reward, `(score - random) / (paper's best - random)` per scenario (1: the paper's "
        "best method, 0: a uniform random policy, measured here); IQM over all runs of the scenarios named, "
        "95% stratified bootstrap interval.",
        "",
        "| method | IQM of normalised team reward | runs | scenarios |",
        "|---|---|---|---|",
    ]
    for label in _labels(values):
        samples, names = [], []
        for env in envs:
            if (label, env) not in reward or env not in random:
                continue
            low = float(random[env]["metrics"]["reward"])
            best = max(cells[(env, "reward")][0] for cells in PAPER.values() if (env, "reward") in cells)
            samples.append((reward[(label, env)] - low) / (best - low))
            names.append(_short(env))
        if not samples:
            continue
        low, high = bootstrap_ci(samples, pooled_iqm)
        interval = "" if math.isnan(low) else f" [{low:.2f}, {high:.2f}]"
        lines.append(
            f"| {label} | {iqm(np.concatenate(samples)):.2f}{interval} | {sum(map(len, samples))} | {', '.join(names)} |"
        )
    return "\n".join(lines)


def render_statistics(
    runs: list[Run],
    values: dict[tuple[str, str, str], list[float]],
    tables: list[str],
    envs: list[str] | None,
    log_folder: str | Path,
    marked: set[str] | None = None,
) -> list[str]:
    """The sections of ``--statistics``: IQM tables, sample efficiency, aggregates across scenarios."""
    if envs is not None:
        runs = [run for run in runs if run.env in envs]
        values = {key: seeds for key, seeds in values.items() if key[1] in envs}
    with_runs = {env for _, env, _ in values}
    sections = [
        render_table(t, values, False, envs, marked, lambda seeds, _: _fmt_iqm(seeds)).replace(
            "### ", "### Interquartile mean [95% bootstrap CI] over seeds: ", 1
        )
        for t in tables
        if any(column[0] in with_runs for column in TABLES[t][1])
    ]
    sections.append(render_efficiency(runs))
    paper_envs = {env for env, _ in PAPER["MQF"]}
    env_kwargs = {
        run.env: dict(run.config.get("hyperparams", {}).get("env_kwargs") or {})
        for run in runs
        if run.env in paper_envs
    }
    sections.append(render_aggregates(values, cached_random_scores(log_folder, env_kwargs)))
    return sections


def render_report(
    log_folder: str,
    *,
    paper: bool = False,
    table: str = "all",
    envs: list[str] | None = None,
    statistics: bool = False,
    per_seed: bool = False,
    include_unfinished: bool = False,
    protocol: str = "starts",
) -> str:
    """The report's Markdown for the runs under ``log_folder`` (``sb3-mqf report``'s options as keywords)."""
    runs = find_runs(log_folder)
    if not runs:
        raise ZooError(f"no runs under {log_folder}")
    if protocol != "starts":
        runs = with_protocol(runs, protocol)
        if not runs:
            raise ZooError(f"no run under {log_folder} has a final evaluation of protocol {protocol!r}")
    runs = split_unfinished(runs, include_unfinished, "report")
    if not runs:
        raise ZooError(f"no finished runs under {log_folder} (--include-unfinished counts the others)")
    runs = one_run_per_seed(runs, "report")
    check_one_budget(runs)
    marked = {run.label for run in runs if not run.complete}
    values = cell_values(runs)
    tables = ["1", "2"] if table == "all" else [table]
    if envs is not None:
        known = [env for _, columns in TABLES.values() for env, _, _ in columns]
        unknown = [env for env in envs if env not in known]
        if unknown:
            raise ZooError(f"--env {' '.join(unknown)}: not in the paper's tables; valid: {', '.join(known)}")
        tables = [t for t in tables if any(env in envs for env, _, _ in TABLES[t][1])]
        if not tables:
            raise ZooError(f"--env {' '.join(envs)}: no column in table {table}")
    how = "" if protocol == "starts" else f" (protocol {protocol}: final_evaluation_{protocol}.json)"
    intro = (
        f"Final greedy evaluation{how}: mean ± 95% CI (Student's t over seeds; rates clipped to [0, 1] as [low, high]), n = seeds"
        + ("; after 'vs': the paper (mean ± 95% CI over its runs)." if paper else ".")
    )
    if marked:
        intro += " \\* counts unfinished runs (--include-unfinished)."
    sections = [render_table(t, values, paper, envs, marked) for t in tables]
    if statistics:
        sections += render_statistics(runs, values, tables, envs, log_folder, marked)
    if per_seed:
        shown = [env for t in tables for env, _, _ in TABLES[t][1] if envs is None or env in envs]
        sections.append(render_per_seed(runs, shown))
    return intro + "\n\n" + "\n\n".join(sections) + "\n"


def with_protocol(runs: list[Run], protocol: str) -> list[Run]:
    """The runs whose final value is their ``protocol`` evaluation; those without one are left out
    (a training-time evaluation would mix protocols), named in one line on stderr."""
    kept, missing = [], []
    for run in runs:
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
    )
    if args.output:
        Path(args.output).write_text(text)
        print(f"wrote {args.output}")
    else:
        print(text, end="")
    return 0
