"""PettingZoo ``ParallelEnv`` -> Stable-Baselines3 ``VecEnv``, in one of two layouts.

One multi-agent environment with homogeneous ``Box`` spaces becomes an SB3
``VecEnv`` laid out as the algorithm needs it:

``"agents"`` (IQF, MQF, IDDPG, MADDPG): :class:`MultiAgentVecEnv`, one index
    per agent per copy, copy-major (:mod:`~sb3_mqf.common.vec_env.agents`);
``"central"`` (CQF, CDDPG): :class:`CentralVecEnv`, one index per copy, the
    agents joined into one (:mod:`~sb3_mqf.common.vec_env.central`).

Both report each copy's team episode in ``info["episode"]`` in the same keys
(:mod:`~sb3_mqf.common.vec_env.parallel_env`). ``sb3_mqf.envs.make_vec_env``
builds either layout from a scenario id or an env factory.
"""

from sb3_mqf.common.vec_env.agents import MultiAgentVecEnv, make_agents_vec_env
from sb3_mqf.common.vec_env.central import CentralEnv, CentralVecEnv, make_central_vec_env
from sb3_mqf.common.vec_env.parallel_env import check_parallel_env

#: The layout names, as ``make_vec_env(layout=...)`` and the algorithms spell them.
LAYOUTS = (MultiAgentVecEnv.layout, CentralVecEnv.layout)

__all__ = [
    "LAYOUTS",
    "CentralEnv",
    "CentralVecEnv",
    "MultiAgentVecEnv",
    "check_parallel_env",
    "make_agents_vec_env",
    "make_central_vec_env",
]
