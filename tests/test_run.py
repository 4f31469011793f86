"""Every algorithm runs as an SB3 algorithm: ``"MlpPolicy"`` as its alias table and package name it,
one network per agent by default, timestep counting, callbacks, progress bar, team episode
statistics and the logger's training keys."""

from __future__ import annotations

import importlib
import inspect

import pytest
from algorithms import CASE_IDS, CASES, LANDMARKS
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure

from sb3_mqf import FACMAC, IDDPG, IQF, MADDPG, MATD3, MQF
from sb3_mqf.ddpg import DDPGPolicy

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


@pytest.mark.parametrize("cls", [IQF, MQF, IDDPG, MADDPG, MATD3, FACMAC])
def test_one_network_per_agent_by_default(cls):
    assert inspect.signature(cls).parameters["share_parameters"].default is False


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_mlp_policy_is_the_alias_tables_and_the_package_exports_it(case):
    model = case.make_model(case.make_env(n_envs=1))
    if case.cls is IDDPG and model.share_parameters:
        assert type(model.policy) is DDPGPolicy  # share_parameters=True: SB3's DDPG as is
    else:
        assert type(model.policy) is case.cls.policy_aliases["MlpPolicy"]
    package = importlib.import_module(case.cls.__module__.rpartition(".")[0])
    assert set(case.cls.policy_aliases) <= set(package.__all__)
    assert set(case.cls.policy_aliases.values()) <= {getattr(package, name) for name in package.__all__}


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
