"""The paper's six scenarios as PettingZoo parallel environments, by id."""

from sb3_mqf.envs.registry import ENV_IDS, make_env
from sb3_mqf.envs.vec_env import make_vec_env

__all__ = ["ENV_IDS", "make_env", "make_vec_env"]
