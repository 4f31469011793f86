"""The training progress bar counts environment steps, as ``-n`` does, and names each seed's run."""

from __future__ import annotations

import re

from sb3_mqf.zoo.cli import main

TINY = [
    "--hyperparams",
    "learning_starts:100",
    "batch_size:16",
    "policy_kwargs:dict(net_arch=[8],n_action_samples=10)",
]


def _train(tmp_path, *extra):
    return main(
        [
            "train",
            "--algo",
            "mqf",
            "--env",
            "LandmarkCapture-2A2L-v0",
            "-n",
            "300",
            "-f",
            str(tmp_path),
            "--eval-freq",
            "0",
            "--verbose",
            "0",
            "--progress",
            *extra,
            *TINY,
        ]
    )


def test_the_bar_counts_env_steps_not_sb3_timesteps(tmp_path, capsys):
    assert _train(tmp_path, "--seed", "0") == 0
    err = capsys.readouterr().err
    assert re.search(r"mqf LandmarkCapture-2A2L-v0 seed 0: 100%.*300/300 \[", err), err[-500:]
    assert "600/600" not in err  # SB3's own bar counts a timestep per agent


def test_each_parallel_seed_has_its_own_bar(tmp_path, capfd):
    assert _train(tmp_path, "--seeds", "0", "1", "--n-jobs", "2") == 0
    err = capfd.readouterr().err  # the workers write to the process's stderr
    for seed in (0, 1):
        assert re.search(rf"mqf LandmarkCapture-2A2L-v0 seed {seed}: 100%.*300/300", err), err[-800:]


def test_logs_count_env_steps_and_team_episodes(tmp_path, capsys):
    """TensorBoard's x-axis is env steps, ``time/episodes`` team episodes, and copies ending together
    print one table (2A2L's episodes are 50 steps: 4 copies x 2 agents end at every 50th step)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    main(
        [
            "train",
            "--algo",
            "mqf",
            "--env",
            "LandmarkCapture-2A2L-v0",
            "-n",
            "400",
            "-f",
            str(tmp_path),
            "--seed",
            "0",
            "--eval-freq",
            "0",
            "--verbose",
            "1",
            "--no-progress",
            "-tb",
            "--log-interval",
            "4",
            "--hyperparams",
            "learning_starts:100",
            "batch_size:16",
            "n_envs:4",
            "policy_kwargs:dict(net_arch=[8],n_action_samples=10)",
        ]
    )
    out = capsys.readouterr().out
    episodes = [int(m) for m in re.findall(r"\|\s+episodes\s+\|\s+(\d+)", out)]
    totals = [int(m) for m in re.findall(r"\|\s+total_timesteps\s+\|\s+(\d+)", out)]
    assert episodes == [4, 8] and len(totals) == len(set(totals)) == 2  # team episodes; one table a step
    events = next((tmp_path / "mqf" / "LandmarkCapture-2A2L-v0_1" / "tb").rglob("events.out.tfevents.*"))
    accumulator = EventAccumulator(str(events))
    accumulator.Reload()
    steps = [event.step for event in accumulator.Scalars("rollout/ep_rew_mean")]
    assert steps == [200, 400]  # env steps of the 4 copies at 50 and 100 steps; SB3's timesteps are 2x


def test_an_evaluation_at_an_episode_s_end_keeps_both_tables_and_names_its_run(tmp_path, capsys):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    main(
        [
            "train",
            "--algo",
            "mqf",
            "--env",
            "LandmarkCapture-2A2L-v0",
            "-n",
            "200",
            "-f",
            str(tmp_path),
            "--seed",
            "0",
            "--eval-freq",
            "100",
            "--eval-episodes",
            "1",
            "--verbose",
            "1",
            "--no-progress",
            "-tb",
            "--log-interval",
            "1",
            *TINY,
        ]
    )
    out = capsys.readouterr().out
    assert "mqf LandmarkCapture-2A2L-v0 seed 0: eval at 100 env steps: team reward" in out
    events = next((tmp_path / "mqf" / "LandmarkCapture-2A2L-v0_1" / "tb").rglob("events.out.tfevents.*"))
    accumulator = EventAccumulator(str(events))
    accumulator.Reload()
    tags = accumulator.Tags()["scalars"]
    evaluation = next(tag for tag in tags if tag.startswith("eval/"))
    assert [e.step for e in accumulator.Scalars(evaluation)] == [100, 200]
    assert [e.step for e in accumulator.Scalars("rollout/ep_rew_mean")] == [50, 100, 150, 200]
