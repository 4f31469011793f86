"""``report --against``: every method of a scenario against reference methods, the table of an
ablation (a preset, and variants that each change one of its settings).

Per scenario and method: the final team reward and the scenario's rate (success, balance) with their
95% Student's t intervals over seeds; the difference of mean team reward from each reference with
Welch's 95% interval and p (at 3 seeds a percentile bootstrap interval is about the [min, max] of
the seeds and covers far less than 95%, so the difference gets the t interval); ``P(method > IQF)``
over all pairs of runs; and the env steps the mean greedy curve took to reach 90% of the paper's
final MQF team reward.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import cast

import numpy as np

from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.formats import first_step_at, fmt_mean, fmt_p
from sb3_mqf.zoo.paper import METRIC_NAMES, PAPER, method_order, scenario_order, short_name
from sb3_mqf.zoo.runs import Run
from sb3_mqf.zoo.stats import mean_ci, p_better
from sb3_mqf.zoo.tables import metrics_of

__all__ = ["render_against", "welch_difference"]

#: The method every row is also set against by ``P(method > IQF)``: the paper's claim is MQF over it.
INDEPENDENT = "IQF"


def welch_difference(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float]:
    """``(mean(x) - mean(y), low, high, p)``: Welch's 95% interval of the difference and its two-sided
    p (NaN where either has under 2 runs or neither has spread)."""
    from scipy import stats

    difference = float(x.mean() - y.mean())
    if min(x.size, y.size) < 2 or (np.ptp(x) == 0 and np.ptp(y) == 0):
        return difference, math.nan, math.nan, math.nan
    result = stats.ttest_ind(x, y, equal_var=False)
    interval = result.confidence_interval(0.95)
    return difference, float(interval.low), float(interval.high), float(result.pvalue)


def _fmt_difference(x: np.ndarray, y: np.ndarray) -> str:
    difference, low, high, p = welch_difference(x, y)
    if math.isnan(p):
        return f"{difference:+.2f}"
    return f"{difference:+.2f} [{low:+.2f}, {high:+.2f}], p={fmt_p(p)}"


def render_against(
    runs: list[Run], values: dict[tuple[str, str, str], list[float]], references: list[str]
) -> str:
    """The table of every method against ``references`` (method labels), one row per scenario and method.

    :param values: ``(label, env, metric) -> final values of its seeds`` (see
        :func:`~sb3_mqf.zoo.tables.cell_values`)
    :raises ZooError: when a reference has no runs at all
    """
    from sb3_mqf.zoo.plot import curves

    labels = {label for label, _, _ in values}
    unknown = [ref for ref in references if ref not in labels]
    if unknown:
        raise ZooError(
            f"--against {' '.join(unknown)}: no runs of that method; methods with runs: "
            f"{', '.join(sorted(labels, key=method_order))}"
        )
    reward = {(label, env): np.asarray(v) for (label, env, metric), v in values.items() if metric == "reward"}
    metrics = metrics_of(runs)
    by_env: dict[str, list[Run]] = defaultdict(list)
    for run in runs:
        by_env[run.env].append(run)
    rates = {m for env in by_env for m in metrics[env][1:2]}
    rate_name = " / ".join(METRIC_NAMES.get(m, m) for m in sorted(rates)) or "rate"
    lines = [
        f"### Against {' and '.join(references)}",
        "",
        "Final greedy evaluation: mean ± 95% Student's t interval over seeds. Difference: this method's "
        "mean team reward minus the reference's, with Welch's 95% interval and two-sided p (scipy.stats); "
        f"P(> {INDEPENDENT}): the share of pairs of a run of each in which this method's run scores higher "
        "(ties half). '90% of paper MQF at': the first evaluation at which the mean greedy curve is at or "
        "above 0.9 x the paper's final MQF team reward.",
        "",
        "| scenario | method | seeds | team reward | "
        + rate_name
        + " | "
        + " | ".join(f"− {ref}" for ref in references)
        + f" | P(> {INDEPENDENT}) | 90% of paper MQF at |",
        "|---|---|---|---|---|" + "---|" * len(references) + "---|---|",
    ]
    notes = []
    for env in sorted(by_env, key=scenario_order):
        of_env = sorted({label for label, e in reward if e == env}, key=method_order)
        missing = [ref for ref in references if (ref, env) not in reward]
        if missing:
            notes.append(f"{short_name(env)}: no runs of {', '.join(missing)}.")
        paper_mqf = PAPER["MQF"].get((env, "reward"))
        curve = curves(by_env[env], "reward")
        rate = metrics[env][1] if len(metrics[env]) > 1 else None
        for label in of_env:
            x = reward[(label, env)]
            mean, half, n = mean_ci(x)
            cells = [short_name(env), label, str(n), fmt_mean(mean, half)]
            rate_values = values.get((label, env, rate), []) if rate else []
            if rate_values:
                cells.append(fmt_mean(*mean_ci(rate_values)[:2], cast(str, rate)))  # values of rate: not None
            else:
                cells.append("–")
            for ref in references:
                same = ref == label or (ref, env) not in reward
                cells.append("–" if same else _fmt_difference(x, reward[(ref, env)]))
            if label != INDEPENDENT and (INDEPENDENT, env) in reward:
                y = reward[(INDEPENDENT, env)]
                share, count = float(p_better(x, y)), x.size * y.size
                if share in (0.0, 1.0):  # every pair one way: say which, as the statistics table does
                    cells.append(f"{share:.2f} (all {count} pairs go to {label if share else INDEPENDENT})")
                else:
                    cells.append(f"{share:.2f} ({count} pairs)")
            else:
                cells.append("–")
            if paper_mqf is None or label not in curve:
                cells.append("–")
            else:
                steps, mean_curve, _, _ = curve[label]
                cells.append(first_step_at(steps, mean_curve, 0.9 * paper_mqf[0]))
            lines.append("| " + " | ".join(cells) + " |")
    if notes:
        lines += ["", " ".join(notes)]
    return "\n".join(lines)
