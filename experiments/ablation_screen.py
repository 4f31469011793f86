"""A screening design for the ablation between the authors' MQF (A, ``mqf_authors``) and the paper's
text (P, ``mqf``), and the main effect of each setting fitted over every run of the study.

Why a design: A and P differ in 11 settings (the ``a_*`` arms of ``experiments/studies/ablation.yml``,
each A with one setting set back to P's). One arm at a time, 3 seeds each, is 36 cells of 75-100
minutes on 5A5L; the 12 rows of a Plackett-Burman design (``pydoe.pbdesign``) set every setting at
A's level in 6 rows and at P's in 6, so each main effect is the difference of two means of 6 runs:
one seed of the 12 rows estimates every effect with half the variance that 3 seeds of an arm against
3 seeds of A give. The price is the assumption that interactions are small: each main effect of a
12-run design is partly aliased (+-1/3) with the two-factor interactions of the others, so a factor
the screen flags is confirmed by its ``a_*`` arm, and a fold-over (``pydoe.fold``, 12 more rows)
separates main effects from two-factor interactions if the screen and the arms disagree.

The fit (``effects``) reads each run's levels from the settings it trained with (its ``config.yml``),
not from its folder name, so the screen's rows, the ``a_*`` arms, ``p_huber``, A's and P's cells
all enter one least-squares model (statsmodels' OLS) of the final greedy value on the 11 levels
(+1 = A's setting, -1 = P's); its residual variance (seeds, and whatever the main effects miss)
gives the t intervals.

    python experiments/ablation_screen.py design                 # the screen's arm lines (s01-s11)
    python experiments/ablation_screen.py effects -f results/ablation results/authors_settings \\
        results/reproduction --env LandmarkCapture-5A5L-v0 [--metric success] [-o table.md]
"""

from __future__ import annotations

import argparse
import ast
import functools
import inspect
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import statsmodels.api as sm
from pydoe import pbdesign

from sb3_mqf.zoo.algos import get_algo
from sb3_mqf.zoo.build import prepare
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.files import write_output
from sb3_mqf.zoo.hyperparams import parse_overrides
from sb3_mqf.zoo.runs import Run, find_runs
from sb3_mqf.zoo.safe_eval import safe_eval

sys.path.insert(0, str(Path(__file__).resolve().parent))
from campaign import load_study  # noqa: E402  (experiments/ is not a package)

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "experiments" / "studies" / "ablation.yml"
#: The ends of the study and the env whose entries define their settings (the same on every landmark
#: scenario but for budgets).
A_ALGO, P_ALGO, ENV = "mqf_authors", "mqf", "LandmarkCapture-5A5L-v0"
STUDY_ALGOS = (A_ALGO, P_ALGO)


@dataclass(frozen=True)
class Factor:
    """One setting in which A and P differ: the ``a_*`` arm that sets it back to P's.

    :param arm: the arm's name (``a_mse``)
    :param overrides: the arm's ``--hyperparams`` tokens, P's level of the setting on A
    :param key: the key that tells a run's level (``loss``; a ``policy_kwargs`` entry's name for the
        network settings, ``n_action_samples``)
    :param in_policy: whether ``key`` is a ``policy_kwargs`` entry
    """

    arm: str
    overrides: tuple[str, ...]
    key: str
    in_policy: bool


def _arm_lines(path: Path = STUDY) -> dict[str, tuple[str, str, tuple[str, ...]]]:
    """arm -> (algo, label, hyperparams tokens), from the study file's ``arms``."""
    return {
        name: (arm.algo, arm.label or name, arm.hyperparams) for name, arm in load_study(path).arms.items()
    }


def _policy_keywords(text: str) -> dict[str, str]:
    """``"dict(net_arch=[256, 256], scale_by_norm=True)"`` -> ``{"net_arch": "[256,256]", ...}``, the
    source of each entry without spaces (the study's values take none)."""
    call = ast.parse(text, mode="eval").body
    if not isinstance(call, ast.Call) or call.args:
        raise ZooError(f"policy_kwargs {text!r}: expected dict(key=value, ...)")
    return {str(kw.arg): ast.unparse(kw.value).replace(" ", "") for kw in call.keywords}


def _policy_text(keywords: dict[str, str]) -> str:
    return "dict(" + ",".join(f"{key}={value}" for key, value in keywords.items()) + ")"


def a_policy_kwargs() -> str:
    return str(prepare(A_ALGO, ENV)[0]["policy_kwargs"])


def factors(path: Path = STUDY) -> list[Factor]:
    """The ``a_*`` arms of the study file, in its order, each with the key that tells its level."""
    base = _policy_keywords(a_policy_kwargs())
    out = []
    for arm, (algo, _, tokens) in _arm_lines(path).items():
        if not arm.startswith("a_"):
            continue
        if algo != A_ALGO or not tokens:
            raise ZooError(f"{path}: arm {arm} must be {A_ALGO} with --hyperparams, got {algo} {tokens}")
        overrides = parse_overrides(list(tokens))
        if set(overrides) == {"policy_kwargs"}:
            changed = [k for k, v in _policy_keywords(overrides["policy_kwargs"]).items() if base.get(k) != v]
            if len(changed) != 1:
                raise ZooError(
                    f"{path}: arm {arm} changes {changed or 'no'} policy_kwargs entries; one, please"
                )
            out.append(Factor(arm, tokens, changed[0], True))
        else:
            out.append(Factor(arm, tokens, next(iter(overrides)), False))
    return out


def row_overrides(levels: Sequence[int], factor_list: Sequence[Factor]) -> list[str]:
    """The ``--hyperparams`` tokens that make A a design row: P's level of every factor at -1."""
    tokens: list[str] = []
    policy = _policy_keywords(a_policy_kwargs())
    changed = False
    for level, factor in zip(levels, factor_list, strict=True):
        if level > 0:
            continue
        if factor.in_policy:
            (token,) = factor.overrides
            policy[factor.key] = _policy_keywords(token.split(":", 1)[1])[factor.key]
            changed = True
        else:
            tokens += factor.overrides
    if changed:
        tokens.append("policy_kwargs:" + _policy_text(policy))
    return tokens


def design_rows(n_factors: int) -> np.ndarray:
    """The 12-run Plackett-Burman design, +1 = A's level; its last row is A itself."""
    rows = pbdesign(n_factors).astype(int)
    if rows.shape != (12, n_factors) or not (rows[-1] == 1).all():
        raise ZooError(f"expected pbdesign({n_factors}) to be 12 rows ending in all +1, got {rows.shape}")
    return rows


def design_lines(path: Path = STUDY) -> list[str]:
    """The study file's ``arms`` entries of the screen: ``s01`` .. ``s11`` (row 12, all A, is arm A)."""
    factor_list = factors(path)
    lines = []
    for number, levels in enumerate(design_rows(len(factor_list))[:-1], start=1):
        at_p = "".join("P" if level < 0 else "A" for level in levels)
        lines += [
            f"  s{number:02d}:",
            f"    algo: {A_ALGO}",
            f"    label: Screen {number:02d} ({at_p})",
            "    hyperparams:",
        ]
        lines += [
            f"      - {json.dumps(token) if ',' in token else token}"
            for token in row_overrides(levels, factor_list)
        ]
    return lines


def _default(cls: type, name: str) -> Any:
    """The default of argument ``name`` of ``cls(...)``, from the first ``__init__`` of its MRO that has it."""
    for klass in cls.__mro__:
        parameter = inspect.signature(klass.__init__).parameters.get(name)  # type: ignore[misc]
        if parameter is not None and parameter.default is not inspect.Parameter.empty:
            return parameter.default
    raise ZooError(f"{cls.__name__} has no default for {name!r}")


def setting(hyperparams: dict[str, Any], factor: Factor) -> Any:
    """The value of ``factor``'s key in a run's hyperparameters, or the class default it ran with."""
    cls = get_algo(P_ALGO).load_class()
    if not factor.in_policy:
        return hyperparams.get(factor.key, _default(cls, factor.key))
    policy_kwargs = hyperparams.get("policy_kwargs") or {}
    if isinstance(policy_kwargs, str):
        policy_kwargs = safe_eval(policy_kwargs)
    if factor.key in policy_kwargs:
        return policy_kwargs[factor.key]
    return _default(cls.policy_aliases[str(hyperparams.get("policy", "MlpQFunctional"))], factor.key)


@functools.cache
def _ends() -> tuple[dict[str, Any], dict[str, Any]]:
    """A's and P's hyperparameters, read once (every run's levels are told against them)."""
    return prepare(A_ALGO, ENV)[0], prepare(P_ALGO, ENV)[0]


def levels_of(hyperparams: dict[str, Any], factor_list: Sequence[Factor]) -> list[int] | None:
    """+1 / -1 per factor (A's / P's setting), or ``None`` when a setting is neither."""
    a_hp, p_hp = _ends()
    levels = []
    for factor in factor_list:
        value, a_value, p_value = (setting(hp, factor) for hp in (hyperparams, a_hp, p_hp))
        if value == a_value:
            levels.append(1)
        elif value == p_value:
            levels.append(-1)
        else:
            return None
    return levels


def fit(levels: np.ndarray, values: np.ndarray, names: Sequence[str]) -> list[dict[str, Any]]:
    """Main effects (A's setting minus P's, twice the OLS coefficient of the +-1 level) with 95% t
    intervals and p; ``None`` intervals where the runs leave no residual degree of freedom, and no row
    for a factor the runs do not vary or cannot tell from the others."""
    x = sm.add_constant(levels.astype(float), has_constant="add")
    estimable = [j for j in range(levels.shape[1]) if np.ptp(levels[:, j]) > 0]
    keep = [0] + [j + 1 for j in estimable]
    if np.linalg.matrix_rank(x[:, keep]) < len(keep):
        raise ZooError(
            f"the {len(values)} runs cannot tell every varied factor from the others "
            "(run the screen's rows or the a_* arms of the missing factors)"
        )
    result = sm.OLS(values, x[:, keep]).fit()
    df = int(result.df_resid)
    rows = []
    for column, j in enumerate(estimable, start=1):
        row: dict[str, Any] = {
            "factor": names[j],
            "at_a": int((levels[:, j] > 0).sum()),
            "at_p": int((levels[:, j] < 0).sum()),
            "effect": 2 * float(result.params[column]),
            "low": None,
            "high": None,
            "p": None,
        }
        if df > 0:
            low, high = result.conf_int(0.05)[column]
            row.update(low=2 * float(low), high=2 * float(high), p=float(result.pvalues[column]))
        rows.append(row)
    return rows


def study_runs(folders: Sequence[str], env_id: str, metric: str) -> tuple[list[Run], list[Run]]:
    """The complete MQF runs of the study on ``env_id`` with a final ``metric``, and the other runs."""
    inside, outside = [], []
    for run in find_runs(list(folders), env_id):
        hyperparams = run.config.get("hyperparams", {})
        ours = run.config.get("algo") in STUDY_ALGOS and str(hyperparams.get("mixer", "vdn")) == "vdn"
        (inside if ours and run.complete and run.final(metric) is not None else outside).append(run)
    return inside, outside


def effects_table(folders: Sequence[str], env_id: str, metric: str) -> str:
    factor_list = factors()
    runs, others = study_runs(folders, env_id, metric)
    decoded = [(run, levels_of(run.config["hyperparams"], factor_list)) for run in runs]
    unplaced = [run for run, levels in decoded if levels is None]
    placed = [(run, levels) for run, levels in decoded if levels is not None]
    if len(placed) < 2:
        raise ZooError(
            f"{len(placed)} runs of {env_id} with a final {metric!r} in {', '.join(folders)} are in the design; "
            "run some cells (or check --metric)"
        )
    levels = np.array([lv for _, lv in placed])
    values = np.array([run.final(metric) for run, _ in placed], dtype=float)
    rows = fit(levels, values, [f.arm for f in factor_list])
    points = {tuple(lv) for lv in levels.tolist()}
    lines = [
        f"Main effects on {env_id}'s final {metric} (greedy evaluation of each run's final model): "
        f"{len(placed)} runs at {len(points)} settings of the {len(factor_list)} factors "
        "(experiments/ablation_screen.py). Effect = A's setting minus P's, twice the OLS "
        "coefficient of the +-1 level; 95% t interval and p from the residual variance "
        f"({len(placed) - 1 - len(rows)} degrees of freedom).",
        "",
        "| factor (its a_* arm) | runs at A's setting | at P's | effect | 95% interval | p |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        interval = "n/a" if row["low"] is None else f"[{row['low']:.2f}, {row['high']:.2f}]"
        p = "n/a" if row["p"] is None else f"{row['p']:.3f}"
        lines.append(
            f"| {row['factor']} | {row['at_a']} | {row['at_p']} | {row['effect']:+.2f} | {interval} | {p} |"
        )
    not_varied = [f.arm for j, f in enumerate(factor_list) if np.ptp(levels[:, j]) == 0]
    if not_varied:
        lines += ["", f"Not varied by these runs (no estimate): {', '.join(not_varied)}."]
    if unplaced:
        lines += [
            "",
            f"MQF runs at settings outside the design, left out: {', '.join(str(r.path) for r in unplaced)}.",
        ]
    lines += ["", f"Other runs in the folders, not in the model: {len(others)}."]
    return "\n".join(lines) + "\n"


def add_table_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of a table over the study's runs (``effects`` here, ``ablation_2x2.py``)."""
    parser.add_argument("-f", "--folders", nargs="+", required=True)
    parser.add_argument("--env", default=ENV)
    parser.add_argument("--metric", default="reward")
    parser.add_argument("-o", "--output", default=None, help="write the table here too")


def print_table(prog: str, make: Callable[[Sequence[str], str, str], str], args: argparse.Namespace) -> int:
    """Print (and with ``-o`` write) the table ``make`` builds; one line and 2 on a refusal."""
    try:
        table = make(args.folders, args.env, args.metric)
    except ZooError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    print(table, end="")
    if args.output:
        try:
            write_output(args.output, lambda tmp: tmp.write_text(table))
        except ZooError as exc:
            print(f"{prog}: {exc}", file=sys.stderr)
            return 2
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("design", help="print the screen's arms for experiments/studies/ablation.yml")
    effects = sub.add_parser("effects", help="fit the factors' main effects over the runs in the folders")
    add_table_arguments(effects)
    args = parser.parse_args(argv)
    if args.command == "design":
        try:
            print("\n".join(design_lines()))
        except ZooError as exc:
            print(f"ablation_screen: {exc}", file=sys.stderr)
            return 2
        return 0
    return print_table("ablation_screen", effects_table, args)


if __name__ == "__main__":
    sys.exit(main())
