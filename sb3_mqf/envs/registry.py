"""Registry of the paper's six scenarios by environment id.

``make_env(env_id, **kwargs)`` builds the PettingZoo ``ParallelEnv`` of an
id. The scenario modules are imported on first use, so importing this
registry costs neither torch nor Box2D nor pygame.
"""

from __future__ import annotations

import importlib
from typing import Any

from pettingzoo import ParallelEnv

__all__ = ["ENV_IDS", "make_env"]

#: id -> (module, factory function) of each scenario.
_FACTORIES: dict[str, tuple[str, str]] = {
    "LandmarkCapture-2A2L-v0": ("sb3_mqf.envs.landmark_capture", "landmark_capture_2a2l"),
    "LandmarkCapture-5A5L-v0": ("sb3_mqf.envs.landmark_capture", "landmark_capture_5a5l"),
    "PredatorPrey-SPP-v0": ("sb3_mqf.envs.predator_prey", "predator_prey_spp"),
    "PredatorPrey-ICPP-v0": ("sb3_mqf.envs.predator_prey", "predator_prey_icpp"),
    "MultiWalkerLegs-2A1W-v0": ("sb3_mqf.envs.multiwalker_legs", "multiwalker_legs_2a1w"),
    "MultiWalkerLegs-4A2W-v0": ("sb3_mqf.envs.multiwalker_legs", "multiwalker_legs_4a2w"),
}

#: The six scenario ids, in the paper's order.
ENV_IDS: tuple[str, ...] = tuple(_FACTORIES)


def make_env(env_id: str, **kwargs: Any) -> ParallelEnv:
    """Build the PettingZoo parallel environment registered as ``env_id``.

    :param env_id: one of :data:`ENV_IDS`.
    :param kwargs: passed to the scenario's constructor (for example
        ``render_mode="rgb_array"``, ``max_cycles``, ``success_radius`` for
        landmark capturing, ``view_radius`` for predator-prey,
        ``terrain_length`` for the walker legs).
    :raises ValueError: if ``env_id`` is not registered; the message lists
        the known ids.
    """
    try:
        module_name, factory_name = _FACTORIES[env_id]
    except (KeyError, TypeError):
        raise ValueError(f"unknown env id {env_id!r}; known ids: {', '.join(ENV_IDS)}") from None
    factory = getattr(importlib.import_module(module_name), factory_name)
    return factory(**kwargs)
