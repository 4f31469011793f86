"""Hyperparameters as rl-baselines3-zoo reads them: YAML entries, overrides, key checks, units.

``zoo_configs/<algo>.yml`` maps env ids to entries with rl-zoo's keys
(``n_timesteps``, ``policy``, ``policy_kwargs`` as a string, ``n_envs``,
``noise_type``, ``noise_std``, ``env_kwargs``, ``learning_rate: lin_1e-3``, ...)
plus any constructor argument of the algorithm. ``--hyperparams key:value``
overrides an entry's key (rl-zoo's syntax; ``key=value`` and ``key:=value``
work too). Values and ``policy_kwargs`` strings go through
:func:`sb3_mqf.zoo.safe_eval.safe_eval`, so a config file cannot run code.
The YAML counts are converted to SB3's by :func:`to_sb3_timesteps`, whose
docstring states the counting convention.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.safe_eval import safe_eval

__all__ = [
    "CONFIG_DIR",
    "TIMESTEP_KEYS",
    "ZOO_KEYS",
    "algo_kwargs",
    "load_entry",
    "make_schedule",
    "parse_overrides",
    "to_sb3_timesteps",
    "validate_keys",
]

#: The shipped YAML files: the top-level ``zoo_configs/`` folder, installed as
#: the package ``sb3_mqf.zoo_configs`` (see ``pyproject.toml``), as plain files.
CONFIG_DIR = Path(str(resources.files("sb3_mqf.zoo_configs")))

#: Keys the pipeline consumes itself; every other key is a constructor argument.
ZOO_KEYS: dict[str, str] = {
    "n_timesteps": "training budget in environment steps",
    "policy": "policy name (e.g. MlpQFunctional, MlpPolicy)",
    "n_envs": "number of environment copies",
    "noise_type": "'normal' or 'ornstein-uhlenbeck' action noise",
    "noise_std": "standard deviation of the action noise (scaled action units)",
    "env_kwargs": "keyword arguments of the environment constructor",
}

#: Keys counted in environment steps in the YAMLs and in SB3 timesteps by SB3.
TIMESTEP_KEYS = ("n_timesteps", "learning_starts", "buffer_size", "eval_freq", "save_freq")

#: Constructor arguments the pipeline sets itself and a YAML may not.
_RESERVED = {"self", "policy", "env", "_init_setup_model", "action_noise", "seed", "tensorboard_log"}

#: Keys whose ``lin_<value>`` strings become linear schedules.
SCHEDULE_KEYS = ("learning_rate",)

_FLOAT_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_BARE_WORD_RE = re.compile(r"^[A-Za-z0-9_.+\-]+$")
_OVERRIDE_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(:=|=|:)(.*)$", re.S)
_WORDS = {"true": True, "false": False, "none": None, "null": None}


# ---------------------------------------------------------------------------
# overrides
# ---------------------------------------------------------------------------


def parse_value(text: str) -> Any:
    """Parse one override value as rl-zoo does, but safely.

    ``0.01``, ``"(1, 'episode')"``, ``"dict(net_arch=[64])"`` evaluate; a bare
    word that is not a known name (``qmix``, ``lin_1e-3``) stays a string, so
    ``mixer:qmix`` needs no quoting; ``true``/``false``/``none`` are Python's.

    :raises ValueError: with the reason when the value is neither
    """
    text = text.strip()
    if not text:
        raise ValueError("empty value")
    if text.lower() in _WORDS:
        return _WORDS[text.lower()]
    try:
        return safe_eval(text)
    except ValueError as exc:
        if _BARE_WORD_RE.match(text):
            return text
        raise ValueError(str(exc)) from None


def parse_overrides(entries: Sequence[str] | None) -> dict[str, Any]:
    """``["learning_rate:0.01", "mixer=qmix", ...]`` -> ``{"learning_rate": 0.01, "mixer": "qmix"}``.

    A ``policy_kwargs`` value is kept as the string it was given (checked to
    evaluate to a dict), as rl-zoo keeps it in the YAML, so the saved config
    shows it as written.

    :raises ZooError: naming the malformed entry and why
    """
    out: dict[str, Any] = {}
    for entry in entries or ():
        match = _OVERRIDE_RE.match(entry.strip())
        if match is None:
            raise ZooError(
                f"malformed --hyperparams entry {entry!r}: expected key:value (or key=value), e.g. learning_rate:0.001"
            )
        key, _, text = match.groups()
        try:
            value = parse_value(text)
        except ValueError as exc:
            raise ZooError(f"malformed --hyperparams entry {entry!r}: {exc}") from None
        if key == "policy_kwargs":
            if isinstance(value, str):
                value = _check_policy_kwargs(value, f"--hyperparams entry {entry!r}")
            else:
                if not isinstance(value, dict):
                    raise ZooError(f"malformed --hyperparams entry {entry!r}: policy_kwargs must be a dict")
                value = text.strip()
        out[key] = value
    return out


def _check_policy_kwargs(text: str, where: str) -> str:
    try:
        value = safe_eval(text)
    except ValueError as exc:
        raise ZooError(f"{where}: policy_kwargs {text!r}: {exc}") from None
    if not isinstance(value, dict):
        raise ZooError(f"{where}: policy_kwargs must evaluate to a dict, got {type(value).__name__}")
    return text


# ---------------------------------------------------------------------------
# YAML files
# ---------------------------------------------------------------------------


def _coerce(value: Any) -> Any:
    """Numbers PyYAML leaves as strings (YAML 1.1 reads ``1e-3`` as text) become floats."""
    if isinstance(value, str) and _FLOAT_RE.match(value.strip()):
        return float(value)
    return value


def load_entry(algo: str, env_id: str, conf_file: str | Path | None = None) -> tuple[dict[str, Any], Path]:
    """The YAML entry of ``env_id`` for ``algo`` (a copy), and the file it came from.

    :param algo: algorithm name; the file is ``CONFIG_DIR / f"{algo}.yml"`` unless ``conf_file``
    :param env_id: the entry's key
    :param conf_file: another YAML file in the same format (rl-zoo's ``--conf-file``)
    :raises ZooError: missing or malformed file, or no entry for ``env_id`` (the message lists the entries)
    """
    path = Path(conf_file) if conf_file is not None else CONFIG_DIR / f"{algo}.yml"
    if not path.is_file():
        raise ZooError(f"hyperparameter file {path} not found (pass one with --conf-file)")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ZooError(f"{path}: not valid YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(data, dict):
        raise ZooError(f"{path}: expected a mapping from env ids to hyperparameters")
    if env_id not in data:
        raise ZooError(f"{path}: no entry for env id {env_id!r}; entries: {', '.join(map(str, data))}")
    entry = data[env_id]
    if not isinstance(entry, dict):
        raise ZooError(f"{path}: entry {env_id!r} must be a mapping of hyperparameters")
    return {str(k): _coerce(v) for k, v in entry.items()}, path


def constructor_args(cls: type) -> set[str]:
    """The named arguments of ``cls(...)`` (its signature lists every one of them)."""
    params = inspect.signature(cls).parameters.values()
    return {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def validate_keys(
    hyperparams: Mapping[str, Any], cls: type, env_id: str, path: str | Path, sources: Mapping[str, str]
) -> None:
    """Refuse keys that ``cls`` does not take, naming the key, where it came from and the env id.

    :param hyperparams: the merged entry
    :param cls: the algorithm class
    :param env_id: the entry's env id
    :param path: the YAML file of the entry
    :param sources: key -> where it was set when not in the file (``"--hyperparams"``)
    :raises ZooError: on the first unknown or reserved key, or a missing required one
    """
    allowed = (constructor_args(cls) - _RESERVED) | set(ZOO_KEYS)
    for key in hyperparams:
        if key in _RESERVED and key not in ZOO_KEYS:
            raise ZooError(
                f"{sources.get(key, path)}: entry {env_id!r}: key {key!r} is set by the pipeline "
                "(use noise_type/noise_std, --seed, -tb)"
            )
        if key not in allowed:
            raise ZooError(
                f"{sources.get(key, path)}: entry {env_id!r}: {cls.__name__} does not take key {key!r}; "
                f"valid keys: {', '.join(sorted(allowed))}"
            )
    for key in ("n_timesteps", "policy"):
        if key not in hyperparams:
            raise ZooError(f"{path}: entry {env_id!r}: required key {key!r} is missing")


def to_sb3_timesteps(env_steps: Mapping[str, int | None], indices_per_copy: int) -> dict[str, int | None]:
    """Environment-step counts -> SB3 timesteps: the pipeline's only unit conversion.

    **The counting convention.** In the YAML files and on the command line
    ``n_timesteps``, ``learning_starts``, ``buffer_size``, ``--eval-freq`` and
    ``--save-freq`` count ENVIRONMENT steps (one step of every agent), as the
    paper reports them. SB3 counts one timestep per VecEnv index, and the
    agents layout (IQF, MQF, IDDPG, MADDPG) has one index per agent, so these
    counts are multiplied by the VecEnv indices per env copy
    (:func:`sb3_mqf.common.utils.indices_per_copy`: ``n_agents`` there, 1 on
    the central layout and for single-agent envs). ``train_freq`` and
    ``gradient_steps`` count VecEnv steps in SB3 and need no conversion. A
    run's ``config.yml`` holds both units.

    :param env_steps: counts in environment steps, for keys of :data:`TIMESTEP_KEYS` (``None`` kept)
    :param indices_per_copy: VecEnv indices per env copy
    :return: the same keys in SB3 timesteps
    """
    out: dict[str, int | None] = {}
    for key, value in env_steps.items():
        if key not in TIMESTEP_KEYS:
            raise ValueError(f"{key!r} is not a timestep count ({', '.join(TIMESTEP_KEYS)})")
        out[key] = None if value is None else int(value) * int(indices_per_copy)
    return out


def make_schedule(value: Any) -> Any:
    """``"lin_1e-3"`` -> SB3 ``LinearSchedule`` from 1e-3 to 0 over training (rl-zoo's ``lin_``); numbers pass."""
    if isinstance(value, str) and value.startswith("lin_"):
        from stable_baselines3.common.utils import LinearSchedule

        try:
            start = float(value[len("lin_") :])
        except ValueError:
            raise ZooError(f"bad schedule {value!r}: expected lin_<number>, e.g. lin_1e-3") from None
        return LinearSchedule(start, 0.0, 1.0)
    return value


def algo_kwargs(
    cls: type, hyperparams: Mapping[str, Any], indices_per_copy: int, action_space: Any
) -> tuple[str, dict[str, Any]]:
    """The policy name and constructor keyword arguments of a merged entry, in SB3's units.

    ``noise_type`` / ``noise_std`` become an SB3 ``action_noise`` as in rl-zoo,
    except for classes that take them as arguments themselves (the DDPG
    family, whose Ornstein-Uhlenbeck noise follows the paper's reference code):
    those get them unchanged.

    :param cls: the algorithm class
    :param hyperparams: the merged entry (environment-step units, ``policy_kwargs`` a string)
    :param indices_per_copy: see :func:`to_sb3_timesteps`
    :param action_space: the action space of one VecEnv index, which the noise acts on
    :return: ``(policy, kwargs)``; ``n_timesteps``, ``n_envs`` and ``env_kwargs`` are not in ``kwargs``
    :raises ZooError: a bad schedule or noise
    """
    native = constructor_args(cls)
    kwargs = {
        k: v for k, v in hyperparams.items() if k not in ZOO_KEYS or (k in native and k not in _RESERVED)
    }
    counts = {k: kwargs[k] for k in ("learning_starts", "buffer_size") if k in kwargs}
    kwargs.update(to_sb3_timesteps(counts, indices_per_copy))
    for key in SCHEDULE_KEYS:
        if key in kwargs:
            kwargs[key] = make_schedule(kwargs[key])
    if "policy_kwargs" in kwargs:
        text = kwargs["policy_kwargs"]
        kwargs["policy_kwargs"] = safe_eval(text) if isinstance(text, str) else dict(text)
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    noise_type = hyperparams.get("noise_type")
    if noise_type is not None and "noise_type" not in native:
        from sb3_mqf.common.utils import make_action_noise

        if "noise_std" not in hyperparams:
            raise ZooError(f"noise_type {noise_type!r} needs noise_std")
        try:
            kwargs["action_noise"] = make_action_noise(
                str(noise_type), hyperparams["noise_std"], action_space
            )
        except ValueError as exc:
            raise ZooError(str(exc)) from None
    return str(hyperparams["policy"]), kwargs
