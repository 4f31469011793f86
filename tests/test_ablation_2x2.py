"""The ablation's 2 x 2 (experiments/ablation_2x2.py): a run joins its cell by the settings it trained
with, a two-cell contrast is scipy's Welch test, and the table over the committed presets' runs is
made from their final evaluations."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import ablation_2x2 as two_by_two
import numpy as np
import pytest
from scipy import stats

from sb3_mqf.zoo.build import prepare
from sb3_mqf.zoo.formats import fmt_p

ROOT = Path(__file__).resolve().parents[1]
ENV = "LandmarkCapture-5A5L-v0"


@pytest.mark.parametrize(
    ("algo", "tokens", "cell"),
    [
        ("mqf_authors", [], ("mqf_authors", "huber")),
        ("mqf_authors", ["loss:mse"], ("mqf_authors", "mse")),
        ("iqf_authors", ["loss:huber"], ("iqf_authors", "huber")),
        ("iqf_authors", [], ("iqf_authors", "mse")),
        ("mqf_authors", ["tau:0.005"], None),  # another setting: not in the 2 x 2
        ("mqf_authors", ["independent_minibatches:False"], None),
        ("iqf_authors", ["max_grad_norm:10"], None),  # a setting the preset leaves at its default
        ("mqf", [], None),
    ],
)
def test_a_run_joins_its_cell_by_its_settings(algo, tokens, cell):
    hyperparams, _ = prepare(algo, ENV, tokens, n_timesteps=50_000)  # a cut budget is not a setting
    assert two_by_two.cell_of(algo, hyperparams) == cell


@pytest.mark.parametrize(
    ("algo", "tokens", "cell"),
    [
        ("iqf_authors", [], ("scaled", "mse")),
        ("iqf_authors", ["loss:huber"], ("scaled", "huber")),
        ("iqf_authors", ["stored_action_scale:1.0"], ("unscaled", "mse")),
        ("iqf_authors", ["loss:huber", "stored_action_scale:1.0"], ("unscaled", "huber")),
        ("iqf_authors", ["stored_action_scale:2.0"], None),  # neither the authors' scale nor none
        ("iqf_authors", ["stored_action_scale:1.0", "tau:0.005"], None),
        ("mqf_authors", [], None),  # the scale design is on independent learners only
    ],
)
def test_a_run_joins_its_scale_cell_by_its_loss_and_stored_action_scale(algo, tokens, cell):
    hyperparams, _ = prepare(algo, ENV, tokens, n_timesteps=50_000)
    assert two_by_two.cell_of(algo, hyperparams, design="scale") == cell


def test_the_scale_design_over_the_committed_runs_tells_the_scaling_at_huber_by_welchs_test(capsys):
    folders = [str(ROOT / "results/ablation"), str(ROOT / "results/authors_settings")]
    finals = {
        arm: [
            json.loads(path.read_text())["metrics"]["reward"]["mean"]
            for path in sorted((ROOT / "results/ablation/5a5l" / arm).glob("seed*/final_evaluation.json"))
        ]
        for arm in ("iqf_authors_huber", "iqf_authors_huber_unscaled")
    }
    assert all(len(values) >= 2 for values in finals.values())
    assert two_by_two.main(["-f", *folders, "--design", "scale"]) == 0
    out = capsys.readouterr().out
    scaled, unscaled = (np.array(finals[arm]) for arm in ("iqf_authors_huber", "iqf_authors_huber_unscaled"))
    assert (
        f"| iqf_authors_huber_unscaled | unscaled | huber | {len(unscaled)} | {unscaled.mean():.2f} ±" in out
    )
    welch = stats.ttest_ind(scaled, unscaled, equal_var=False)
    row = next(line for line in out.splitlines() if line.startswith("| the scaling, at Huber"))
    assert f"| {scaled.mean() - unscaled.mean():+.2f} |" in row and f"| {fmt_p(welch.pvalue)} |" in row
    assert "--design scale" in out.splitlines()[0]


def test_a_two_cell_contrast_is_welchs_test_and_the_interaction_its_four_cell_form():
    rng = np.random.default_rng(0)
    cells = [rng.normal(mean, sd, n) for mean, sd, n in [(200, 20, 4), (170, 3, 3), (185, 5, 3), (190, 2, 4)]]
    gap = two_by_two.contrast((1, 0, 0, -1), cells)
    welch = stats.ttest_ind(cells[0], cells[3], equal_var=False)
    assert gap["estimate"] == pytest.approx(cells[0].mean() - cells[3].mean())
    assert gap["p"] == pytest.approx(welch.pvalue)
    low, high = welch.confidence_interval(0.95)
    assert (gap["low"], gap["high"]) == (pytest.approx(low), pytest.approx(high))
    interaction = two_by_two.contrast((1, -1, -1, 1), cells)
    means = [c.mean() for c in cells]
    assert interaction["estimate"] == pytest.approx(means[0] - means[1] - means[2] + means[3])
    assert interaction["se"] == pytest.approx(np.sqrt(sum(c.var(ddof=1) / len(c) for c in cells)))
    # One run in a weighted cell: an estimate, no interval; none: nothing.
    single = two_by_two.contrast((1, -1, 0, 0), [cells[0], cells[1][:1], cells[2], cells[3]])
    assert single["estimate"] is not None and single["low"] is None
    assert (
        two_by_two.contrast((1, -1, 0, 0), [cells[0], cells[1][:0], cells[2], cells[3]])["estimate"] is None
    )


def test_the_table_over_the_committed_presets_is_their_final_evaluations(capsys):
    folder = ROOT / "results" / "authors_settings"
    finals = {
        algo: [
            json.loads(path.read_text())["metrics"]["reward"]["mean"]
            for path in sorted((folder / "5a5l" / algo).glob("seed*/final_evaluation.json"))
        ]
        for algo in ("mqf_authors", "iqf_authors")
    }
    assert len(finals["mqf_authors"]) >= 2 and len(finals["iqf_authors"]) >= 2
    assert two_by_two.main(["-f", str(folder)]) == 0
    out = capsys.readouterr().out
    a, iqf = (np.array(finals[algo]) for algo in ("mqf_authors", "iqf_authors"))
    for cell, values in (
        ("A (mqf_authors) | summed, rows per agent | huber", a),
        ("IQF-authors | independent | mse", iqf),
    ):
        half = stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values))
        assert f"| {cell} | {len(values)} | {values.mean():.2f} ± {half:.2f} |" in out
    welch = stats.ttest_ind(a, iqf, equal_var=False)
    assert f"| the gap, A - IQF-authors | {a.mean() - iqf.mean():+.2f} |" in out
    assert f"| {fmt_p(welch.pvalue)} |" in out


def test_runs_of_one_label_and_seed_in_two_cells_count_in_each(tmp_path, capsys):
    """A and A with the MSE loss, both unlabelled (``MQF-authors``), seed 0: one run of each cell,
    not a repeated seed."""
    shutil.copytree(ROOT / "results/authors_settings/5a5l/mqf_authors/seed0", tmp_path / "a")
    shutil.copytree(ROOT / "results/ablation/5a5l/a_mse/seed0", tmp_path / "a_mse")
    config = tmp_path / "a_mse" / "config.yml"
    config.write_text(config.read_text().replace("label_given: true", "label_given: false"))
    cells, _ = two_by_two.cell_runs([str(tmp_path)], ENV, "reward")
    assert {run.label for runs in cells.values() for run in runs} == {"MQF-authors"}
    assert [len(cells[key]) for key in two_by_two.CELLS] == [1, 1, 0, 0]
    assert "counted already" not in capsys.readouterr().err


def test_no_run_of_any_cell_is_one_line_and_exit_2(tmp_path, capsys):
    assert two_by_two.main(["-f", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ablation_2x2: no complete run of the update 2 x 2's cells") and "\n" not in err


def test_a_metric_no_run_records_is_named_in_one_line(capsys):
    folders = [str(ROOT / "results/ablation"), str(ROOT / "results/authors_settings")]
    assert two_by_two.main(["-f", *folders, "--metric", "sucess"]) == 2
    err = capsys.readouterr().err.strip()
    assert "with a final 'sucess'" in err and "\n" not in err


def test_an_output_in_a_missing_folder_is_one_line_and_exit_2(tmp_path, capsys):
    folders = [str(ROOT / "results/ablation"), str(ROOT / "results/authors_settings")]
    target = tmp_path / "missing" / "table.md"
    assert two_by_two.main(["-f", *folders, "-o", str(target)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"ablation_2x2: -o {target}: No such file or directory") and "\n" not in err
