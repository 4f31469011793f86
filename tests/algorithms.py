"""Every algorithm of the package in a small configuration, for the tests that run them all alike."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from mpe2 import simple_spread_v3

from sb3_mqf import CDDPG, CQF, FACMAC, IDDPG, IQF, MADDPG, MATD3, MQF, QF
from sb3_mqf.envs import make_vec_env

LANDMARKS = "LandmarkCapture-2A2L-v0"


def spread():
    """mpe2's simple_spread with two agents: any PettingZoo ParallelEnv works as a factory."""
    return simple_spread_v3.parallel_env(N=2, continuous_actions=True, max_cycles=25)


@dataclass(frozen=True)
class Case:
    """One algorithm on one env.

    :param name: test id
    :param cls: algorithm class
    :param env: env id or ParallelEnv factory
    :param layout: the layout ``cls`` runs on (``None``: a gymnasium id)
    :param kwargs: constructor arguments besides the small defaults
    :param episode_length: steps per episode of ``env``
    """

    name: str
    cls: type
    env: Any
    layout: str | None
    kwargs: dict[str, Any] = field(default_factory=dict)
    episode_length: int = 50

    def make_env(self, n_envs: int = 2) -> Any:
        return make_vec_env(self.env, n_envs=n_envs, layout=self.layout or "agents", seed=0)

    def make_model(self, env: Any) -> Any:
        kwargs = dict(learning_starts=40, batch_size=16, seed=0, policy_kwargs=dict(net_arch=[16]))
        if issubclass(self.cls, (IDDPG, CDDPG, MADDPG)):
            kwargs["train_freq"] = 1
        else:
            kwargs["policy_kwargs"]["n_action_samples"] = 64
        for key, value in self.kwargs.items():
            kwargs[key] = {**kwargs[key], **value} if key == "policy_kwargs" else value
        return self.cls("MlpPolicy", env, **kwargs)


CASES = [
    Case(
        "qf",
        QF,
        "Pendulum-v1",
        None,
        dict(policy_kwargs=dict(n_critics=2, basis="legendre", rank=3)),
        episode_length=200,
    ),
    Case("iqf", IQF, LANDMARKS, "agents"),  # one coefficient network per agent
    Case("cqf", CQF, LANDMARKS, "central"),
    Case("mqf", MQF, LANDMARKS, "agents"),
    Case(
        "mqf_qmix_twin_shared",
        MQF,
        LANDMARKS,
        "agents",
        dict(
            mixer="qmix",
            share_parameters=True,
            agent_id=True,
            policy_kwargs=dict(n_critics=2, basis="fourier"),
        ),
    ),
    Case("mqf_spread", MQF, spread, "agents", episode_length=25),
    Case("iddpg", IDDPG, LANDMARKS, "agents"),  # one actor and critic per agent
    Case("iddpg_shared", IDDPG, LANDMARKS, "agents", dict(share_parameters=True)),
    Case("cddpg", CDDPG, LANDMARKS, "central"),
    Case("maddpg", MADDPG, LANDMARKS, "agents"),
    Case(
        "maddpg_team_shared",
        MADDPG,
        LANDMARKS,
        "agents",
        dict(reward="team", share_parameters=True, agent_id=True, noise_type="ornstein-uhlenbeck"),
    ),
    Case("matd3", MATD3, LANDMARKS, "agents"),  # twin critics per agent, delayed actors
    Case("matd3_team_shared", MATD3, LANDMARKS, "agents", dict(reward="team", share_parameters=True)),
    Case("facmac", FACMAC, LANDMARKS, "agents"),  # per-agent critics, QMIX mixer, state statistics
    Case(
        "facmac_vdn_shared",
        FACMAC,
        LANDMARKS,
        "agents",
        dict(mixer="vdn", share_parameters=True, agent_id=True, noise_type="ornstein-uhlenbeck"),
    ),
]

CASE_IDS = [case.name for case in CASES]
