import numpy as np
import pytest
from bandits import QuadraticBandit, TeamQuadraticGame
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy as sb3_evaluate_policy

from sb3_mqf.common.evaluation import evaluate_policy
from sb3_mqf.envs import make_vec_env


class ZeroPolicy:
    """Acts 0 everywhere: on TeamQuadraticGame the team return is ``-sum(optima**2)``, each agent's half of it."""

    def __init__(self, action_dim):
        self.action_dim = action_dim

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), self.action_dim), np.float32), None


TEAM_RETURN = -float(np.sum(TeamQuadraticGame().optima ** 2))


@pytest.mark.parametrize("layout", ["agents", "central"])
def test_team_episodes_are_counted_once_per_copy(layout):
    env = make_vec_env(TeamQuadraticGame, n_envs=3, layout=layout, seed=0)
    policy = ZeroPolicy(env.action_space.shape[0])
    returns, lengths = evaluate_policy(policy, env, n_eval_episodes=7, return_episode_rewards=True)
    assert len(returns) == 7 and lengths == [1] * 7
    assert np.allclose(returns, TEAM_RETURN)
    assert evaluate_policy(policy, env, n_eval_episodes=4) == pytest.approx((TEAM_RETURN, 0.0))


def test_sb3_evaluate_policy_counts_agents_where_ours_counts_teams():
    """The reason the function exists: on the agents layout SB3's counts each agent's own share."""
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    returns, _ = sb3_evaluate_policy(
        ZeroPolicy(2), env, n_eval_episodes=4, return_episode_rewards=True, warn=False
    )
    assert np.allclose(returns, TEAM_RETURN / 2)


def test_a_single_agent_env_is_left_to_sb3():
    env = sb3_make_vec_env(QuadraticBandit, n_envs=2, seed=0)
    returns, _ = evaluate_policy(ZeroPolicy(2), env, n_eval_episodes=3, return_episode_rewards=True)
    assert np.allclose(returns, -float(np.sum(QuadraticBandit().optimum ** 2)))


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="n_eval_episodes must be >= 1, got 0"):
        evaluate_policy(ZeroPolicy(2), make_vec_env(TeamQuadraticGame), n_eval_episodes=0)
    with pytest.raises(TypeError, match="plays a VecEnv; build one of"):
        evaluate_policy(ZeroPolicy(2), TeamQuadraticGame())
