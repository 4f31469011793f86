"""Hyperparameters as rl-baselines3-zoo reads them: YAML files, overrides, schedules, noise.

``zoo_configs/<algo>.yml`` maps env ids to entries with rl-zoo's keys
(``n_timesteps``, ``policy``, ``policy_kwargs`` as a string, ``n_envs``,
``noise_type``, ``noise_std``, ``env_kwargs``, ``learning_rate: lin_1e-3``, ...)
plus any constructor argument of the algorithm. ``--hyperparams key:value``
overrides an entry's key (rl-zoo's syntax; ``key=value`` and ``key:=value``
work too).

**Counting convention.** In the YAML files and on the command line
``n_timesteps``, ``learning_starts``, ``buffer_size``, ``--eval-freq`` and
``--save-freq`` count ENVIRONMENT steps (one step of every agent), as the paper
reports them. SB3 counts one timestep per VecEnv index, and the agents layout
(IQF, MQF, IDDPG, MADDPG) has one index per agent, so these counts are
multiplied by the number of agents before they reach SB3. That conversion
happens only in :func:`to_sb3_timesteps`; ``train_freq`` and
``gradient_steps`` count VecEnv steps in SB3 and need none.

Values are evaluated by :func:`safe_eval`: Python literals, ``dict(...)``,
``list(...)``, ``tuple(...)``, and classes reached from ``nn`` / ``th``
(``nn.ReLU``, ``th.optim.Adam``). Nothing else is called, so a config file
cannot run code.
"""

from __future__ import annotations

import ast
import inspect
import math
import re
import types
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from sb3_mqf.zoo.errors import ZooError

__all__ = [
    "CONFIG_DIR",
    "TIMESTEP_KEYS",
    "ZOO_KEYS",
    "algo_kwargs",
    "constructor_params",
    "load_entry",
    "make_action_noise",
    "make_schedule",
    "parse_overrides",
    "safe_eval",
    "to_sb3_timesteps",
    "validate_keys",
]

#: The YAML files shipped with the project (``<repo>/zoo_configs``).
CONFIG_DIR = Path(__file__).resolve().parents[2] / "zoo_configs"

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
# safe evaluation
# ---------------------------------------------------------------------------


def _namespace() -> dict[str, Any]:
    import torch as th  # lazy: `sb3-mqf --help` should not pay for torch

    return {
        "nn": th.nn,
        "th": th,
        "torch": th,
        "dict": dict,
        "list": list,
        "tuple": tuple,
        "True": True,
        "False": False,
        "None": None,
        "inf": math.inf,
    }


_BINOPS = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


def _eval_node(node: ast.AST, names: Mapping[str, Any]) -> Any:
    if isinstance(node, ast.Expression):
        return _eval_node(node.body, names)
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.List):
        return [_eval_node(e, names) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_eval_node(e, names) for e in node.elts)
    if isinstance(node, ast.Dict):
        if any(k is None for k in node.keys):
            raise ValueError("'**' in a dict literal is not supported")
        return {
            _eval_node(k, names): _eval_node(v, names) for k, v in zip(node.keys, node.values, strict=True)
        }
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        value = _eval_node(node.operand, names)
        if not isinstance(value, (int, float)):
            raise ValueError("unary +/- applies to numbers only")
        return -value if isinstance(node.op, ast.USub) else value
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        left, right = _eval_node(node.left, names), _eval_node(node.right, names)
        if not all(isinstance(v, (int, float)) for v in (left, right)):
            raise ValueError("arithmetic applies to numbers only")
        return _BINOPS[type(node.op)](left, right)
    if isinstance(node, ast.Name):
        if node.id not in names:
            raise ValueError(f"unknown name {node.id!r} (known: {', '.join(sorted(names))})")
        return names[node.id]
    if isinstance(node, ast.Attribute):
        base = _eval_node(node.value, names)
        if not isinstance(base, types.ModuleType) or node.attr.startswith("_"):
            raise ValueError(f"attribute {node.attr!r} is only allowed on the torch modules nn / th")
        if not hasattr(base, node.attr):
            raise ValueError(f"{base.__name__} has no attribute {node.attr!r}")
        value = getattr(base, node.attr)
        if not isinstance(value, (type, types.ModuleType)):
            raise ValueError(f"{base.__name__}.{node.attr} is not a class (only classes such as nn.ReLU)")
        return value
    if isinstance(node, ast.Call):
        func = _eval_node(node.func, names)
        if func not in (dict, list, tuple):
            raise ValueError("only dict(...), list(...) and tuple(...) may be called")
        args = [_eval_node(a, names) for a in node.args]
        kwargs = {}
        for kw in node.keywords:
            if kw.arg is None:
                raise ValueError("'**' in a call is not supported")
            kwargs[kw.arg] = _eval_node(kw.value, names)
        return func(*args, **kwargs)
    raise ValueError(f"{type(node).__name__} expressions are not allowed")


def safe_eval(expression: str) -> Any:
    """Evaluate a config expression without running arbitrary code.

    rl-zoo ``eval``-s ``policy_kwargs`` strings; this evaluator accepts the
    same strings as long as they are literals, ``dict``/``list``/``tuple``
    calls, arithmetic on numbers and classes under ``nn`` / ``th``.

    :param expression: e.g. ``"dict(net_arch=[256, 256], activation_fn=nn.Tanh)"``
    :raises ValueError: with the reason when the expression is not allowed or not valid Python
    """
    try:
        tree = ast.parse(expression.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"invalid syntax ({exc.msg})") from None
    return _eval_node(tree, _namespace())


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


def constructor_params(cls: type) -> set[str]:
    """Named arguments ``cls(...)`` accepts, following ``**kwargs`` up the MRO.

    MQF takes ``mixer, **kwargs`` and forwards the rest to IQF; the union of
    named parameters up to the first ``__init__`` without ``**kwargs`` is what
    the constructor really takes.
    """
    names: set[str] = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        params = inspect.signature(init).parameters.values()
        names |= {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
        if not any(p.kind == p.VAR_KEYWORD for p in params):
            break
    return names - {"self"}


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
    allowed = (constructor_params(cls) - _RESERVED) | set(ZOO_KEYS)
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


# ---------------------------------------------------------------------------
# the counting convention
# ---------------------------------------------------------------------------


def to_sb3_timesteps(env_steps: Mapping[str, int | None], factor: int) -> dict[str, int | None]:
    """Environment-step counts -> SB3 timesteps: the pipeline's only unit conversion.

    On the agents layout SB3's ``num_timesteps`` grows by one per agent per
    environment step (one VecEnv index per agent), so ``n_timesteps``,
    ``learning_starts``, ``buffer_size``, ``eval_freq`` and ``save_freq`` are
    multiplied by the number of agents; the central layout and single-agent
    envs have one index per copy and keep them (``factor = 1``).

    :param env_steps: counts in environment steps, for keys of :data:`TIMESTEP_KEYS` (``None`` kept)
    :param factor: ``n_agents`` for agents-layout algorithms, else 1
    :return: the same keys in SB3 timesteps
    """
    out: dict[str, int | None] = {}
    for key, value in env_steps.items():
        if key not in TIMESTEP_KEYS:
            raise ValueError(f"{key!r} is not a timestep count ({', '.join(TIMESTEP_KEYS)})")
        out[key] = None if value is None else int(value) * int(factor)
    return out


# ---------------------------------------------------------------------------
# building the constructor arguments
# ---------------------------------------------------------------------------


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


def make_action_noise(noise_type: str, noise_std: Any, n_actions: int) -> Any:
    """rl-zoo's ``noise_type`` / ``noise_std`` as an SB3 action noise (one number or one per action dimension).

    The same noises as the DDPG family's own (:func:`sb3_mqf.ddpg.make_action_noise`).

    :param noise_type: one of :data:`sb3_mqf.ddpg.NOISE_TYPES`
    :param noise_std: a number or one number per action dimension
    :param n_actions: the algorithm's action dimension (per agent on the agents layout)
    :raises ZooError: unknown type, a negative std or a std of the wrong length
    """
    from gymnasium import spaces

    from sb3_mqf.ddpg import make_action_noise as build

    try:
        return build(noise_type, noise_std, spaces.Box(-1.0, 1.0, (n_actions,)))
    except ValueError as error:
        raise ZooError(str(error)) from None


def algo_kwargs(
    cls: type, hyperparams: Mapping[str, Any], factor: int, n_actions: int
) -> tuple[str, dict[str, Any]]:
    """The policy name and constructor keyword arguments of a merged entry, in SB3's units.

    ``noise_type`` / ``noise_std`` become an SB3 ``action_noise`` as in rl-zoo,
    except for classes that take them as arguments themselves (the DDPG
    family, whose Ornstein-Uhlenbeck noise follows the paper's reference code):
    those get them unchanged.

    :param cls: the algorithm class
    :param hyperparams: the merged entry (environment-step units, ``policy_kwargs`` a string)
    :param factor: see :func:`to_sb3_timesteps`
    :param n_actions: action dimension the noise acts on
    :return: ``(policy, kwargs)``; ``n_timesteps``, ``n_envs`` and ``env_kwargs`` are not in ``kwargs``
    """
    native = constructor_params(cls)
    kwargs = {
        k: v for k, v in hyperparams.items() if k not in ZOO_KEYS or (k in native and k not in _RESERVED)
    }
    counts = {k: kwargs[k] for k in ("learning_starts", "buffer_size") if k in kwargs}
    kwargs.update(to_sb3_timesteps(counts, factor))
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
        if "noise_std" not in hyperparams:
            raise ZooError(f"noise_type {noise_type!r} needs noise_std")
        kwargs["action_noise"] = make_action_noise(str(noise_type), hyperparams["noise_std"], n_actions)
    return str(hyperparams["policy"]), kwargs
