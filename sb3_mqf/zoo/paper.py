"""The paper's Tables 1 and 2: mean +- 95% CI over runs, for ``sb3-mqf report --paper``.

The numbers are copied from Table 1 (multi-agent particle environments) and
Table 2 (multi-walker legs) of the paper, Findik & Ahmadzadeh, "Mixed
Q-Functionals". Each is the final evaluation averaged over 10 000 greedy
test episodes; the interval is over runs (3 to 10 per scenario, see the
paper's appendix). Metric names are the keys our scenarios report:
``reward`` (team reward), ``success``, ``captures``, ``captures_3``,
``balanced``.
"""

from __future__ import annotations

__all__ = [
    "DDPG_FAMILY",
    "METHODS",
    "METRIC_NAMES",
    "PAPER",
    "SCENARIOS",
    "TABLES",
    "method_order",
    "paper_best",
    "scenario_order",
    "short_name",
]

#: Methods in the paper's row order.
METHODS = ("CQF", "CDDPG", "IQF", "IDDPG", "MQF", "MADDPG-Ind", "MADDPG-Team")

#: The paper's actor-critic baselines, against which its claim (a) compares MQF.
DDPG_FAMILY = ("CDDPG", "IDDPG", "MADDPG-Ind", "MADDPG-Team")


def method_order(label: str) -> tuple[int, str]:
    """Sort key of a method label: the paper's row order, then the others by name."""
    return (METHODS.index(label) if label in METHODS else len(METHODS), label)


#: Column headers of the metrics.
METRIC_NAMES = {
    "reward": "Team Reward",
    "success": "Success Rate",
    "captures": "Total #captures",
    "captures_3": "3-Agent #captures",
    "balanced": "Balance Rate",
    "fell": "Fall Rate",  # not in the paper's tables
}

#: table -> (title, [(env_id, short name, [metrics])]).
TABLES: dict[str, tuple[str, list[tuple[str, str, list[str]]]]] = {
    "1": (
        "Table 1: multi-agent particle environments",
        [
            ("LandmarkCapture-2A2L-v0", "2A2L", ["reward", "success"]),
            ("LandmarkCapture-5A5L-v0", "5A5L", ["reward", "success"]),
            ("PredatorPrey-SPP-v0", "S-PP", ["reward", "captures", "captures_3"]),
            ("PredatorPrey-ICPP-v0", "IC-PP", ["reward", "captures", "captures_3"]),
        ],
    ),
    "2": (
        "Table 2: multi-walker legs",
        [
            ("MultiWalkerLegs-2A1W-v0", "2A1W", ["reward", "balanced"]),
            ("MultiWalkerLegs-4A2W-v0", "4A2W", ["reward", "balanced"]),
        ],
    ),
}

_E = ("LandmarkCapture-2A2L-v0", "LandmarkCapture-5A5L-v0", "PredatorPrey-SPP-v0", "PredatorPrey-ICPP-v0")
_W = ("MultiWalkerLegs-2A1W-v0", "MultiWalkerLegs-4A2W-v0")


def _row(*cells: tuple[float, float]) -> dict[tuple[str, str], tuple[float, float]]:
    keys = [
        (_E[0], "reward"), (_E[0], "success"),
        (_E[1], "reward"), (_E[1], "success"),
        (_E[2], "reward"), (_E[2], "captures"), (_E[2], "captures_3"),
        (_E[3], "reward"), (_E[3], "captures"), (_E[3], "captures_3"),
        (_W[0], "reward"), (_W[0], "balanced"),
        (_W[1], "reward"), (_W[1], "balanced"),
    ]  # fmt: skip
    return dict(zip(keys, cells, strict=True))


#: method -> (env_id, metric) -> (mean, 95% CI half-width).
PAPER: dict[str, dict[tuple[str, str], tuple[float, float]]] = {
    "CQF": _row(
        (32.64, 4.26), (0.09, 0.01), (6.22, 0.54), (0.00, 0.00),
        (27.44, 0.66), (1.82, 0.03), (0.00, 0.00), (65.27, 1.60), (4.80, 0.11), (0.37, 0.03),
        (50.76, 13.09), (0.72, 0.07), (-59.51, 8.15), (0.46, 0.03),
    ),
    "CDDPG": _row(
        (25.86, 4.98), (0.00, 0.00), (5.89, 0.32), (0.00, 0.00),
        (20.13, 1.08), (1.51, 0.05), (0.00, 0.00), (72.77, 5.35), (4.30, 0.11), (1.04, 0.21),
        (-0.26, 20.10), (0.60, 0.16), (43.23, 14.22), (1.00, 0.00),
    ),
    "IQF": _row(
        (74.98, 2.13), (0.69, 0.07), (207.67, 0.49), (0.94, 0.02),
        (47.85, 0.47), (2.73, 0.02), (0.10, 0.00), (97.61, 1.13), (4.91, 0.06), (2.03, 0.12),
        (78.18, 2.43), (0.85, 0.02), (30.66, 22.62), (0.73, 0.09),
    ),
    "IDDPG": _row(
        (77.38, 0.29), (0.83, 0.01), (169.55, 5.93), (0.13, 0.11),
        (36.69, 0.48), (2.22, 0.03), (0.07, 0.00), (86.43, 0.30), (4.19, 0.02), (1.91, 0.01),
        (-7.27, 12.41), (0.39, 0.08), (30.26, 6.83), (0.79, 0.03),
    ),
    "MQF": _row(
        (80.46, 0.57), (0.88, 0.03), (210.69, 0.32), (0.98, 0.01),
        (33.97, 0.58), (2.02, 0.03), (0.07, 0.00), (104.02, 0.96), (4.65, 0.05), (2.71, 0.04),
        (94.61, 1.89), (0.95, 0.02), (91.31, 5.80), (0.96, 0.02),
    ),
    "MADDPG-Ind": _row(
        (75.05, 3.08), (0.82, 0.08), (176.28, 5.09), (0.29, 0.16),
        (34.11, 0.11), (2.05, 0.00), (0.06, 0.00), (81.92, 0.86), (3.78, 0.05), (2.11, 0.03),
        (-54.57, 18.05), (0.195, 0.09), (-69.84, 13.37), (0.13, 0.09),
    ),
    "MADDPG-Team": _row(
        (73.90, 3.17), (0.82, 0.08), (166.25, 6.64), (0.02, 0.01),
        (38.13, 0.28), (2.25, 0.01), (0.07, 0.00), (78.87, 0.79), (3.75, 0.70), (1.93, 0.01),
        (-20.78, 18.71), (0.339, 0.12), (10.03, 13.35), (0.80, 0.08),
    ),
}  # fmt: skip


#: The paper's scenarios, in its tables' column order.
SCENARIOS = tuple(env for _, columns in TABLES.values() for env, _, _ in columns)


def scenario_order(env_id: str) -> tuple[int, str]:
    """Sort key of an env id: the paper's column order, then any other env by id."""
    return (SCENARIOS.index(env_id) if env_id in SCENARIOS else len(SCENARIOS), env_id)


def short_name(env_id: str) -> str:
    """The paper's column name of a scenario (``2A2L``); any other env keeps its id."""
    return next((short for _, columns in TABLES.values() for e, short, _ in columns if e == env_id), env_id)


def paper_best(
    env_id: str, methods: tuple[str, ...] = METHODS, metric: str = "reward"
) -> tuple[str, float] | None:
    """The method of ``methods`` with the paper's highest mean ``metric`` on ``env_id``, and that mean.

    Read from the paper's tables alone, so a comparison against "the best method" is fixed
    before any run of ours is looked at. ``None`` where the paper has no such number.
    """
    cells = [(PAPER[m][(env_id, metric)][0], m) for m in methods if (env_id, metric) in PAPER.get(m, {})]
    if not cells:
        return None
    mean, method = max(cells)
    return method, mean
