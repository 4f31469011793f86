"""Tiny problems with known optima for learning tests."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv


class QuadraticBandit(gym.Env):
    """One-step continuous bandit: reward ``-||a - a*||^2``, optimum ``a*``.

    The observation is a constant, so the greedy action of a learned ``Q`` is the
    learned optimum. ``low``/``high`` allow asymmetric boxes.
    """

    def __init__(self, optimum=(0.5, -0.3), low=-1.0, high=1.0):
        self.optimum = np.asarray(optimum, dtype=np.float32)
        self.observation_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.action_space = spaces.Box(low, high, (len(self.optimum),), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        reward = -float(np.sum((np.asarray(action) - self.optimum) ** 2))
        return np.zeros(1, np.float32), reward, True, False, {}


class TeamQuadraticGame(ParallelEnv):
    """One-step cooperative game: team reward ``-sum_i ||a_i - a*_i||^2``, optimum ``a*``.

    Every agent receives the same share ``team / n_agents`` of the team reward, so
    no agent's own reward tells it which part of the team reward it controls: the
    agents must learn from the team reward alone (the setting MQF is made for).
    """

    metadata = {"name": "team_quadratic_v0", "render_modes": []}

    def __init__(self, optima=((0.6, -0.4), (-0.5, 0.3))):
        self.optima = np.asarray(optima, dtype=np.float32)
        self.possible_agents = [f"agent_{i}" for i in range(len(self.optima))]
        self.agents = []
        self.render_mode = None
        self._obs_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (self.optima.shape[1],), np.float32)

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def reset(self, seed=None, options=None):
        self.agents = list(self.possible_agents)
        return {a: np.zeros(2, np.float32) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        joint = np.stack([np.asarray(actions[a], np.float32) for a in self.possible_agents])
        team = -float(np.sum((joint - self.optima) ** 2))
        share = team / len(self.agents)
        obs = {a: np.zeros(2, np.float32) for a in self.agents}
        rewards = {a: share for a in self.agents}
        terminations = {a: True for a in self.agents}
        truncations = {a: False for a in self.agents}
        infos = {a: {} for a in self.agents}
        self.agents = []
        return obs, rewards, terminations, truncations, infos
