"""Every algorithm runs as an SB3 algorithm: ``"MlpPolicy"``, timestep counting, callbacks,
progress bar, team episode statistics and the logger's training keys."""

from __future__ import annotations

import pytest
from algorithms import CASE_IDS, CASES, LANDMARKS
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure

from sb3_mqf import MADDPG

#: Keys each family writes at every update, besides SB3's own.
TRAIN_KEYS = {
    "qf": {"train/loss", "train/q_mean", "rollout/exploration_rate"},
    "ddpg": {"train/actor_loss", "train/critic_loss", "train/learning_rate", "train/critic_learning_rate"},
}


class CountSteps(BaseCallback):
    def __init__(self):
        super().__init__()
        self.calls = 0

    def _on_step(self) -> bool:
        self.calls += 1
        return True


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_learn_counts_logs_and_reports_team_episodes(tmp_path, case):
    env = case.make_env(n_envs=2)
    model = case.make_model(env)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    counter = CountSteps()
    episodes_per_copy = 2
    env_steps = episodes_per_copy * case.episode_length  # per copy
    model.learn(env_steps * env.num_envs, callback=counter, progress_bar=True, log_interval=1)

    # SB3 counts one timestep per VecEnv index; callbacks run once per VecEnv step.
    assert model.num_timesteps == env_steps * env.num_envs
    assert counter.calls == env_steps
    assert model._n_updates > 0

    # One episode record per copy and episode (not per agent), holding the team return.
    records = list(model.ep_info_buffer)
    assert len(records) == 2 * episodes_per_copy
    assert all(record["l"] == case.episode_length for record in records)
    if case.env == LANDMARKS:
        assert all("success" in record for record in records)

    family = "ddpg" if case.cls is MADDPG or hasattr(model, "actor") else "qf"
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    assert TRAIN_KEYS[family] <= set(header), sorted(set(TRAIN_KEYS[family]) - set(header))
    assert "rollout/ep_rew_mean" in header
