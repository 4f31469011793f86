"""``report`` on any env, and the statistics it states: intervals that say their coverage, the
tests its verdicts name, comparisons fixed by the paper before any run is looked at."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from test_faults import _fails
from test_zoo_envs import SPREAD

from sb3_mqf.zoo.cli import main
from sb3_mqf.zoo.random_policy import RANDOM_SCORES
from sb3_mqf.zoo.report import render_report
from sb3_mqf.zoo.run_folder import RunFolder, env_folder_name
from sb3_mqf.zoo.stats import compare, iqm, mean_ci
from sb3_mqf.zoo.sweep import _report

L2, L5 = "LandmarkCapture-2A2L-v0", "LandmarkCapture-5A5L-v0"
#: An env of the user's, no scenario of the paper.
OTHER = "mypackage.coverage_v1:parallel_env"
ALGO_OF = {"MQF": ("mqf", {}), "IQF": ("iqf", {}), "IDDPG": ("iddpg", {}), "MADDPG-Ind": ("maddpg", {})}


def _run(
    root: Path, label: str, env: str, seed: int, final: dict[str, float] | None = None, **kwargs
) -> Path:
    """A complete run folder of ``label`` on ``env``: its final evaluation holds ``final`` (metric ->
    mean); without ``final``, only ``curve`` (``{metric: [value at each evaluation]}``, 100 env steps
    apart) says what it scored."""
    algo, hyperparams = ALGO_OF[label]
    run = root / algo / f"{env_folder_name(env)}_{seed + 1}"
    run.mkdir(parents=True)
    env_kwargs = kwargs.get("env_kwargs")
    RunFolder(run).write_config(
        {
            "algo": algo,
            "env": env,
            "seed": seed,
            "hyperparams": {**hyperparams, **({"env_kwargs": env_kwargs} if env_kwargs else {})},
            "timesteps": {"env_steps": {"n_timesteps": 1000}},
            "status": "complete",
        },
    )
    curve = kwargs.get("curve") or {"reward": [0.0, (final or {}).get("reward", 0.0)]}
    evaluations = [
        {"length": np.full(2, 25.0), **{m: np.full(2, values[i]) for m, values in curve.items()}}
        for i in range(len(curve["reward"]))
    ]
    RunFolder(run).write_evaluations([100 * (i + 1) for i in range(len(evaluations))], evaluations, 1)
    if final is not None:
        metrics = {
            m: {"mean": v, "ci95": 0.0, "std": 0.0, "n": 10} for m, v in {**final, "length": 25.0}.items()
        }
        RunFolder(run).write_final_evaluation(
            {"n_episodes": 10, "seed": 1000, "model": "x.zip", "metrics": metrics}
        )
    return run


def _folder(root: Path, rewards: dict[tuple[str, str], list[float]], random: float = 0.0) -> Path:
    """Runs of each ``(label, env)`` scoring ``rewards`` (one per seed), and the random policy's score
    of every paper scenario among them, as ``report --statistics`` keeps it."""
    for (label, env), values in rewards.items():
        for seed, value in enumerate(values):
            _run(root, label, env, seed, {"reward": value})
    scores = {env: {"episodes": 10, "seed": 1000, "metrics": {"reward": random}} for _, env in rewards}
    (root / RANDOM_SCORES).write_text(json.dumps(scores))
    return root


def _row(text: str, start: str) -> str:
    return next(line for line in text.splitlines() if line.startswith(start))


def test_any_env_is_tabulated_with_the_metrics_its_runs_logged(tmp_path, capsys):
    kwargs = {"n_agents": 3, "continuous": True}
    for seed, (reward, coverage) in enumerate([(10.0, 0.5), (14.0, 0.7)]):
        final = {"reward": reward, "success": coverage > 0.6, "coverage": coverage}
        _run(tmp_path, "MQF", OTHER, seed, {k: float(v) for k, v in final.items()}, env_kwargs=kwargs)
    _run(tmp_path, "IQF", OTHER, 0, curve={"reward": [1.0, 8.0], "coverage": [0.1, 0.4]}, env_kwargs=kwargs)
    assert main(["report", "-f", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "_no runs_" not in out and "Table 1" not in out  # the paper's tables hold no run of it
    assert f"### {OTHER}, --env-kwargs continuous:True n_agents:3 (not in the paper)" in out
    assert "| method | Team Reward | Success Rate | coverage |" in out  # its metrics, team reward first
    mean, half, _ = mean_ci([10.0, 14.0])
    assert f"| MQF | {mean:.2f} ± {half:.2f} (n=2) | 0.50 [0.00, 1.00] (n=2) | 0.60 " in out
    assert "| IQF | 8.00 (n=1) | – | 0.40 (n=1) |" in out  # from its last training-time evaluation
    # --env names it; --paper adds the paper's tables, and no paper number to a table of another env
    assert main(["report", "-f", str(tmp_path), "--env", OTHER, "--paper", "--statistics", "--per-seed"]) == 0
    out = capsys.readouterr().out
    assert "Table 1" not in out and " vs " not in out.split("### Interquartile")[0]
    assert "| MQF | 12.00 (n=2) | 0.50 (n=2) | 0.60 (n=2) |" in out  # the IQM table
    assert f"| {OTHER} | MQF | 2 | – |" in out  # sample efficiency: no paper MQF to reach
    assert f"Not normalised (no paper reference): {OTHER}." in out
    assert "### Per seed: " + OTHER in out and "| MQF | 1 | 14.00 | 1.00 | 0.70 | 10 final episodes |" in out
    assert not (tmp_path / RANDOM_SCORES).exists()  # nothing measured for an env without a reference
    assert main(["report", "-f", str(tmp_path), "--paper"]) == 0
    assert "| CQF | – vs 32.64 ± 4.26" in capsys.readouterr().out  # the paper's tables when asked
    _fails(["report", "-f", str(tmp_path), "--env", "Nope-v0"], capsys, "--env Nope-v0: no runs under", OTHER)


def test_sweeps_closing_report_tabulates_any_env(tmp_path, capsys):
    _run(tmp_path, "MQF", OTHER, 0, {"reward": 3.5})
    assert _report(argparse.Namespace(log_folder=str(tmp_path)), 0) == 0
    assert "| MQF | 3.50 (n=1) |" in capsys.readouterr().out


def test_runs_of_one_env_with_different_env_kwargs_are_not_pooled(tmp_path, capsys):
    _run(tmp_path, "MQF", OTHER, 0, {"reward": 1.0}, env_kwargs={"n_agents": 3})
    _run(tmp_path, "IQF", OTHER, 0, {"reward": 1.0}, env_kwargs={"n_agents": 5})
    for command in ("report", "plot"):
        _fails(
            [command, "-f", str(tmp_path)], capsys, f"{OTHER} has runs with different --env-kwargs: n_agents:"
        )


def test_with_env_the_checks_and_their_messages_concern_that_env_only(tmp_path, capsys):
    """Another env's repeated seed and its mixed --env-kwargs neither print nor refuse a report of
    one env; without --env they do."""
    _run(tmp_path, "MQF", SPREAD, 0, {"reward": 2.0})
    _run(tmp_path / "copy", "MQF", OTHER, 0, {"reward": 1.0}, env_kwargs={"n_agents": 3})
    _run(tmp_path / "again", "MQF", OTHER, 0, {"reward": 1.0}, env_kwargs={"n_agents": 3})
    _run(tmp_path, "IQF", OTHER, 0, {"reward": 1.0}, env_kwargs={"n_agents": 5})
    assert main(["report", "-f", str(tmp_path), "--env", SPREAD]) == 0
    out, err = capsys.readouterr()
    assert "2.00 (n=1)" in out and err == ""
    _fails(
        ["report", "-f", str(tmp_path), "--env", "LandmarkCapture-5A5L-v0"], capsys, "no finished runs under"
    )
    with pytest.raises(SystemExit) as exc:
        main(["report", "-f", str(tmp_path)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "seed counted already" in err and "different --env-kwargs" in err


def test_report_of_a_trained_pettingzoo_env(tmp_path, monkeypatch, capsys):
    """The issue's command: a continuous mpe2 env trained for two seeds, then reported and plotted."""
    monkeypatch.chdir(tmp_path)
    argv = ["train", "--algo", "mqf", "--env", SPREAD, "--env-kwargs", "continuous_actions:True", "-n", "300"]
    argv += ["--seeds", "0", "1", "--eval-freq", "100", "--eval-episodes", "1", "--verbose", "0"]
    assert main([*argv, "--hyperparams", "learning_starts:100", "batch_size:32"]) == 0
    finals = []
    for n in (1, 2):
        with np.load(Path("logs/mqf") / f"{env_folder_name(SPREAD)}_{n}" / "evaluations.npz") as data:
            finals.append(float(data["results"][-1].mean()))
    capsys.readouterr()
    for extra in ([], ["--env", SPREAD, "--statistics"]):
        assert main(["report", *extra]) == 0
        out = capsys.readouterr().out
        mean, half, _ = mean_ci(finals)
        assert f"### {SPREAD}, --env-kwargs continuous_actions:True (not in the paper)" in out
        assert f"| MQF | {mean:.2f} ± {half:.2f} (n=2) |" in out and "_no runs_" not in out
    assert main(["plot", "-o", "figures"]) == 0
    assert Path("figures", f"{env_folder_name(SPREAD)}_reward.png").is_file()


def test_cells_under_five_seeds_show_no_bootstrap_interval(tmp_path, capsys):
    _folder(tmp_path, {("MQF", L2): [70.0, 74.0, 80.0], ("IQF", L2): [50.0, 60.0, 62.0, 64.0, 75.0]})
    assert main(["report", "-f", str(tmp_path), "--statistics"]) == 0
    out = capsys.readouterr().out
    assert "95% bootstrap CI" not in out and "75% at 3 seeds" in out
    iqm_table = out.split("### Interquartile mean over seeds")[1]
    assert f"| MQF | {iqm([70.0, 74.0, 80.0]):.2f} (n=3) |" in iqm_table  # none at 3 seeds
    assert _row(iqm_table, "| IQF |").startswith(f"| IQF | {iqm([50.0, 60.0, 62.0, 64.0, 75.0]):.2f} [")


def test_a_probability_of_improvement_one_way_counts_its_pairs(tmp_path, capsys):
    five = [1.0, 2.0, 3.0, 4.0, 5.0]
    _folder(tmp_path, {("MQF", L2): five, ("IQF", L2): [x + 10 for x in five]})
    assert main(["report", "-f", str(tmp_path), "--statistics"]) == 0
    out = capsys.readouterr().out
    assert "| P(MQF > IQF) | 0.00 (all 25 pairs go to IQF) | 2A2L |" in out and "[0.00, 0.00]" not in out
    # one way within each scenario, not the same way: which way where
    _folder(
        tmp_path / "two", {("MQF", L2): five, ("IQF", L2): [x + 10 for x in five], ("MQF", L5): [20.0] * 2}
    )
    _run(tmp_path / "two", "IQF", L5, 0, {"reward": 1.0})
    assert main(["report", "-f", str(tmp_path / "two"), "--statistics"]) == 0
    row = _row(capsys.readouterr().out, "| P(MQF > IQF) |")
    assert row == (
        "| P(MQF > IQF) | 0.50 (every pair of a scenario goes one way: all 25 to IQF on 2A2L; "
        "all 2 to MQF on 5A5L) | 2A2L, 5A5L |"
    )


def test_the_best_ddpg_family_method_is_the_papers(tmp_path, capsys):
    # On 2A2L the paper's best DDPG-family method is IDDPG (77.38); here MADDPG-Ind scores more.
    rewards = {
        ("MQF", L2): [60.0, 70.0, 65.0],
        ("IDDPG", L2): [50.0, 75.0, 55.0],
        ("MADDPG-Ind", L2): [90.0] * 3,
    }
    _folder(tmp_path, {**rewards, ("MQF", L5): [150.0, 160.0], ("IDDPG", L5): [100.0, 120.0]})
    assert main(["report", "-f", str(tmp_path), "--statistics"]) == 0
    out = capsys.readouterr().out
    row = _row(out, "| P(MQF > best DDPG-family method) |")
    assert "| 2A2L (IDDPG); no runs of the paper's best on 5A5L (MADDPG-Ind) |" in row
    assert "MADDPG-Ind (paper's best" not in out and "| 2A2L | IDDPG (paper's best DDPG-family) |" in out


def test_normalised_iqm_compares_methods_on_the_scenarios_they_share(tmp_path, capsys):
    _folder(tmp_path, {("MQF", L2): [80.46, 40.23], ("MQF", L5): [0.0, 0.0], ("IQF", L2): [80.46, 80.46]})
    assert main(["report", "-f", str(tmp_path), "--statistics"]) == 0
    out = capsys.readouterr().out
    assert "Shared: the scenarios every method below has runs on (2A2L)" in out
    # on 2A2L the paper's best is MQF's 80.46 and the random policy scores 0: MQF's runs are 1.0 and 0.5
    assert _row(out, "| MQF | 0.75 [0.50, 1.00] | 2 |").endswith("| 2 | 0.25 [0.25, 0.50] | 4 | 2A2L, 5A5L |")
    assert _row(out, "| IQF | 1.00 [1.00, 1.00] | 2 |").endswith("| 2A2L |")


def test_comparisons_name_their_tests_and_word_each_verdict_by_its_p(tmp_path, capsys):
    mqf, iqf = [74.0, 80.0, 65.0, 78.0, 72.0], [50.0, 77.0, 70.0, 40.0, 60.0]
    iddpg = [90.0, 91.0, 92.0]  # above MQF everywhere, where the paper has MQF above it
    _folder(tmp_path, {("MQF", L2): mqf, ("IQF", L2): iqf, ("IDDPG", L2): iddpg})
    assert main(["report", "-f", str(tmp_path), "--statistics"]) == 0
    out = capsys.readouterr().out
    welch = stats.ttest_ind(mqf, iqf, equal_var=False).pvalue
    mann_whitney = stats.mannwhitneyu(mqf, iqf, alternative="two-sided").pvalue
    assert 0.05 <= welch < 0.1 and 0.05 <= mann_whitney < 0.1  # MQF above IQF, not significantly
    assert _row(out, "| 2A2L | IQF | 5 vs 5 |") == (
        f"| 2A2L | IQF | 5 vs 5 | {np.mean(mqf) - np.mean(iqf):+.2f} | {80.46 - 74.98:+.2f} | {welch:.3f} "
        f"| {mann_whitney:.3f} | 0.84 | MQF above IQF, consistent in direction, not significant |"
    )
    row = _row(out, "| 2A2L | IDDPG (paper's best DDPG-family) |")
    assert row.endswith(
        "| 0.00 (all 15 pairs go to IDDPG) | MQF below IDDPG, opposite to the paper, significant |"
    )
    result = compare(mqf, iddpg)
    assert result.welch_p == pytest.approx(stats.ttest_ind(mqf, iddpg, equal_var=False).pvalue)
    assert (result.p_better, result.pairs) == (0.0, 15) and result.welch_p < 0.05
    assert np.isnan(compare([1.0], iddpg).welch_p)  # one run: no t-test


def test_a_rise_at_the_end_is_worded_by_its_p(tmp_path, capsys):
    # Three seeds over ten evaluations; over the last quarter one falls and two rise: up on average,
    # not significantly.
    for seed, slope in enumerate([4.0, 6.0, -5.0]):
        curve = [float(i) if i < 7 else 6.0 + slope * (i - 6) for i in range(10)]
        _run(tmp_path, "MQF", L2, seed, curve={"reward": curve})
    _folder(tmp_path, {("MQF", L2): []})  # the random policy's score, not measured here
    out = render_report(str(tmp_path), statistics=True)
    assert _row(out, "| 2A2L | MQF | 3 |").endswith(" | rising, not significant (+4.17, p=0.34) | – | – |")


def test_the_plots_band_is_each_steps_t_interval_over_seeds():
    from sb3_mqf.zoo.stats import mean_band

    table = np.array([[1.0, 2.0, 3.0], [2.0, 2.0, 5.0], [4.0, 2.0, 4.5]])  # [seeds, steps]
    low, high = mean_band(table)
    for step in range(3):
        mean, half, _ = mean_ci(table[:, step])
        assert (low[step], high[step]) == pytest.approx((mean - half, mean + half))
    assert high[0] - low[0] == pytest.approx(2 * stats.t.ppf(0.975, 2) * table[:, 0].std(ddof=1) / np.sqrt(3))
    assert np.isnan(mean_band(table[:1])).all()  # one seed: no band


def test_the_plots_value_axis_spans_the_seeds_and_the_paper_not_a_two_seed_band():
    from sb3_mqf.zoo.plot import value_limits
    from sb3_mqf.zoo.stats import mean_band

    table = np.array([[-100.0, 0.0, 100.0], [100.0, 50.0, -100.0]])  # two walker seeds that flip
    low, high = mean_band(table)
    assert low.min() < -1000 and high.max() > 1000  # t = 12.7 at two seeds
    assert value_limits([table], [(94.61, 1.89)]) == pytest.approx((-110.0, 110.0))
    assert value_limits([table[:1, :2]], [(120.0, 10.0)]) == pytest.approx((-111.5, 141.5))
    assert value_limits([np.array([[0.5, np.nan]])], []) == (-0.5, 1.5)  # one value: a unit margin
