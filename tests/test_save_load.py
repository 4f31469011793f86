"""Every algorithm: ``save`` then ``load`` gives the same networks, settings and greedy actions,
with or without an env, and the loaded model keeps training."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from algorithms import CASE_IDS, CASES

from sb3_mqf import MADDPG


def _optimizers(model):
    if isinstance(model, MADDPG):
        return [model.policy.actor_optimizer, model.policy.critic_optimizer]
    if hasattr(model, "actor"):  # SB3's DDPG
        return [model.actor.optimizer, model.critic.optimizer]
    return [model.policy.optimizer]


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_save_load_round_trip(tmp_path, case):
    env = case.make_env()
    model = case.make_model(env)
    model.learn(60 * env.num_envs)
    obs = env.reset()
    before, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / case.name)

    loaded = case.cls.load(tmp_path / case.name, env=env)
    detached = case.cls.load(tmp_path / case.name)  # no env: acting needs the policy only
    for other in (loaded, detached):
        np.testing.assert_array_equal(other.predict(obs, deterministic=True)[0], before)
        saved, restored = model.policy.state_dict(), other.policy.state_dict()
        assert saved.keys() == restored.keys()
        for key, tensor in saved.items():
            assert th.equal(tensor, restored[key]), key
    settings = [m.policy._get_constructor_parameters() for m in (model, loaded)]
    for data in settings:
        data.pop("lr_schedule")  # a bound method of each policy; the rates are compared below
    assert repr(settings[0]) == repr(settings[1])
    for original, restored in zip(_optimizers(model), _optimizers(loaded), strict=True):
        assert [g["lr"] for g in original.param_groups] == [g["lr"] for g in restored.param_groups]
        assert original.state_dict()["state"].keys() == restored.state_dict()["state"].keys()

    updates = loaded._n_updates
    loaded.learn(20 * env.num_envs, reset_num_timesteps=False)
    assert loaded.num_timesteps == model.num_timesteps + 20 * env.num_envs
    assert loaded._n_updates > updates
