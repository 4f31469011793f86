"""rl-zoo YAML keys the multi-agent layouts do not take are refused in one line that says what to do."""

from __future__ import annotations

from pathlib import Path

import pytest

from sb3_mqf.zoo.cli import main

ENV = "LandmarkCapture-2A2L-v0"


@pytest.mark.parametrize(
    ("entry", "advice"),
    [
        ("env_wrapper:gymnasium.wrappers.TimeLimit", "wrap that in an env factory"),
        ("frame_stack:4", "supersuit.frame_stack_v2"),
        ("normalize:True", "supersuit.normalize_obs_v0"),
    ],
)
def test_rl_zoo_keys_the_layouts_do_not_take_are_one_line(entry, advice, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(["train", "--algo", "mqf", "--env", ENV, "--hyperparams", entry])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    key = entry.split(":")[0]
    assert f"--hyperparams: entry '{ENV}': key '{key}':" in err and advice in err
    assert len(err.splitlines()) == 1
    assert not Path("logs").exists()
