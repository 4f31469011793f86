"""The ablation's two 2 x 2 designs at the authors' other settings, each crossed with the loss
{Huber, MSE}:

- ``update`` (default): {summed update over independently drawn rows (``mqf_authors``), independent
  learning (``iqf_authors``)}. It asks whether the authors' MQF gains over their IQF come from the
  loss or from the summing. Cells A (``mqf_authors``), ``a_mse``, ``iqf_authors_huber``, IQF-authors.
- ``scale``: on independent learners (``iqf_authors``), {stored actions scaled by the acceleration
  (the authors' code, an emulated defect), unscaled (``stored_action_scale: 1.0``)}. It asks whether
  the Huber loss helps without the defect. Cells ``iqf_authors_huber``, IQF-authors,
  ``iqf_authors_huber_unscaled``, ``iqf_authors_unscaled``.

A run joins its cell when it trained with its preset's settings but for the two factors (read from
its ``config.yml``, not its folder name). Each contrast is a difference of cell means with Welch's
variance and the Welch-Satterthwaite degrees of freedom, not a pooled one: the cells' spreads differ
(A's seeds span 45 points of team reward, IQF-authors' 6). A contrast over a cell of one run has no
interval.

    python experiments/ablation_2x2.py -f results/ablation results/authors_settings \\
        [--design scale] [--env LandmarkCapture-5A5L-v0] [--metric success] [-o table.md]
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from ablation_screen import add_table_arguments, print_table
from scipy import stats

from sb3_mqf.zoo.build import prepare
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.formats import fmt_mean, fmt_p
from sb3_mqf.zoo.runs import Run, find_runs, one_run_per_seed
from sb3_mqf.zoo.stats import mean_ci

ENV = "LandmarkCapture-5A5L-v0"
#: Settings that may differ from the preset in every design: the loss and the budget.
FREE_KEYS = {"loss", "n_timesteps", "full_n_timesteps", "exploration_fraction"}


@dataclass(frozen=True)
class Design:
    """One 2 x 2: the first factor's levels (what each level's runs are), the cells in
    ``(level, loss)`` order, and each contrast's weights over them in that order."""

    factor: str
    levels: dict[str, str]
    cells: dict[tuple[str, str], str]
    contrasts: dict[str, tuple[float, ...]]
    #: The presets whose runs fill the cells.
    algos: frozenset[str]
    #: A setting beside the loss that the first factor varies (``None``: the factor is the algorithm),
    #: and its value at each level (``None``: the preset's own value).
    key: str | None = None
    key_values: dict[str, Any] | None = None


DESIGNS = {
    "update": Design(
        factor="update",
        levels={"mqf_authors": "summed, rows per agent", "iqf_authors": "independent"},
        cells={
            ("mqf_authors", "huber"): "A (mqf_authors)",
            ("mqf_authors", "mse"): "a_mse",
            ("iqf_authors", "huber"): "iqf_authors_huber",
            ("iqf_authors", "mse"): "IQF-authors",
        },
        contrasts={
            "the gap, A - IQF-authors": (1, 0, 0, -1),
            "summing, at Huber (A - iqf_authors_huber)": (1, 0, -1, 0),
            "summing, at MSE (a_mse - IQF-authors)": (0, 1, 0, -1),
            "Huber, when summing (A - a_mse)": (1, -1, 0, 0),
            "Huber, when independent (iqf_authors_huber - IQF-authors)": (0, 0, 1, -1),
            "summing, mean over the losses": (0.5, 0.5, -0.5, -0.5),
            "Huber, mean over the updates": (0.5, -0.5, 0.5, -0.5),
            "interaction (Huber when summing - Huber when independent)": (1, -1, -1, 1),
        },
        algos=frozenset({"mqf_authors", "iqf_authors"}),
    ),
    "scale": Design(
        factor="stored actions",
        levels={"scaled": "scaled (authors' code)", "unscaled": "unscaled"},
        cells={
            ("scaled", "huber"): "iqf_authors_huber",
            ("scaled", "mse"): "IQF-authors",
            ("unscaled", "huber"): "iqf_authors_huber_unscaled",
            ("unscaled", "mse"): "iqf_authors_unscaled",
        },
        contrasts={
            "the scaling, at Huber (iqf_authors_huber - iqf_authors_huber_unscaled)": (1, 0, -1, 0),
            "the scaling, at MSE (IQF-authors - iqf_authors_unscaled)": (0, 1, 0, -1),
            "Huber, when scaled (iqf_authors_huber - IQF-authors)": (1, -1, 0, 0),
            "Huber, when unscaled (iqf_authors_huber_unscaled - iqf_authors_unscaled)": (0, 0, 1, -1),
            "the scaling, mean over the losses": (0.5, 0.5, -0.5, -0.5),
            "Huber, mean over the scales": (0.5, -0.5, 0.5, -0.5),
            "interaction (Huber when scaled - Huber when unscaled)": (1, -1, -1, 1),
        },
        algos=frozenset({"iqf_authors"}),
        key="stored_action_scale",
        key_values={"scaled": None, "unscaled": 1.0},
    ),
}
#: The default design's cells and contrasts.
CELLS, CONTRASTS = DESIGNS["update"].cells, DESIGNS["update"].contrasts


@functools.cache
def _preset(algo: str, env_id: str) -> dict[str, Any]:
    """A preset's hyperparameters, read once (every run of the folders is told against them)."""
    return prepare(algo, env_id)[0]


def cell_of(
    algo: str, hyperparams: dict[str, Any], env_id: str = ENV, design: str = "update"
) -> tuple[str, str] | None:
    """``(level, loss)`` when the run is its preset but for the design's two factors, else ``None``."""
    spec = DESIGNS[design]
    if algo not in spec.algos:
        return None
    preset = _preset(algo, env_id)
    free = FREE_KEYS | ({spec.key} if spec.key else set())
    if any(
        hyperparams.get(key) != preset.get(key) for key in set(preset) | set(hyperparams) if key not in free
    ):
        return None
    level = algo
    if spec.key is not None and spec.key_values is not None:
        own = preset.get(spec.key)
        value = hyperparams.get(spec.key, own)
        named = [name for name, v in spec.key_values.items() if value == (own if v is None else v)]
        if not named:
            return None
        level = named[0]
    loss = str(hyperparams.get("loss", preset.get("loss", "mse")))
    return (level, loss) if (level, loss) in spec.cells else None


def contrast(weights: Sequence[float], cells: Sequence[np.ndarray]) -> dict[str, Any]:
    """Estimate, Welch standard error, Welch-Satterthwaite df, 95% t interval and two-sided p of
    ``sum w_i mean_i``; ``None`` for all but the estimate when a weighted cell has one run, for all
    when one has none."""
    used = [(w, np.asarray(c, dtype=float)) for w, c in zip(weights, cells, strict=True) if w != 0]
    out: dict[str, Any] = {"estimate": None, "se": None, "df": None, "low": None, "high": None, "p": None}
    if any(len(c) == 0 for _, c in used):
        return out
    estimate = out["estimate"] = float(sum(w * c.mean() for w, c in used))
    if any(len(c) < 2 for _, c in used):
        return out
    parts = [w**2 * c.var(ddof=1) / len(c) for w, c in used]
    variance = sum(parts)
    if variance == 0:
        return out
    df = variance**2 / sum(part**2 / (len(c) - 1) for part, (_, c) in zip(parts, used, strict=True))
    se = float(np.sqrt(variance))
    half = float(stats.t.ppf(0.975, df)) * se
    p = float(2 * stats.t.sf(abs(estimate) / se, df))
    out.update(se=se, df=float(df), low=estimate - half, high=estimate + half, p=p)
    return out


def cell_runs(
    folders: Sequence[str], env_id: str, metric: str, design: str = "update"
) -> tuple[dict[tuple[str, str], list[Run]], int]:
    """The complete runs of each cell with a final ``metric``, a repeated seed counted once within
    its cell (A and ``a_mse`` share a label unless ``train --label`` named them), and how many runs
    of the design's presets were left out for other settings."""
    spec = DESIGNS[design]
    cells: dict[tuple[str, str], list[Run]] = {key: [] for key in spec.cells}
    outside = 0
    for run in find_runs(list(folders), env_id):
        algo = str(run.config.get("algo"))
        if algo not in spec.algos or not run.complete or run.final(metric) is None:
            continue
        key = cell_of(algo, run.config.get("hyperparams", {}), env_id, design)
        if key is None:
            outside += 1
        else:
            cells[key].append(run)
    return {key: one_run_per_seed(runs, "ablation_2x2") for key, runs in cells.items()}, outside


def table(folders: Sequence[str], env_id: str, metric: str, design: str = "update") -> str:
    spec = DESIGNS[design]
    cells, outside = cell_runs(folders, env_id, metric, design)
    if not any(cells.values()):
        raise ZooError(
            f"no complete run of the {design} 2 x 2's cells on {env_id} with a final {metric!r} in "
            f"{', '.join(folders)}"
        )
    values = [np.array([run.final(metric) for run in cells[key]], dtype=float) for key in spec.cells]
    option = "" if design == "update" else f" --design {design}"
    lines = [
        f"The 2 x 2 on {env_id}, final {metric} (greedy evaluation of each run's final model; "
        f"experiments/ablation_2x2.py{option}). Cells: mean ± 95% Student-t interval over seeds (a rate's "
        "clipped to [0, 1] as [low, high]).",
        "",
        f"| cell | {spec.factor} | loss | seeds | mean | per seed |",
        "|---|---|---|---|---|---|",
    ]
    for (level, loss), cell_values in zip(spec.cells, values, strict=True):
        name, what = spec.cells[(level, loss)], spec.levels[level]
        if not len(cell_values):
            lines.append(f"| {name} | {what} | {loss} | 0 | – | – |")
            continue
        mean, half, n = mean_ci(cell_values)
        per_seed = ", ".join(
            f"{v:.2f} (s{run.config.get('seed')})"
            for v, run in zip(cell_values, cells[(level, loss)], strict=True)
        )
        lines.append(f"| {name} | {what} | {loss} | {n} | {fmt_mean(mean, half, metric)} | {per_seed} |")
    lines += [
        "",
        "Contrasts: difference of cell means, Welch's variance, Welch-Satterthwaite df (n/a where a "
        "cell has one run or none). Not significant is consistent in direction, not a verdict.",
        "",
        "| contrast | estimate | 95% interval | df | p |",
        "|---|---|---|---|---|",
    ]
    for name, weights in spec.contrasts.items():
        row = contrast(weights, values)
        estimate = "n/a" if row["estimate"] is None else f"{row['estimate']:+.2f}"
        interval = "n/a" if row["low"] is None else f"[{row['low']:.2f}, {row['high']:.2f}]"
        df = "n/a" if row["df"] is None else f"{row['df']:.1f}"
        p = "n/a" if row["p"] is None else fmt_p(row["p"])
        lines.append(f"| {name} | {estimate} | {interval} | {df} | {p} |")
    if outside:
        presets = "the two presets" if len(spec.algos) > 1 else "the preset"
        lines += ["", f"Runs of {presets} at other settings, left out: {outside}."]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_table_arguments(parser)
    parser.add_argument(
        "--design", choices=list(DESIGNS), default="update", help="which 2 x 2 (module docstring)"
    )
    args = parser.parse_args(argv)
    return print_table("ablation_2x2", functools.partial(table, design=args.design), args)


if __name__ == "__main__":
    sys.exit(main())
