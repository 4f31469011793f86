"""experiments/landmark_cover.py: the last-step cover of landmark runs, checked against the env."""

from __future__ import annotations

from pathlib import Path

import landmark_cover
import numpy as np

from sb3_mqf.envs import make_env
from sb3_mqf.zoo.cli import main
from sb3_mqf.zoo.evaluate import evaluate_run


def test_distances_from_observations_are_the_worlds():
    env = make_env("LandmarkCapture-5A5L-v0")
    observations, _ = env.reset(seed=3)
    for _ in range(7):
        observations, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    obs = np.stack([observations[a] for a in env.possible_agents])
    np.testing.assert_allclose(
        landmark_cover.last_step_distances(obs), env.scenario.distances(env.world), atol=1e-5
    )


def test_cover_replays_the_final_evaluation(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    tiny = ["learning_starts:50", "buffer_size:2000", "batch_size:32"]
    tiny += ["policy_kwargs:dict(net_arch=[16], n_action_samples=32)"]
    argv = ["train", "--algo", "iqf", "--env", "LandmarkCapture-2A2L-v0", "-n", "150", "--verbose", "0"]
    assert main([*argv, "--eval-freq", "1000", "--hyperparams", *tiny]) == 0
    run = Path("logs/iqf/LandmarkCapture-2A2L-v0_1")
    row = landmark_cover.cover(run, episodes=12, seed=1000, copies=3)
    final = evaluate_run(run, n_episodes=12, n_envs=3, seed=1000)
    assert row["success"] == final["success"]["mean"]
    assert 2 * row["success"] <= row["covered 0.10"] <= row["covered 0.15"] <= 2
    assert 0 <= row["shared"] <= 1
