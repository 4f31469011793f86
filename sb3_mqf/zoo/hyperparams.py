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

from sb3_mqf.zoo.algos import ALGOS
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.safe_eval import safe_eval

__all__ = [
    "CONFIG_DIR",
    "DEFAULT_ENTRY",
    "TIMESTEP_KEYS",
    "ZOO_KEYS",
    "algo_kwargs",
    "check_policy_kwargs",
    "cut_budget",
    "entry_key",
    "load_entry",
    "make_schedule",
    "parse_overrides",
    "rebudget",
    "schedule_lengths",
    "schedule_span",
    "to_sb3_timesteps",
    "updates_per_vec_step",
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
    "n_eval_envs": "env copies of the training-time evaluations (rl-zoo's --n-eval-envs; default 1)",
    "eval_env_kwargs": "env_kwargs of the evaluation env, over env_kwargs (rl-zoo's --eval-env-kwargs)",
    "full_n_timesteps": "the budget the schedules span (environment steps; set when -n cuts n_timesteps)",
    "callback": "SB3 callbacks passed to learn (rl-zoo's): module.Class, {module.Class: kwargs}, or a list",
}

#: The YAML entry used for env ids a file does not list.
DEFAULT_ENTRY = "default"

#: Keys counted in environment steps in the YAMLs and in SB3 timesteps by SB3.
TIMESTEP_KEYS = ("n_timesteps", "learning_starts", "buffer_size", "eval_freq", "save_freq")

#: Constructor arguments the pipeline sets itself and a YAML may not.
_RESERVED = {
    "self", "policy", "env", "_init_setup_model", "action_noise", "seed", "tensorboard_log", "device", "verbose",
}  # fmt: skip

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


def parse_overrides(entries: Sequence[str] | None, flag: str = "--hyperparams") -> dict[str, Any]:
    """``["learning_rate:0.01", "mixer=qmix", ...]`` -> ``{"learning_rate": 0.01, "mixer": "qmix"}``.

    ``flag`` names the option in error messages (``--env-kwargs`` parses the same way). A ``policy_kwargs`` value is kept as the string it was given (checked to
    evaluate to a dict), as rl-zoo keeps it in the YAML, so the saved config
    shows it as written.

    :raises ZooError: naming the malformed entry and why
    """
    out: dict[str, Any] = {}
    for entry in entries or ():
        match = _OVERRIDE_RE.match(entry.strip())
        if match is None:
            raise ZooError(
                f"malformed {flag} entry {entry!r}: expected key:value (or key=value), e.g. learning_rate:0.001"
            )
        key, _, text = match.groups()
        try:
            value = parse_value(text)
        except ValueError as exc:
            raise ZooError(f"malformed {flag} entry {entry!r}: {exc}") from None
        if key == "policy_kwargs" and flag == "--hyperparams":
            if isinstance(value, str):
                value = check_policy_kwargs(value, f"{flag} entry {entry!r}")
            else:
                if not isinstance(value, dict):
                    raise ZooError(f"malformed {flag} entry {entry!r}: policy_kwargs must be a dict")
                value = text.strip()
        out[key] = value
    return out


def check_policy_kwargs(text: str, where: str) -> str:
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

    :param algo: algorithm name; the file is ``zoo_configs/<stem>.yml`` of its registry entry
        (:attr:`~sb3_mqf.zoo.algos.AlgoSpec.config_stem`) unless ``conf_file``; the entry's
        ``variant`` keys are set over the entry read, from either file
    :param env_id: the entry's key; an id the file does not list gets its ``default`` entry, if any
    :param conf_file: another YAML file in the same format (rl-zoo's ``--conf-file``)
    :raises ZooError: missing or malformed file, or no entry for ``env_id`` (the message lists the entries)
    """
    data, path = _load_file(algo, conf_file)
    key = _entry_key(data, env_id, path)
    entry = data[key]
    if not isinstance(entry, dict):
        raise ZooError(f"{path}: entry {key!r} must be a mapping of hyperparameters")
    spec = ALGOS.get(algo)
    variant = dict(spec.variant) if spec is not None else {}
    return {**{str(k): _coerce(v) for k, v in entry.items()}, **variant}, path


def entry_key(algo: str, env_id: str, conf_file: str | Path | None = None) -> str:
    """Which entry :func:`load_entry` reads for ``env_id``: ``env_id`` itself, or ``default``."""
    data, path = _load_file(algo, conf_file)
    return _entry_key(data, env_id, path)


def _entry_key(data: dict[Any, Any], env_id: str, path: Path) -> str:
    if env_id in data:
        return env_id
    if DEFAULT_ENTRY in data:
        return DEFAULT_ENTRY
    raise ZooError(
        f"{path}: no entry for env id {env_id!r} and no {DEFAULT_ENTRY!r} entry; entries: {', '.join(map(str, data))}"
    )


def _load_file(algo: str, conf_file: str | Path | None) -> tuple[dict[Any, Any], Path]:
    spec = ALGOS.get(algo)
    stem = spec.config_stem if spec is not None else algo
    path = Path(conf_file) if conf_file is not None else CONFIG_DIR / f"{stem}.yml"
    if not path.is_file():
        raise ZooError(f"hyperparameter file {path} not found (pass one with --conf-file)")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ZooError(f"{path}: not valid YAML: {' '.join(str(exc).split())}") from None
    except UnicodeDecodeError as exc:
        raise ZooError(
            f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); save it as UTF-8"
        ) from None
    if not isinstance(data, dict):
        raise ZooError(f"{path}: expected a mapping from env ids to hyperparameters")
    return data, path


def constructor_args(cls: type) -> set[str]:
    """The named arguments of ``cls(...)`` (its signature lists every one of them)."""
    params = inspect.signature(cls).parameters.values()
    return {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


#: rl-zoo's YAML keys that the multi-agent layouts do not take, each with what to do instead.
REFUSED_RL_ZOO_KEYS = {
    "env_wrapper": "a gymnasium wrapper takes one gymnasium env, and these runs are built from a PettingZoo "
    "ParallelEnv: wrap that in an env factory (--env module:callable), e.g. with SuperSuit's wrappers",
    "frame_stack": "the layouts take the env's own observations: stack each agent's frames in an env "
    "factory (--env module:callable) with supersuit.frame_stack_v2",
    "normalize": "VecNormalize would keep one set of statistics for all agents and scale each agent's "
    "reward, not the team return the runs record: normalise observations in an env factory "
    "(--env module:callable) with supersuit.normalize_obs_v0",
}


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
        if key in REFUSED_RL_ZOO_KEYS:
            raise ZooError(
                f"{sources.get(key, path)}: entry {env_id!r}: key {key!r}: {REFUSED_RL_ZOO_KEYS[key]}"
            )
        if key in _RESERVED and key not in ZOO_KEYS:
            raise ZooError(
                f"{sources.get(key, path)}: entry {env_id!r}: key {key!r} is set by the pipeline "
                "(use noise_type/noise_std, --seed, -tb, --device, --verbose)"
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
    ``gradient_steps`` are converted apart (:func:`updates_per_vec_step`). A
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


def updates_per_vec_step(train_freq: Any, gradient_steps: int, n_copies: int) -> tuple[Any, int]:
    """``train_freq`` / ``gradient_steps`` in environment steps -> SB3's, which counts VecEnv steps.

    The YAML's update ratio is ``gradient_steps`` gradient steps every ``train_freq``
    environment steps (one step of one copy), as the paper gives it. SB3 counts
    ``train_freq`` in VecEnv steps, each a step of every copy, so with ``n_copies``
    copies the ratio is kept by dividing ``train_freq`` by ``n_copies`` or, where it
    is smaller, by taking ``gradient_steps * n_copies / train_freq`` gradient steps
    every VecEnv step. One copy, an ``"episode"`` unit and ``gradient_steps=-1``
    (SB3's "as many as collected") pass unchanged.

    :raises ZooError: when neither division is whole (no VecEnv schedule keeps the ratio)
    """
    frequency, unit = (train_freq, "step") if isinstance(train_freq, int) else tuple(train_freq)
    if n_copies == 1 or unit != "step" or gradient_steps < 0:
        return train_freq, gradient_steps
    if frequency % n_copies == 0:
        frequency, steps = frequency // n_copies, gradient_steps
    elif (gradient_steps * n_copies) % frequency == 0:
        frequency, steps = 1, gradient_steps * n_copies // frequency
    else:
        raise ZooError(
            f"n_envs={n_copies} copies cannot keep {gradient_steps} gradient step(s) every {frequency} env "
            f"steps (train_freq={frequency}): choose n_envs dividing {frequency}, or one that makes "
            f"{gradient_steps} x n_envs / {frequency} whole"
        )
    return (frequency if isinstance(train_freq, int) else (frequency, unit)), steps


def make_schedule(value: Any, span: float = 1.0) -> Any:
    """``"lin_1e-3"`` -> SB3 ``LinearSchedule`` from 1e-3 to 0 (rl-zoo's ``lin_``); numbers pass.

    :param value: the YAML value
    :param span: the schedule's length as a multiple of this run's budget (``full_n_timesteps /
        n_timesteps``): above 1 the run stops before the schedule reaches 0, as the full run would
        have been at that step
    """
    if isinstance(value, str) and value.startswith("lin_"):
        from stable_baselines3.common.utils import LinearSchedule

        try:
            start = float(value[len("lin_") :])
        except ValueError:
            raise ZooError(f"bad schedule {value!r}: expected lin_<number>, e.g. lin_1e-3") from None
        return LinearSchedule(start, 0.0, float(span))
    return value


def cut_budget(hyperparams: dict[str, Any], cls: type, entry: Mapping[str, Any], given: set[str]) -> None:
    """Keep the entry's schedules in environment steps when ``n_timesteps`` cuts the entry's budget.

    A cut run is the full run stopped early: ``full_n_timesteps`` records the
    entry's budget, over which ``lin_`` schedules decay
    (:func:`algo_kwargs`), and ``exploration_fraction`` (the class default when
    the entry has none), a fraction of the entry's ``n_timesteps``, is rescaled by
    ``n_timesteps / cut`` so that epsilon decays over the same environment steps (it may
    exceed 1). An entry that states ``full_n_timesteps`` (``best.yml``) is itself a cut of
    that budget: its fraction is of its own ``n_timesteps``, which it trains as it stands. A value of
    ``exploration_fraction`` given with ``--hyperparams`` (in ``given``) is a
    fraction of the cut budget and is kept as it is.

    :param hyperparams: the merged entry, changed in place
    :param cls: the algorithm class
    :param entry: the YAML entry before overrides
    :param given: keys set on the command line
    """
    full = int(entry.get("full_n_timesteps", entry.get("n_timesteps", 0)) or 0)
    cut = int(hyperparams["n_timesteps"])
    if "full_n_timesteps" in given or full <= cut:
        return
    hyperparams["full_n_timesteps"] = full
    if "exploration_fraction" not in given:
        # A fraction of the entry's own budget: the full one, or a cut's that an entry states
        # (best.yml of a search records its trial's fraction of the trial's budget).
        fraction = hyperparams.get("exploration_fraction", _default(cls, "exploration_fraction"))
        if fraction is not None:
            hyperparams["exploration_fraction"] = float(fraction) * int(entry["n_timesteps"]) / cut


def rebudget(hyperparams: dict[str, Any], n_timesteps: int) -> None:
    """A resumed run's new budget: its schedules keep their lengths in environment steps.

    ``exploration_fraction`` is rescaled to the new budget; ``lin_`` schedules
    keep decaying over ``full_n_timesteps`` (the old budget if it was not set).
    """
    old = int(hyperparams["n_timesteps"])
    if int(n_timesteps) == old:
        return
    if "exploration_fraction" in hyperparams:
        hyperparams["exploration_fraction"] = (
            float(hyperparams["exploration_fraction"]) * old / int(n_timesteps)
        )
    if any(str(hyperparams.get(key, "")).startswith("lin_") for key in SCHEDULE_KEYS):
        hyperparams.setdefault("full_n_timesteps", old)
    hyperparams["n_timesteps"] = int(n_timesteps)


def schedule_lengths(hyperparams: Mapping[str, Any]) -> dict[str, Any]:
    """``config.yml``'s ``schedules``: the full and the cut budget and each schedule's length, in env steps."""
    cut = int(hyperparams["n_timesteps"])
    full = int(hyperparams.get("full_n_timesteps", cut))
    out: dict[str, Any] = {"full_budget": full, "cut_budget": cut, "full_run_stopped_early": full > cut}
    if hyperparams.get("exploration_episode_power") is not None:  # epsilon by episode: no length in steps
        out["exploration"] = f"1 / episode^(1/{hyperparams['exploration_episode_power']})"
    elif "exploration_fraction" in hyperparams:
        out["exploration_env_steps"] = round(float(hyperparams["exploration_fraction"]) * cut)
    for key in SCHEDULE_KEYS:
        if str(hyperparams.get(key, "")).startswith("lin_"):
            out[f"{key}_env_steps"] = full
    return out


def schedule_span(hyperparams: Mapping[str, Any]) -> float:
    """How many of this run's budgets the ``lin_`` schedules span: ``full_n_timesteps / n_timesteps``."""
    cut = int(hyperparams["n_timesteps"])
    return int(hyperparams.get("full_n_timesteps", cut)) / cut


def _default(cls: type, name: str) -> Any:
    param = inspect.signature(cls).parameters.get(name)
    return None if param is None or param.default is inspect.Parameter.empty else param.default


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
    for key, value in kwargs.items():  # a word where the constructor takes a number fails far from here
        default = _default(cls, key)
        numeric = isinstance(default, (int, float)) and not isinstance(default, bool)
        if numeric and isinstance(value, str) and not (key in SCHEDULE_KEYS and value.startswith("lin_")):
            raise ZooError(f"{key}={value!r} must be a number (the default is {default!r})")
    counts: dict[str, int | None] = {k: kwargs[k] for k in ("learning_starts", "buffer_size") if k in kwargs}
    kwargs.update(to_sb3_timesteps(counts, indices_per_copy))
    kwargs.pop("full_n_timesteps", None)
    span = schedule_span(hyperparams)
    for key in SCHEDULE_KEYS:
        if key in kwargs:
            kwargs[key] = make_schedule(kwargs[key], span)
    if "policy_kwargs" in kwargs:
        text = kwargs["policy_kwargs"]
        kwargs["policy_kwargs"] = safe_eval(text) if isinstance(text, str) else dict(text)
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    n_copies = int(hyperparams.get("n_envs", 1))
    if n_copies > 1 and "train_freq" in native:
        defaults = inspect.signature(cls).parameters
        kwargs["train_freq"], kwargs["gradient_steps"] = updates_per_vec_step(
            kwargs.get("train_freq", defaults["train_freq"].default),
            int(kwargs.get("gradient_steps", defaults["gradient_steps"].default)),
            n_copies,
        )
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
