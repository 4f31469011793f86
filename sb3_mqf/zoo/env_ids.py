"""What ``--env`` may name: a shipped scenario, a gymnasium id, or any PettingZoo env as ``module:callable``.

Multi-agent algorithms run the six scenarios of :data:`~sb3_mqf.envs.registry.ENV_IDS`
and any PettingZoo ``ParallelEnv`` whose agents share one ``Box`` observation
space and one ``Box`` action space, named as ``module:callable`` (for example
``mpe2.simple_spread_v3:parallel_env``; ``--env-kwargs`` are its keyword
arguments). The module is imported when the id is checked, and every way the
id can be wrong (no such module, no such attribute, not callable, does not
return a ``ParallelEnv``, spaces the layouts cannot hold) is one line of
:class:`ZooError`. QF, single-agent, runs registered gymnasium ids.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from sb3_mqf.zoo.errors import ZooError, did_you_mean, one_line

__all__ = [
    "TRUSTED_PACKAGES",
    "check_env_id",
    "check_run_env",
    "checked_factory",
    "is_factory_id",
    "load_env_factory",
]

#: Packages whose env factories a run folder may name without ``--trust-env``.
TRUSTED_PACKAGES = ("pettingzoo", "mpe2", "sb3_mqf")

_EXAMPLE = "e.g. mpe2.simple_spread_v3:parallel_env"


def is_factory_id(env_id: str) -> bool:
    """``module:callable`` (a PettingZoo env factory), not a registered id."""
    return ":" in env_id


def check_run_env(env_id: str, run_dir: Any, trusted: bool) -> None:
    """A run folder is data: refuse to import an env factory its ``config.yml`` names from a package
    outside :data:`TRUSTED_PACKAGES` (``subprocess:run`` would run a command), unless ``trusted``.

    :raises ZooError: naming the factory, the folder and the flag
    """
    package = env_id.partition(":")[0].split(".")[0]
    if is_factory_id(env_id) and not trusted and package not in TRUSTED_PACKAGES:
        raise ZooError(
            f"{run_dir}: its config.yml names the env factory {env_id!r}, and importing {package!r} runs "
            "that package's code; pass --trust-env if you trust this run folder"
        )


def load_env_factory(env_id: str) -> Callable[..., Any]:
    """Import ``module`` and return its ``callable`` (a dotted attribute path is followed).

    :raises ZooError: malformed id, no such module, an import that fails, no such attribute, not callable
    """
    module_name, _, attr = env_id.partition(":")
    if not module_name or not attr or ":" in attr:
        raise ZooError(f"--env {env_id!r}: expected module:callable, {_EXAMPLE}")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        missing = exc.name or module_name
        where = (
            ""
            if module_name == missing or module_name.startswith(f"{missing}.")
            else f"importing {module_name}: "
        )
        raise ZooError(
            f"--env {env_id!r}: {where}no module named {missing!r} (is its package installed?)"
        ) from None
    except Exception as exc:  # the module's own code failed
        raise ZooError(f"--env {env_id!r}: importing {module_name} failed: {one_line(exc)}") from None
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ZooError(f"--env {env_id!r}: module {module_name} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ZooError(
            f"--env {env_id!r}: {module_name}.{attr} is a {type(obj).__name__}, not callable; "
            f"name a function that returns a PettingZoo ParallelEnv, {_EXAMPLE}"
        )
    return obj


def checked_factory(env_id: str) -> Callable[..., Any]:
    """The factory of ``env_id``, wrapped so that what it returns (or raises) is one line of :class:`ZooError`."""
    from pettingzoo.utils.env import ParallelEnv

    factory = load_env_factory(env_id)

    def make(**kwargs: Any) -> Any:
        try:
            env = factory(**kwargs)
        except Exception as exc:  # the env's own constructor refused its kwargs
            raise ZooError(f"cannot build {env_id!r} with env_kwargs {kwargs}: {one_line(exc)}") from None
        if not isinstance(env, ParallelEnv):
            raise ZooError(
                f"--env {env_id!r} returned a {type(env).__name__}, not a PettingZoo ParallelEnv "
                "(PettingZoo modules have parallel_env next to env)"
            )
        return env

    make.__name__ = env_id
    return make


def check_env_id(env_id: str, layout: str, algo: str) -> None:
    """Refuse env ids the algorithm cannot run, listing the valid ones (``module:callable`` is imported).

    Multi-agent algorithms run the six scenarios and PettingZoo factories;
    QF runs registered gymnasium ids (it is single-agent).
    """
    import gymnasium as gym

    from sb3_mqf.envs.registry import ENV_IDS

    if layout == "single":
        if env_id in ENV_IDS or is_factory_id(env_id):
            raise ZooError(
                f"{algo} is single-agent and cannot run the multi-agent env {env_id!r}; "
                "use iqf, cqf or mqf, or a gymnasium id such as Pendulum-v1"
            )
        if env_id not in gym.envs.registry:
            raise ZooError(
                f"unknown env id {env_id!r}{did_you_mean(env_id, gym.envs.registry)}; {algo} runs "
                "registered gymnasium ids, e.g. Pendulum-v1"
            )
    elif is_factory_id(env_id):
        load_env_factory(env_id)
    elif env_id not in ENV_IDS:
        raise ZooError(
            f"unknown env id {env_id!r}{did_you_mean(env_id, ENV_IDS)}; valid env ids for {algo}: "
            f"{', '.join(ENV_IDS)}, "
            f"or a PettingZoo env as module:callable ({_EXAMPLE})"
        )
