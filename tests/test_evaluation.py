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


# -- EvalCallback ----------------------------------------------------------------------

#: No gradient step within these tests' budgets: the model a callback evaluates is the final one.
pytestmark = pytest.mark.filterwarnings("ignore:learning_starts=10000 is not below the budget")
FROZEN = dict(learning_starts=10_000, batch_size=8, policy_kwargs=dict(net_arch=[8], n_action_samples=8))


def test_eval_callback_counts_team_episodes_where_sb3s_counts_agents(tmp_path):
    """The same frozen model: ours logs the team return per team episode, SB3's each agent's half."""
    from stable_baselines3.common.callbacks import EvalCallback as SB3EvalCallback

    from sb3_mqf import MQF
    from sb3_mqf.common.callbacks import EvalCallback

    model = MQF("MlpQFunctional", make_vec_env(TeamQuadraticGame, n_envs=2, seed=0), seed=0, **FROZEN)
    eval_env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=1)
    ours = EvalCallback(
        eval_env,
        n_eval_episodes=4,
        eval_freq=5,
        log_path=str(tmp_path / "ours"),
        best_model_save_path=str(tmp_path / "ours"),
        verbose=0,
    )
    sb3 = SB3EvalCallback(
        eval_env, n_eval_episodes=4, eval_freq=5, log_path=str(tmp_path / "sb3"), verbose=0, warn=False
    )
    model.learn(40, callback=[ours, sb3])  # 10 calls: evaluations after calls 5 and 10
    expected, _ = evaluate_policy(model, eval_env, n_eval_episodes=4, return_episode_rewards=True)
    logged = np.load(tmp_path / "ours" / "evaluations.npz")
    assert logged["timesteps"].tolist() == [20, 40]
    assert logged["results"].shape == (2, 4) and np.allclose(logged["results"], expected)
    assert np.allclose(np.load(tmp_path / "sb3" / "evaluations.npz")["results"], np.asarray(expected)[0] / 2)
    assert ours.best_mean_reward == pytest.approx(np.mean(expected))
    assert (tmp_path / "ours" / "best_model.zip").is_file()


@pytest.mark.parametrize("above_team, steps", [(False, 3 * 4), (True, 400)])
def test_eval_callback_triggers_sb3s_stop_on_a_team_reward_threshold(above_team, steps):
    """A threshold between the team return and an agent's share (team / 2 > team) is not reached."""
    from stable_baselines3.common.callbacks import StopTrainingOnRewardThreshold

    from sb3_mqf import MQF
    from sb3_mqf.common.callbacks import EvalCallback

    model = MQF("MlpQFunctional", make_vec_env(TeamQuadraticGame, n_envs=2, seed=0), seed=0, **FROZEN)
    eval_env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=1)
    team, _ = evaluate_policy(model, eval_env, n_eval_episodes=2)
    assert team < 0
    stop = StopTrainingOnRewardThreshold(reward_threshold=0.75 * team if above_team else team - 1e-6)
    callback = EvalCallback(eval_env, callback_on_new_best=stop, n_eval_episodes=2, eval_freq=3, verbose=0)
    model.learn(400, callback=callback)
    assert model.num_timesteps == steps  # 3 calls of 2 copies x 2 agents: stopped at the first evaluation


def test_eval_callback_logs_success_and_the_scenarios_metrics(tmp_path):
    from stable_baselines3.common.logger import configure

    from sb3_mqf import MQF
    from sb3_mqf.common.callbacks import EvalCallback

    model = MQF("MlpQFunctional", make_vec_env("LandmarkCapture-2A2L-v0", seed=0), seed=0, **FROZEN)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    callback = EvalCallback(
        make_vec_env("LandmarkCapture-2A2L-v0", seed=1),
        n_eval_episodes=2,
        eval_freq=50,
        log_path=str(tmp_path),
        verbose=0,
    )
    model.learn(100, callback=callback)  # 50 env steps of 2 agents: one evaluation
    assert np.load(tmp_path / "evaluations.npz")["successes"].shape == (1, 2)
    columns = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"eval/mean_reward", "eval/mean_ep_length", "eval/success_rate", "eval/success"} <= set(columns)


def test_eval_callback_leaves_a_single_agent_env_to_sb3(tmp_path):
    from sb3_mqf import QF
    from sb3_mqf.common.callbacks import EvalCallback

    model = QF("MlpQFunctional", QuadraticBandit(), seed=0, **FROZEN)
    callback = EvalCallback(
        QuadraticBandit(), n_eval_episodes=3, eval_freq=4, log_path=str(tmp_path), verbose=0
    )
    model.learn(8, callback=callback)
    assert np.load(tmp_path / "evaluations.npz")["results"].shape == (2, 3)


def test_eval_callback_refuses_what_it_cannot_play():
    from sb3_mqf.common.callbacks import EvalCallback

    with pytest.raises(ValueError, match=r"render=True\) is not supported on the multi-agent layouts"):
        EvalCallback(make_vec_env(TeamQuadraticGame), render=True)
    with pytest.raises(TypeError, match=r"EvalCallback plays a VecEnv; .*layout=model.layout"):
        EvalCallback(TeamQuadraticGame())
