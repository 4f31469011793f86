"""An ablation's tools: ``train --label`` names a variant, ``report`` and ``plot`` pool the runs of
several folders (and refuse one method from two), and ``report --against`` sets every method
against reference methods by the test it names."""

from __future__ import annotations

import numpy as np
from scipy import stats
from test_faults import _fails
from test_progress import _train
from test_report import L2, L5, _folder, _row, _run

from sb3_mqf.zoo.against import welch_difference
from sb3_mqf.zoo.cli import main
from sb3_mqf.zoo.report import render_report
from sb3_mqf.zoo.run_folder import load_config
from sb3_mqf.zoo.runs import find_runs


def test_a_label_names_the_variant_in_reports_and_a_resumed_run_keeps_it(tmp_path, capsys):
    argv = ["--seed", "0", "--eval-freq", "100", "--verbose", "0", "--save-freq", "100"]
    assert _train(tmp_path, 200, *argv, "--label", "MQF (Huber)", hyperparams=["loss:huber"]) == 0
    run = tmp_path / "mqf" / "LandmarkCapture-2A2L-v0_1"
    config = load_config(run)
    assert (config["label"], config["label_given"]) == ("MQF (Huber)", True)
    assert [r.label for r in find_runs(tmp_path)] == ["MQF (Huber)"]
    assert main(["train", "--resume", str(run), "-n", "300", "--verbose", "0"]) == 0
    assert load_config(run)["label"] == "MQF (Huber)"
    assert "| MQF (Huber) |" in render_report(str(tmp_path))
    _fails(
        ["train", "--resume", str(run), "--label", "other"], capsys, "--label", "a resumed run keeps its own"
    )


def test_a_label_that_cannot_be_a_table_cell_is_refused(tmp_path, capsys):
    for bad in ("", "  ", "MQF | Huber"):
        _fails(
            ["train", "--algo", "mqf", "--env", L2, "-f", str(tmp_path), "--label", bad], capsys, "--label"
        )
    assert not any(tmp_path.iterdir())


def test_without_a_label_a_run_is_named_by_its_method(tmp_path):
    assert _train(tmp_path, 150, "--seed", "0", "--eval-freq", "0", "--verbose", "0") == 0
    config = load_config(tmp_path / "mqf" / "LandmarkCapture-2A2L-v0_1")
    assert (config["label"], config["label_given"]) == ("MQF", False)


def test_report_pools_folders_but_not_one_method_from_two(tmp_path, capsys):
    base = _folder(tmp_path / "base", {("MQF", L2): [10.0, 12.0], ("IQF", L5): [5.0, 6.0]})
    study = _folder(tmp_path / "study", {("IQF", L2): [8.0, 9.0], ("IQF", L5): [7.0, 7.5]})
    text = render_report([base, study], envs=[L2])
    assert "| MQF | 11.00" in text and "| IQF | 8.50" in text
    _fails(
        ["report", "-f", str(base), str(study)],
        capsys,
        f"IQF on {L5} has runs under",
        str(base),
        str(study),
        "each folder is one experiment",
    )
    _fails(["plot", "-f", str(base), str(study), "-o", str(tmp_path / "png")], capsys, "IQF on", "--label")
    assert main(["plot", "-f", str(base), str(study), "--env", L2, "-o", str(tmp_path / "l2.png")]) == 0
    assert "(4 runs)" in capsys.readouterr().out  # MQF's 2 of one folder and IQF's 2 of the other
    assert (tmp_path / "l2.png").is_file()


def test_against_gives_welchs_difference_and_the_share_of_pairs_over_iqf(tmp_path):
    rewards = {("MQF", L5): [190.0, 200.0, 205.0], ("IQF", L5): [180.0, 195.0, 185.0]}
    folder = _folder(tmp_path, rewards)
    for seed, value in enumerate([150.0, 170.0]):
        _run(folder, "IDDPG", L5, seed, {"reward": value, "success": 0.5})
    text = render_report(str(folder), against=["MQF"])
    x, y = np.array(rewards[("IQF", L5)]), np.array(rewards[("MQF", L5)])
    test = stats.ttest_ind(x, y, equal_var=False)
    low, high = test.confidence_interval(0.95)
    iqf = _row(text, "| 5A5L | IQF |")
    assert f"{x.mean() - y.mean():+.2f} [{low:+.2f}, {high:+.2f}], p={test.pvalue:.2f}" in iqf
    mqf = _row(text, "| 5A5L | MQF |")
    assert mqf.split(" | ")[5] == "–"  # no difference from itself
    assert "0.89 (9 pairs)" in mqf  # 8 of 9 pairs above IQF's runs
    iddpg = _row(text, "| 5A5L | IDDPG |")
    assert "0.50 ± " in iddpg and "0.00 (all 6 pairs go to IQF)" in iddpg
    one_seed = welch_difference(np.array([1.0]), np.array([2.0, 3.0]))
    assert one_seed[0] == -1.5 and np.isnan(one_seed[1:]).all()  # no interval from one run


def test_against_a_method_with_no_runs_names_those_with_runs(tmp_path, capsys):
    folder = _folder(tmp_path, {("MQF", L2): [1.0, 2.0]})
    _fails(["report", "-f", str(folder), "--against", "MQF-authors"], capsys, "--against MQF-authors", "MQF")
