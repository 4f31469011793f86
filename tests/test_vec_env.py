"""Layouts: index order, truncation flags, seeding, episode statistics, central layout, errors."""

from __future__ import annotations

import csv
import functools

import gymnasium as gym
import numpy as np
import pytest
import supersuit as ss
from gymnasium import spaces
from mpe2 import simple_spread_v3
from pettingzoo.sisl import pursuit_v6
from pettingzoo.utils.env import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper
from stable_baselines3 import DDPG
from stable_baselines3.common.monitor import get_monitor_files
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from sb3_mqf.common.vec_env import CentralVecEnv, MultiAgentVecEnv
from sb3_mqf.common.vec_env.parallel_env import continuous_action_hint
from sb3_mqf.envs import make_vec_env


class CounterEnv(ParallelEnv):
    """Tiny deterministic ParallelEnv for exact checks.

    Observation of agent ``i`` at step ``t``: ``[i, t, u]`` with ``u`` drawn at
    reset from the env's generator, which ``__init__`` seeds with 0, so clones
    replay the same ``u`` unless they are reseeded. Reward of agent ``i``:
    ``(i + 1) * action[0]``. The episode is truncated at ``max_cycles``, or
    terminated at step ``terminate_at`` (all agents, or only ``agent_0`` when
    ``terminate_first_only``).
    """

    metadata = {"name": "counter_v0", "render_modes": []}

    def __init__(
        self,
        n_agents: int = 3,
        max_cycles: int = 4,
        terminate_at: int | None = None,
        terminate_first_only: bool = False,
        team_return_weight: float | None = None,
        drop_agent_at: int | None = None,
    ):
        self.possible_agents = [f"agent_{i}" for i in range(n_agents)]
        self.agents = []
        self.max_cycles = max_cycles
        self.terminate_at = terminate_at
        self.terminate_first_only = terminate_first_only
        self.drop_agent_at = drop_agent_at
        if team_return_weight is not None:
            self.team_return_weight = team_return_weight
        self.render_mode = None
        self._rng = np.random.default_rng(0)
        self._obs_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def _obs(self):
        return {
            a: np.array([i, self.t, self.u], np.float32)
            for i, a in enumerate(self.possible_agents)
            if a in self.agents
        }

    def reset(self, seed=None, options=None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.t = (options or {}).get("start_t", 0)
        self.u = float(self._rng.uniform())
        self.agents = list(self.possible_agents)
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        rewards = {
            a: (i + 1) * float(actions[a][0]) for i, a in enumerate(self.possible_agents) if a in actions
        }
        term_now = self.terminate_at is not None and self.t >= self.terminate_at
        trunc_now = self.t >= self.max_cycles
        terms = {a: term_now and (not self.terminate_first_only or a == "agent_0") for a in self.agents}
        truncs = {a: trunc_now for a in self.agents}
        obs = self._obs()
        infos = {a: {} for a in self.agents}
        if all(terms[a] or truncs[a] for a in self.agents):
            for a in self.agents:
                infos[a]["episode_metrics"] = {"success": float(term_now), "steps": float(self.t)}
            self.agents = []
        elif self.drop_agent_at is not None and self.t >= self.drop_agent_at:
            self.agents = self.agents[:-1]
        return obs, rewards, terms, truncs, infos


def spread(n_agents: int = 2, max_cycles: int = 5, continuous_actions: bool = True):
    return simple_spread_v3.parallel_env(
        continuous_actions=continuous_actions, N=n_agents, max_cycles=max_cycles
    )


def index_actions(venv, scale: float = 1.0) -> np.ndarray:
    """Actions whose first entry is the VecEnv index (times ``scale``)."""
    actions = np.zeros((venv.num_envs, 2), np.float32)
    actions[:, 0] = scale * np.arange(venv.num_envs)
    return actions


def rollout(venv, n_steps: int, rng_seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Observations and rewards of ``n_steps`` steps under a fixed random action sequence."""
    rng = np.random.default_rng(rng_seed)
    obs_list, rew_list = [venv.reset()], []
    low, high = venv.action_space.low, venv.action_space.high
    for _ in range(n_steps):
        actions = rng.uniform(low, high, size=(venv.num_envs, *venv.action_space.shape)).astype(np.float32)
        obs, rewards, _, _ = venv.step(actions)
        obs_list.append(obs)
        rew_list.append(rewards)
    return np.stack(obs_list), np.stack(rew_list)


# -- agents layout ---------------------------------------------------------


def test_agents_layout_attributes_and_index_order():
    venv = make_vec_env(functools.partial(CounterEnv, n_agents=3), n_envs=2, seed=0)
    assert isinstance(venv, MultiAgentVecEnv) and venv.layout == "agents"
    assert (venv.n_agents, venv.n_copies, venv.num_envs) == (3, 2, 6)
    assert venv.agent_names == ["agent_0", "agent_1", "agent_2"]
    assert venv.team_return_weight == 1.0
    obs = venv.reset()
    # index = copy * n_agents + agent: first obs entry is the agent number ...
    np.testing.assert_array_equal(obs[:, 0], [0, 1, 2, 0, 1, 2])
    # ... and the copy's random draw is shared by its agents, not by other copies.
    u = obs[:, 2].reshape(2, 3)
    assert np.all(u == u[:, :1]) and u[0, 0] != u[1, 0]
    np.testing.assert_array_equal(venv.copy_indices(1), [3, 4, 5])
    # actions are routed by the same index: reward_i = (agent + 1) * action[0]
    _, rewards, dones, _ = venv.step(index_actions(venv))
    np.testing.assert_allclose(rewards, np.array([1, 2, 3, 1, 2, 3]) * np.arange(6))
    assert not dones.any()
    assert venv.get_attr("max_cycles") == [4] * 6
    # reset options reach every copy (SuperSuit's SB3 wrapper drops them)
    venv.set_options({"start_t": 2})
    np.testing.assert_array_equal(venv.reset()[:, 1], [2] * 6)
    venv.set_options([{"start_t": 1}] * 6)
    np.testing.assert_array_equal(venv.reset()[:, 1], [1] * 6)
    with pytest.raises(ValueError, match="same options"):
        venv.set_options([{"start_t": 1}] * 5 + [{}])


def test_truncation_sets_time_limit_flag():
    venv = make_vec_env(functools.partial(CounterEnv, n_agents=2, max_cycles=3), n_envs=2, seed=0)
    venv.reset()
    for _ in range(2):
        _, _, dones, infos = venv.step(index_actions(venv))
        assert not dones.any()
        assert [info["TimeLimit.truncated"] for info in infos] == [False] * 4
    obs, _, dones, infos = venv.step(index_actions(venv))
    assert dones.all()
    assert [info["TimeLimit.truncated"] for info in infos] == [True] * 4
    # SuperSuit keeps the final observation and auto-resets.
    assert infos[0]["terminal_observation"][1] == 3 and np.all(obs[:, 1] == 0)


def test_termination_is_not_flagged_as_truncation():
    env_fn = functools.partial(CounterEnv, n_agents=2, max_cycles=3, terminate_at=3)
    venv = make_vec_env(env_fn, n_envs=1, seed=0)
    venv.reset()
    for _ in range(3):
        _, _, dones, infos = venv.step(index_actions(venv))
    assert dones.all() and [info["TimeLimit.truncated"] for info in infos] == [False, False]
    # one agent terminates while the other hits the time limit: flags are per agent
    env_fn = functools.partial(
        CounterEnv, n_agents=2, max_cycles=2, terminate_at=2, terminate_first_only=True
    )
    venv = make_vec_env(env_fn, n_envs=1, seed=0)
    venv.reset()
    for _ in range(2):
        _, _, dones, infos = venv.step(index_actions(venv))
    assert dones.all() and [info["TimeLimit.truncated"] for info in infos] == [False, True]


def test_episode_statistics_on_first_agent_of_each_copy():
    env_fn = functools.partial(CounterEnv, n_agents=2, max_cycles=3, team_return_weight=0.5)
    venv = make_vec_env(env_fn, n_envs=2, seed=0)
    assert venv.team_return_weight == 0.5
    venv.reset()
    actions = index_actions(venv, scale=0.25)  # rewards (agent + 1) * 0.25 * index
    per_step_team = 0.5 * np.array([1 * 0.0 + 2 * 0.25, 1 * 0.5 + 2 * 0.75])
    for step in range(3):
        _, _, _, infos = venv.step(actions)
        if step < 2:
            assert not any("episode" in info for info in infos)
    assert "episode" not in infos[1] and "episode" not in infos[3]
    for copy in range(2):
        ep = infos[2 * copy]["episode"]
        assert ep["l"] == 3 and ep["r"] == pytest.approx(3 * per_step_team[copy])
        assert ep["t"] >= 0 and ep["success"] == 0.0 and ep["steps"] == 3.0
        assert infos[2 * copy]["is_success"] is False
    # statistics restart with the next episode
    for _ in range(3):
        _, _, _, infos = venv.step(actions)
    assert infos[0]["episode"]["r"] == pytest.approx(3 * per_step_team[0])


def test_copies_differ_even_when_the_env_seeds_itself():
    # CounterEnv seeds its generator in __init__: SuperSuit's clones replay the same episodes ...
    raw = ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(CounterEnv(n_agents=2)), 3, num_cpus=0, base_class="stable_baselines3"
    )
    u_raw = raw.reset()[:, 2]
    assert np.unique(u_raw).size == 1
    # ... ours seeds every copy, with or without a given seed.
    for seed in (None, 4):
        u = make_vec_env(functools.partial(CounterEnv, n_agents=2), n_envs=3, seed=seed).reset()[::2, 2]
        assert np.unique(u).size == 3
    # and on mpe2 the copies' whole trajectories differ
    obs, _ = rollout(make_vec_env(spread, n_envs=2, seed=0), 12)
    assert not np.allclose(obs[:, :2], obs[:, 2:])


def test_same_seed_reproduces_trajectories():
    obs_a, rew_a = rollout(make_vec_env(spread, n_envs=2, seed=11), 12)  # two episodes of 5 and more
    obs_b, rew_b = rollout(make_vec_env(spread, n_envs=2, seed=11), 12)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    obs_c, _ = rollout(make_vec_env(spread, n_envs=2, seed=12), 12)
    assert not np.allclose(obs_a, obs_c)
    # SB3's path: venv.seed(s) then reset() gives what make_vec_env(seed=s) gives; copy c uses seed + c
    venv = make_vec_env(spread, n_envs=2)
    assert venv.seed(11) == [11, 11, 12, 12]
    np.testing.assert_array_equal(rollout(venv, 12)[0], obs_a)
    # copy 1 of seed 11 is copy 0 of seed 12
    np.testing.assert_array_equal(obs_a[0, 2:], obs_c[0, :2])


def test_subproc_copies_match_in_process_copies():
    obs_dummy, _ = rollout(make_vec_env(spread, n_envs=2, seed=3), 7)
    venv = make_vec_env(spread, n_envs=2, seed=3, vec_env_cls=SubprocVecEnv)
    try:
        obs_proc, _ = rollout(venv, 7)
        with pytest.raises(AttributeError, match="worker processes"):
            venv.get_attr("possible_agents")
    finally:
        venv.close()
    np.testing.assert_array_equal(obs_dummy, obs_proc)


def test_monitor_files_and_sb3_logging(tmp_path):
    venv = make_vec_env(spread, n_envs=2, seed=0, monitor_dir=str(tmp_path))
    model = DDPG("MlpPolicy", venv, learning_starts=5, train_freq=5, gradient_steps=1, seed=0, device="cpu")
    model.learn(total_timesteps=10 * venv.num_envs)  # 10 steps per index: 2 episodes per copy
    assert len(model.ep_info_buffer) == 4  # each copy's episode counted once, not once per agent
    assert all(ep["l"] == 5 for ep in model.ep_info_buffer)
    venv.close()
    rows = []
    for path in get_monitor_files(str(tmp_path)):  # SB3's format: a '#{json}' header line, then CSV
        with open(path) as f:
            assert f.readline().startswith("#{")
            rows += list(csv.DictReader(f))
    assert len(rows) == 4 and {int(row["l"]) for row in rows} == {5}
    np.testing.assert_allclose(
        sorted(float(row["r"]) for row in rows), sorted(ep["r"] for ep in model.ep_info_buffer), atol=1e-5
    )


# -- central layout ----------------------------------------------------------


def test_central_layout_matches_agents_layout():
    n_agents, n_envs = 2, 2
    central = make_vec_env(spread, n_envs=n_envs, layout="central", seed=5)
    agents = make_vec_env(spread, n_envs=n_envs, layout="agents", seed=5)
    assert isinstance(central, CentralVecEnv) and central.layout == "central"
    assert (central.n_agents, central.n_copies, central.num_envs) == (n_agents, n_envs, n_envs)
    assert central.agent_names == agents.agent_names == ["agent_0", "agent_1"]
    assert central.get_attr("n_agents") == [n_agents] * n_envs
    assert central.observation_space.shape == (n_agents * agents.observation_space.shape[0],)
    assert central.action_space.shape == (n_agents * 5,)
    np.testing.assert_array_equal(central.action_space.low, np.tile(agents.action_space.low, n_agents))
    np.testing.assert_array_equal(central.action_space.high, np.tile(agents.action_space.high, n_agents))

    np.testing.assert_array_equal(central.reset(), agents.reset().reshape(n_envs, -1))
    rng = np.random.default_rng(0)
    for _ in range(5):
        joint = rng.uniform(0, 1, size=(n_envs, n_agents * 5)).astype(np.float32)
        c_obs, c_rew, c_done, c_infos = central.step(joint)
        a_obs, a_rew, a_done, a_infos = agents.step(joint.reshape(n_envs * n_agents, 5))
        np.testing.assert_allclose(c_rew, a_rew.reshape(n_envs, n_agents).sum(1), rtol=1e-6)
        np.testing.assert_array_equal(c_obs, a_obs.reshape(n_envs, -1))
        np.testing.assert_array_equal(c_done, a_done.reshape(n_envs, n_agents).all(1))
    assert c_done.all() and all(info["TimeLimit.truncated"] for info in c_infos)
    for copy in range(n_envs):
        assert c_infos[copy]["episode"]["r"] == pytest.approx(
            a_infos[copy * n_agents]["episode"]["r"], rel=1e-5
        )
        assert c_infos[copy]["episode"]["l"] == a_infos[copy * n_agents]["episode"]["l"] == 5


def test_central_layout_team_reward_termination_and_metrics():
    env_fn = functools.partial(CounterEnv, n_agents=2, max_cycles=5, terminate_at=2, team_return_weight=2.0)
    venv = make_vec_env(env_fn, n_envs=1, layout="central", seed=0)
    assert venv.team_return_weight == 2.0
    obs = venv.reset()
    np.testing.assert_array_equal(obs[0, [0, 3]], [0, 1])  # agents concatenated in order
    joint = np.array([[0.5, 0.0, 0.25, 0.0]], np.float32)  # agent_0 acts 0.5, agent_1 acts 0.25
    _, rew, done, _ = venv.step(joint)
    assert rew[0] == pytest.approx(1 * 0.5 + 2 * 0.25) and not done[0]  # learners get the plain sum
    _, _, done, infos = venv.step(joint)
    assert infos[0]["episode"]["r"] == pytest.approx(2.0 * 2 * (1 * 0.5 + 2 * 0.25))  # reported: weighted
    assert done[0] and infos[0]["TimeLimit.truncated"] is False
    assert infos[0]["episode"]["success"] == 1.0 and infos[0]["is_success"] is True
    assert infos[0]["episode"]["l"] == 2 and infos[0]["episode_metrics"] == {"success": 1.0, "steps": 2.0}


# -- constructor and errors ------------------------------------------------


class MixedSpacesEnv(CounterEnv):
    def __init__(self, which: str):
        super().__init__(n_agents=2)
        self.which = which

    def observation_space(self, agent):
        if self.which == "obs" and agent == "agent_1":
            return spaces.Box(-np.inf, np.inf, (4,), np.float32)
        return super().observation_space(agent)

    def action_space(self, agent):
        if self.which == "act" and agent == "agent_1":
            return spaces.Box(-2.0, 2.0, (2,), np.float32)
        return super().action_space(agent)


@pytest.mark.parametrize("layout", ["agents", "central"])
def test_bad_inputs_raise_clear_errors(layout):
    with pytest.raises(ValueError, match=r"agent 'agent_1' has observation space Box\(-inf, inf, \(4,\)"):
        make_vec_env(lambda: MixedSpacesEnv("obs"), layout=layout)
    with pytest.raises(ValueError, match=r"agent 'agent_1' has action space Box\(-2\.0, 2\.0"):
        make_vec_env(lambda: MixedSpacesEnv("act"), layout=layout)
    with pytest.raises(
        ValueError, match=r"agent 'agent_0' has action space Discrete\(5\).*continuous_actions=True"
    ):
        make_vec_env(functools.partial(spread, continuous_actions=False), layout=layout)
    # pursuit has no continuous switch: no argument is suggested for it
    with pytest.raises(
        ValueError,
        match=r"Discrete\(5\) \(Discrete\); the multi-agent layouts need a continuous Box action space$",
    ):
        make_vec_env(lambda: pursuit_v6.parallel_env(), layout=layout)
    venv = make_vec_env(functools.partial(CounterEnv, n_agents=3, drop_agent_at=1), layout=layout)
    venv.reset()
    with pytest.raises(ValueError, match=r"agents \['agent_2'\] are not active.*black_death_v3"):
        venv.step(np.zeros((venv.num_envs, *venv.action_space.shape), np.float32))


def test_constructor_errors_and_gymnasium_ids():
    with pytest.raises(ValueError, match="unknown layout 'joint'.*'agents', 'central'"):
        make_vec_env(spread, layout="joint")
    with pytest.raises(ValueError, match="unknown env id 'NoSuchEnv-v0'"):
        make_vec_env("NoSuchEnv-v0")
    with pytest.raises(ValueError, match="vec_env_cls"):
        make_vec_env(spread, vec_env_cls=dict)
    with pytest.raises(TypeError, match="factory returning a ParallelEnv"):
        make_vec_env(spread())
    venv = make_vec_env("Pendulum-v1", n_envs=2, seed=0)
    assert isinstance(venv, DummyVecEnv) and venv.num_envs == 2
    assert isinstance(venv.envs[0].unwrapped, gym.Env)
    # env_kwargs go to the factory, as SB3 passes them
    venv = make_vec_env(CounterEnv, env_kwargs={"n_agents": 4}, seed=0)
    assert venv.n_agents == 4


def test_monitor_files_with_scenario_metrics(tmp_path):
    venv = make_vec_env("LandmarkCapture-2A2L-v0", n_envs=2, seed=0, monitor_dir=str(tmp_path))
    venv.reset()
    episodes = []
    for _ in range(50):
        _, _, _, infos = venv.step(np.zeros((venv.num_envs, 2), np.float32))
        episodes += [info["episode"] for info in infos if "episode" in info]
    venv.close()
    assert len(episodes) == 2 and all("success" in ep for ep in episodes)
    rows = []
    for path in get_monitor_files(str(tmp_path)):
        with open(path) as f:
            f.readline()
            rows += list(csv.DictReader(f))
    assert len(rows) == 2 and set(rows[0]) == {"r", "l", "t"}


class _PoisonAt(BaseParallelWrapper):
    """Returns a NaN observation (or an infinite reward) for the second agent at its third step."""

    def __init__(self, env, field):
        super().__init__(env)
        self.field, self.steps = field, 0

    def reset(self, seed=None, options=None):
        self.steps = 0
        return self.env.reset(seed=seed, options=options)

    def step(self, actions):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        self.steps += 1
        if self.steps == 3:
            agent = self.possible_agents[1]
            if self.field == "observation":
                obs = {**obs, agent: np.full_like(obs[agent], np.nan)}
            else:
                rewards = {**rewards, agent: float("inf")}
        return obs, rewards, terms, truncs, infos


@pytest.mark.parametrize("layout", ["agents", "central"])
@pytest.mark.parametrize("field", ["observation", "reward"])
def test_non_finite_observations_and_rewards_stop_with_one_line(layout, field):
    from sb3_mqf.envs import make_env

    env = make_vec_env(lambda: _PoisonAt(make_env("LandmarkCapture-2A2L-v0"), field), layout=layout, seed=0)
    env.reset()
    actions = np.zeros((env.num_envs, *env.action_space.shape), dtype=np.float32)
    for _ in range(2):
        env.step(actions)
    with pytest.raises(
        ValueError, match=rf"non-finite {field} for agent 'agent_1' at step 3 of the episode"
    ) as err:
        env.step(actions)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("module", "hint"),
    [
        ("mpe2.simple_spread.simple_spread", " (mpe2 envs take `continuous_actions=True`)"),
        (
            "pettingzoo.butterfly.pistonball.pistonball",
            " (pettingzoo.butterfly.pistonball envs take `continuous=True`)",
        ),
        ("pettingzoo.sisl.pursuit.pursuit", ""),
    ],
)
def test_the_continuous_action_hint_names_each_family_s_argument(module, hint):
    raw = type("RawEnv", (), {"__module__": module})()
    assert continuous_action_hint(raw) == hint
