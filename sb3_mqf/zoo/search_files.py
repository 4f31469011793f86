"""What ``sb3-mqf optimize`` writes into its search folder: the trials, the best entry, Optuna's plots.

All of them are rewritten from the study whenever a worker ends, so the last worker's files
hold every worker's trials.
"""

from __future__ import annotations

import csv
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np
import yaml

from sb3_mqf.zoo.errors import one_line
from sb3_mqf.zoo.files import atomic_write
from sb3_mqf.zoo.run_folder import env_folder_name
from sb3_mqf.zoo.study import import_optuna

__all__ = [
    "BEST_FILE",
    "PLOTS",
    "TRIALS_FILE",
    "print_table",
    "search_folder",
    "write_best",
    "write_plots",
    "write_trials",
]

BEST_FILE = "best.yml"
TRIALS_FILE = "trials.csv"
PLOTS = ("optimization_history", "param_importances", "intermediate_values")


def search_folder(log_folder: str | Path, algo: str, env_id: str, study_name: str) -> Path:
    """``<log_folder>/optimize/<algo>_<env>_<study>/``: the search's files (and its default storage)."""
    return Path(log_folder) / "optimize" / f"{algo}_{env_folder_name(env_id)}_{env_folder_name(study_name)}"


def _state(trial: Any) -> str:
    return str(trial.state.name).lower()


def write_trials(study: Any, path: Path) -> list[dict[str, Any]]:
    """``trials.csv``: one row per trial (number, state, value, last reported step, duration, parameters)."""
    trials = sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)
    params = sorted({name for t in trials for name in t.params})
    rows = []
    for t in trials:
        duration = t.duration.total_seconds() if t.duration is not None else None
        rows.append(
            {
                "number": t.number,
                "state": _state(t),
                "value": t.value,
                "last_step": t.last_step,
                "duration_s": None if duration is None else round(duration, 1),
                "seed": t.user_attrs.get("seed"),
                **{name: t.params.get(name) for name in params},
                "error": t.user_attrs.get("error", ""),
            }
        )

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="") as handle:
            writer = csv.DictWriter(
                handle, ["number", "state", "value", "last_step", "duration_s", "seed", *params, "error"]
            )
            writer.writeheader()
            writer.writerows(rows)

    atomic_write(path, write)
    return rows


def print_table(rows: list[dict[str, Any]], top: int = 10) -> None:
    """The ``top`` best trials (then the count of the others) as an aligned table."""
    done = sorted((r for r in rows if r["value"] is not None), key=lambda r: -r["value"])
    keys = [k for k in (rows[0] if rows else {}) if k not in ("error", "seed")]
    shown = [{k: _cell(r[k]) for k in keys} for r in done[:top]]
    counts = {state: sum(r["state"] == state for r in rows) for state in ("complete", "pruned", "fail")}
    print(
        f"{len(rows)} trials: {counts['complete']} complete, {counts['pruned']} pruned, {counts['fail']} failed"
    )
    if not shown:
        return
    widths = {k: max(len(k), *(len(r[k]) for r in shown)) for k in keys}
    print("  ".join(k.ljust(widths[k]) for k in keys))
    for r in shown:
        print("  ".join(r[k].ljust(widths[k]) for k in keys))


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def write_best(
    study: Any,
    path: Path,
    *,
    algo: str,
    env_id: str,
    metric: str,
    objective_evaluations: int,
    eval_freq: int,
    eval_episodes: int,
) -> Any | None:
    """``best.yml``: the best complete trial's merged entry under the env id (``None``: no complete trial).

    Its header names the objective and the ``sb3-mqf train`` command that repeats the trial: its
    seed, and the search's evaluations.

    :param algo: the search's algorithm
    :param env_id: the search's env id
    :param metric: ``reward`` or the scenario metric the search maximises
    :param objective_evaluations: how many last evaluations the objective averages
    :param eval_freq: environment steps between a trial's evaluations
    :param eval_episodes: greedy episodes per evaluation
    """
    optuna = import_optuna()
    complete = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    if not complete:
        return None
    best = max(complete, key=lambda t: t.value)
    entry = best.user_attrs["hyperparams"]
    what = "team reward" if metric == "reward" else metric
    header = (
        f"# sb3-mqf optimize: trial {best.number} of study {study.study_name!r}, the best of "
        f"{len(complete)} complete trials;\n"
        f"# objective (mean {what} of the last {objective_evaluations} greedy evaluations) "
        f"{best.value:.6g} after {entry['n_timesteps']} env steps, seed {best.user_attrs.get('seed')}.\n"
        f"# Train it as the trial trained (its seed, budget, schedules and evaluations):\n"
        f"#   sb3-mqf train --algo {algo} --env {env_id} --conf-file {path} "
        f"--seed {best.user_attrs.get('seed')} --eval-freq {eval_freq} --eval-episodes {eval_episodes}\n"
        "# A longer run (-n N) keeps the schedules' lengths in env steps: epsilon decays over the\n"
        "# trial's env steps, lin_ schedules over full_n_timesteps, as a cut of that run.\n"
    )
    text = header + yaml.safe_dump({env_id: entry}, sort_keys=False, default_flow_style=None)
    atomic_write(path, lambda tmp: tmp.write_text(text))
    return best


def write_plots(study: Any, folder: Path) -> list[Path]:
    """Optuna's optimisation history, parameter importances and intermediate values as PNG files.

    A plot that the study cannot give yet (importances need two complete trials) is skipped with a note.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    optuna = import_optuna()
    from optuna.visualization import matplotlib as vis

    written = []
    for name in PLOTS:
        path = folder / f"{name}.png"
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ax = getattr(vis, f"plot_{name}")(study)
            fig = (ax.flat[0] if isinstance(ax, np.ndarray) else ax).figure
            fig.tight_layout()
            # cast: mypy infers no type for a lambda with a default argument
            atomic_write(path, cast(Callable[[Path], Any], lambda tmp, fig=fig: fig.savefig(tmp, dpi=120)))
            plt.close(fig)
            written.append(path)
        except (ValueError, RuntimeError, ZeroDivisionError, optuna.exceptions.OptunaError) as exc:
            plt.close("all")
            print(f"no {name} plot yet: {one_line(exc)}", file=sys.stderr)
    return written
