"""The paper's six scenarios as PettingZoo parallel environments, by id, and their VecEnv layouts."""

from sb3_mqf.envs.env_util import make_vec_env
from sb3_mqf.envs.registry import ENV_IDS, make_env

__all__ = ["ENV_IDS", "make_env", "make_vec_env"]
