"""Policy of IDDPG and CDDPG: SB3's TD3/DDPG policy with a separate actor activation."""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.td3.policies import Actor, TD3Policy
from torch import nn


class DDPGPolicy(TD3Policy):
    """SB3's TD3/DDPG policy whose actor may use another hidden activation than the critic.

    The paper's DDPG baselines use tanh in the actor and ReLU in the critic; SB3's
    ``TD3Policy`` has one ``activation_fn`` for both. Everything else is SB3's.

    :param actor_activation_fn: hidden activation of the actor; ``None`` uses
        ``activation_fn`` (SB3's behaviour). Takes the rest of ``TD3Policy``'s arguments.
    """

    def __init__(self, *args: Any, actor_activation_fn: type[nn.Module] | None = None, **kwargs: Any):
        # Read by make_actor, which TD3Policy.__init__ calls.
        self.actor_activation_fn = actor_activation_fn
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> Actor:
        actor_kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        if self.actor_activation_fn is not None:
            actor_kwargs["activation_fn"] = self.actor_activation_fn
        return Actor(**actor_kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["actor_activation_fn"] = self.actor_activation_fn
        return data


MlpPolicy = DDPGPolicy
