"""``predict`` on a raw PettingZoo env: a dict of agent observations in, a dict of actions out."""

from __future__ import annotations

import numpy as np
import pytest
from mpe2 import simple_spread_v3

from sb3_mqf import CQF, MADDPG, MQF
from sb3_mqf.envs import make_vec_env


def spread():
    return simple_spread_v3.parallel_env(N=2, continuous_actions=True, max_cycles=25)


@pytest.mark.parametrize("cls", [MQF, MADDPG])
@pytest.mark.parametrize("deterministic", [True, False])
def test_a_dict_of_agent_observations_gets_a_dict_of_actions(cls, deterministic):
    model = cls("MlpPolicy", make_vec_env(spread, seed=0), policy_kwargs=dict(net_arch=[8]), seed=0)
    raw = spread()
    obs, _ = raw.reset(seed=0)
    actions, _ = model.predict(obs, deterministic=deterministic)
    assert list(actions) == raw.agents
    for agent, action in actions.items():
        assert raw.action_space(agent).contains(action.astype(np.float32))
    if deterministic:  # the same actions as the layout's rows, in the dict's order
        rows, _ = model.predict(np.stack([obs[a] for a in raw.agents]), deterministic=True)
        np.testing.assert_array_equal(np.stack(list(actions.values())), rows)
    raw.step(actions)  # what a PettingZoo loop does with them


def test_a_dict_that_is_not_one_observation_per_agent_is_one_line():
    model = MQF("MlpPolicy", make_vec_env(spread, seed=0), policy_kwargs=dict(net_arch=[8]), seed=0)
    obs, _ = spread().reset(seed=0)
    with pytest.raises(
        ValueError,
        match=r"a dict of 1 agents' observations \['agent_0'\]; this policy takes the observations of its 2 agents",
    ):
        model.predict({"agent_0": obs["agent_0"]})
    central = CQF(
        "MlpPolicy", make_vec_env(spread, layout="central", seed=0), policy_kwargs=dict(net_arch=[8])
    )
    with pytest.raises(ValueError, match=r"takes one joint observation: np\.concatenate"):
        central.predict(obs)
