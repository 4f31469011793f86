"""The ablation's arms and its screening design (experiments/studies/ablation.yml,
experiments/ablation_screen.py): every arm is a run `train` accepts, the screen's rows are the
committed ones and read back as their levels, and the fit recovers known main effects."""

from __future__ import annotations

import shutil
from pathlib import Path

import ablation_screen as screen
import numpy as np
import pytest

from sb3_mqf.zoo.build import prepare
from sb3_mqf.zoo.errors import ZooError

ROOT = Path(__file__).resolve().parents[1]
ENV = "LandmarkCapture-5A5L-v0"


def test_every_arm_is_a_run_train_accepts():
    for arm, (algo, label, tokens) in screen._arm_lines().items():
        hyperparams, _ = prepare(algo, ENV, list(tokens), n_timesteps=50_000)
        assert label and hyperparams["n_timesteps"] == 50_000, arm


def test_the_committed_screen_is_the_design_and_reads_back_as_its_levels():
    factors = screen.factors()
    assert len(factors) == 11 and len({f.key for f in factors}) == 11
    text = screen.STUDY.read_text()
    assert "\n".join(screen.design_lines()) + "\n" in text  # the committed s* arms, as printed
    committed = [tokens for arm, (_, _, tokens) in screen._arm_lines().items() if arm.startswith("s")]
    rows = screen.design_rows(len(factors))
    assert (rows.sum(axis=0) == 0).all() and (rows.T @ rows == 12 * np.eye(11)).all()  # balanced, orthogonal
    assert len(committed) == 11
    for levels, tokens in zip(rows, committed, strict=False):
        hyperparams, _ = prepare(screen.A_ALGO, ENV, list(tokens))
        assert screen.levels_of(hyperparams, factors) == levels.tolist(), tokens
    # The two ends are the presets themselves, and one a_* arm flips exactly its own factor.
    assert screen.levels_of(prepare("mqf_authors", ENV)[0], factors) == [1] * 11
    assert screen.levels_of(prepare("mqf", ENV)[0], factors) == [-1] * 11
    mse = prepare("mqf_authors", ENV, ["loss:mse"])[0]
    assert screen.levels_of(mse, factors) == [-1 if f.key == "loss" else 1 for f in factors]
    assert screen.levels_of(prepare("mqf_authors", ENV, ["tau:0.02"])[0], factors) is None


def test_the_fit_recovers_known_main_effects():
    """Two seeds of the 12 rows, final values made from a known model: the exploration schedule
    worth +20 and the loss +6 (A's setting minus P's), every other factor nothing, noise sd 1."""
    factors = screen.factors()
    names = [f.arm for f in factors]
    rows = np.vstack([screen.design_rows(11)] * 2)
    rng = np.random.default_rng(0)
    eps, loss = names.index("a_linear_epsilon"), names.index("a_mse")
    values = 180 + 10 * rows[:, eps] + 3 * rows[:, loss] + rng.normal(0, 1, len(rows))
    fitted = {row["factor"]: row for row in screen.fit(rows, values, names)}
    assert set(fitted) == set(names)
    for name, row in fitted.items():
        truth = {"a_linear_epsilon": 20.0, "a_mse": 6.0}.get(name, 0.0)
        assert row["low"] < truth < row["high"], (name, row)
        assert (row["p"] < 1e-6) == (truth != 0), (name, row)
    # One point against another cannot tell 11 factors apart: one clear refusal.
    with pytest.raises(ZooError, match="cannot tell"):
        screen.fit(np.array([[1] * 11, [-1] * 11, [-1] * 11]), np.array([1.0, 0.0, 0.5]), names)


def test_effects_from_committed_runs(tmp_path, capsys):
    """The command on the committed P and A cells plus the p_huber arm: three settings leave the 11
    factors confounded (exit 2, one line); with the loss as the only factor the fit is P against
    p_huber."""
    for source, name in (
        ("results/reproduction/5a5l/mqf", "p"),
        ("results/authors_settings/5a5l/mqf_authors", "a"),
        ("results/ablation/5a5l/p_huber", "p_huber"),
    ):
        shutil.copytree(ROOT / source, tmp_path / name)
    assert screen.main(["effects", "-f", str(tmp_path), "--env", ENV]) == 2
    assert "cannot tell every varied factor" in capsys.readouterr().err
    shutil.rmtree(tmp_path / "a")
    out = tmp_path / "table.md"
    assert screen.main(["effects", "-f", str(tmp_path), "--env", ENV, "-o", str(out)]) == 0
    table = out.read_text()
    assert "6 runs at 2 settings" in table and "| a_mse | 1 | 5 | +" in table
    assert "Not varied by these runs (no estimate): a_joint_minibatches" in table
