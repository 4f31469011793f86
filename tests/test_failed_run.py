"""A run whose env (or callback, or algorithm) raises keeps why: status failed, the message, the traceback."""

from __future__ import annotations

import textwrap

import pytest
import yaml

from sb3_mqf.zoo.cli import main

CRASHING_ENV = """
from mpe2 import simple_spread_v3
from pettingzoo.utils.wrappers import BaseParallelWrapper


class CrashAt(BaseParallelWrapper):
    def __init__(self, env, at):
        super().__init__(env)
        self.at, self.steps = at, 0

    def step(self, actions):
        self.steps += 1
        if self.steps == self.at:
            raise ValueError(f"the simulator diverged at step {self.steps}")
        return super().step(actions)


def parallel_env(at=150):
    return CrashAt(simple_spread_v3.parallel_env(N=2, continuous_actions=True, max_cycles=25), at)
"""


def test_an_env_that_raises_marks_the_run_failed_with_its_message_and_traceback(
    tmp_path, monkeypatch, capsys
):
    (tmp_path / "crashenv.py").write_text(textwrap.dedent(CRASHING_ENV))
    monkeypatch.syspath_prepend(str(tmp_path))
    logs = tmp_path / "logs"
    argv = [
        "train",
        "--algo",
        "mqf",
        "--env",
        "crashenv:parallel_env",
        "-n",
        "300",
        "-f",
        str(logs),
        "--seed",
        "0",
        "--eval-freq",
        "0",
        "--verbose",
        "0",
        "--no-progress",
        "--hyperparams",
        "learning_starts:100",
        "batch_size:16",
        "policy_kwargs:dict(net_arch=[8],n_action_samples=10)",
    ]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "training raised ValueError: the simulator diverged at step 150; the run is marked failed" in err
    (run,) = (logs / "mqf").iterdir()
    config = yaml.safe_load((run / "config.yml").read_text())
    assert config["status"] == "failed"
    assert config["failed_by"] == "ValueError: the simulator diverged at step 150"
    trace = (run / "traceback.txt").read_text()
    assert "Traceback (most recent call last)" in trace and "in step" in trace and "diverged" in trace
    with pytest.raises(SystemExit):
        main(["train", "--resume", str(run), "--trust-env"])
    assert "failed (ValueError: the simulator diverged at step 150)" in capsys.readouterr().err
