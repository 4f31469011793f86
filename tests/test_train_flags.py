"""rl-zoo's ``train -i/--trained-agent``, ``--vec-env subproc``, ``-uuid`` and ``optimize
--optimization-log-path``, end to end from the command line on tiny runs."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from test_zoo import ENV, TINY, TRAIN, _InterruptAt

from sb3_mqf.zoo.cli import main


class _Record(BaseCallback):
    """Keeps the model's weights, replay buffer fill and epsilon as ``learn`` starts."""

    def _on_training_start(self) -> None:
        self.weights = {k: v.clone() for k, v in self.model.policy.state_dict().items()}
        self.buffer_pos = int(self.model.replay_buffer.pos)
        self.epsilon = float(self.model.exploration_schedule(self.model._current_progress_remaining))

    def _on_step(self) -> bool:
        return True


def _config(run: Path) -> dict:
    return yaml.safe_load((run / "config.yml").read_text())


def test_trained_agent_starts_a_new_run_from_the_saved_weights(tmp_path, monkeypatch, capsys):
    from sb3_mqf import MQF

    monkeypatch.chdir(tmp_path)
    tiny = [*TINY, "exploration_fraction:0.5"]  # epsilon reaches its end at 50 of the 100 steps
    assert main([*TRAIN, "-n", "100", "--seed", "0", "--save-replay-buffer", "--hyperparams", *tiny]) == 0
    first = Path("logs/mqf") / f"{ENV}_1"
    saved = MQF.load(first / f"{ENV}.zip")

    record = _Record()
    code = main(
        [*TRAIN, "-n", "100", "--seed", "1", "-i", str(first), "--hyperparams", *tiny], callbacks=[record]
    )
    assert code == 0
    for key, value in saved.policy.state_dict().items():
        assert torch.equal(record.weights[key], value), key
    with np.load(first / "replay_buffer.npz") as data:  # kept by --save-replay-buffer
        assert record.buffer_pos == json.loads(str(data["__header__"]))["pos"] > 0
    assert record.epsilon == pytest.approx(saved.exploration_final_eps)  # goes on, not back to 1
    second = Path("logs/mqf") / f"{ENV}_2"
    origin = _config(second)["trained_agent"]
    assert origin["path"] == str((first / f"{ENV}.zip").resolve()) and origin["env_steps"] == 100
    assert origin["run"] == str(first.resolve()) and origin["replay_buffer"].endswith("replay_buffer.npz")
    with np.load(second / "evaluations.npz") as data:
        assert data["timesteps"].tolist() == [100]  # its own steps, from 0

    # Resumed, a continued run keeps its schedules going on from the saved agent's steps.
    argv = [*TRAIN, "-n", "200", "--seed", "2", "-i", str(first), "--hyperparams", *tiny]
    assert main(argv, callbacks=[_InterruptAt(100)]) == 130  # at 50 of its 200 env steps
    third = Path("logs/mqf") / f"{ENV}_3"
    resumed = _Record()
    assert main(["train", "--resume", str(third), "--verbose", "0"], callbacks=[resumed]) == 0
    assert resumed.epsilon == pytest.approx(saved.exploration_final_eps)  # 150 of 100 steps of decay
    assert _config(third)["trained_agent"]["env_steps"] == 100 and _config(third)["status"] == "complete"

    capsys.readouterr()
    for argv, words in (
        (["--algo", "iqf", "--env", ENV], "a run of algo mqf, not iqf"),
        (["--algo", "mqf", "--env", "LandmarkCapture-5A5L-v0"], "a run of env"),
        (["--algo", "mqf", "--env", ENV, "--resume"], "start a new run"),
    ):
        with pytest.raises(SystemExit) as exit_info:
            main(["train", *argv, "-i", str(first), "-n", "100", "--hyperparams", *tiny])
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and words in err and len(err.strip().splitlines()) == 1, err
    loose = Path("loose.zip")  # a model file outside any run folder: its algorithm is read from the zip
    loose.write_bytes((first / f"{ENV}.zip").read_bytes())
    with pytest.raises(SystemExit):
        main(["train", "--algo", "iqf", "--env", ENV, "-i", str(loose), "-n", "100", "--hyperparams", *tiny])
    assert "was saved by MQF, and --algo iqf trains IQF" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([*TRAIN, "-n", "100", "-i", "nowhere.zip", "--hyperparams", *tiny])
    assert "no such model .zip or run folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # a network of another shape
        main(
            [
                *TRAIN,
                "-n",
                "100",
                "-i",
                str(first),
                "--hyperparams",
                *TINY[:-1],
                "policy_kwargs:dict(net_arch=[8])",
            ]
        )
    assert "does not fit this run" in capsys.readouterr().err
    names = sorted(p.name for p in Path("logs/mqf").iterdir())
    assert names == [f"{ENV}_{n}" for n in (1, 2, 3)]  # nothing left behind


def test_vec_env_subproc_trains_as_dummy(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    two = [*TINY, "n_envs:2"]
    assert main([*TRAIN, "-n", "100", "--seed", "4", "--eval-freq", "50", "--hyperparams", *two]) == 0
    argv = [*TRAIN, "-n", "100", "--seed", "4", "--eval-freq", "50", "--vec-env", "subproc"]
    assert main([*argv, "--hyperparams", *two]) == 0
    dummy, subproc = (Path("logs/mqf") / f"{ENV}_{n}" for n in (1, 2))
    assert _config(dummy)["vec_env"] == "dummy" and _config(subproc)["vec_env"] == "subproc"
    with np.load(dummy / "evaluations.npz") as a, np.load(subproc / "evaluations.npz") as b:
        assert a["timesteps"].tolist() == b["timesteps"].tolist() == [50, 100]
        assert np.array_equal(a["results"], b["results"])
    assert (dummy / "0.monitor.csv").read_text().count("\n") == (subproc / "0.monitor.csv").read_text().count(
        "\n"
    )


def test_uuid_run_folders_are_found_by_every_command(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([*TRAIN, "-n", "100", "--seed", "0", "-uuid", "--hyperparams", *TINY]) == 0
    (run,) = Path("logs/mqf").iterdir()
    assert re.fullmatch(rf"{ENV}_1_[0-9a-f]{{8}}(-[0-9a-f]{{4}}){{3}}-[0-9a-f]{{12}}", run.name), run.name
    config = _config(run)
    assert config["run"] == "1" and run.name.endswith(config["uuid"])
    assert main([*TRAIN, "-n", "100", "--seed", "1", "--hyperparams", *TINY]) == 0
    assert (Path("logs/mqf") / f"{ENV}_2").is_dir()  # numbering counts the uuid run
    capsys.readouterr()
    assert main(["evaluate", "--algo", "mqf", "--env", ENV, "--exp-id", "1", "-n", "1"]) == 0
    assert (run / "final_evaluation.json").is_file()
    assert main(["report"]) == 0
    assert "MQF" in capsys.readouterr().out
    assert main(["plot", "--env", ENV, "-o", "curve.png"]) == 0 and Path("curve.png").is_file()
    capsys.readouterr()
    assert main(["train", "--algo", "mqf", "--env", ENV, "--resume", "--seed", "0", "--verbose", "0"]) == 0
    assert f"{run}: complete" in capsys.readouterr().out


def test_optimization_log_path_keeps_each_trials_run(tmp_path):
    pytest.importorskip("optuna")
    from test_optimize import OPTIMIZE
    from test_optimize import TINY as TINY_VDN

    from sb3_mqf.zoo.search_files import search_folder

    logs = tmp_path / "trial_runs"
    argv = [*OPTIMIZE, "--n-trials", "2", "--seed", "0", "-f", str(tmp_path / "logs")]
    assert main([*argv, "--optimization-log-path", str(logs), "--hyperparams", *TINY_VDN]) == 0
    assert sorted(p.name for p in logs.iterdir()) == ["trial_0", "trial_1"]
    for n in (0, 1):
        trial = logs / f"trial_{n}"
        for name in ("evaluations.npz", "evaluations.csv", "0.monitor.csv", f"{ENV}.zip", "trial.yml"):
            assert (trial / name).is_file(), (trial, name)
        assert yaml.safe_load((trial / "trial.yml").read_text())["trial"] == n
    assert not (search_folder(tmp_path / "logs", "mqf", ENV, "study") / "trials").exists()
