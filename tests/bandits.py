"""Tiny problems with known optima for learning tests."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces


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
