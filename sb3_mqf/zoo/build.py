"""From ``--algo``, ``--env`` and overrides to a run's envs and model.

Everything here that can fail on user input raises :class:`ZooError`:
:func:`prepare` checks the entry, and :func:`check_buildable` builds its envs
and model once, so that ``train`` creates a run folder only for a run that
can start. :func:`build_model` names the algorithm when its constructor
refuses a value, and :func:`memory_error` turns running out of memory into
one line naming the values that decide the memory used.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path
from typing import Any

from sb3_mqf.zoo.algos import get_algo
from sb3_mqf.zoo.env_ids import check_env_id, checked_factory, is_factory_id
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.hyperparams import (
    algo_kwargs,
    check_policy_kwargs,
    cut_budget,
    load_entry,
    make_schedule,
    parse_overrides,
    schedule_span,
    validate_keys,
)

__all__ = [
    "EVAL_SEED_OFFSET",
    "VEC_ENVS",
    "apply_schedules",
    "build_model",
    "build_vec_env",
    "build_vec_envs",
    "check_buildable",
    "check_values",
    "check_env_id",
    "env_layout",
    "memory_error",
    "prepare",
]

#: The evaluation env of a run with seed ``s`` is seeded ``s + EVAL_SEED_OFFSET``.
EVAL_SEED_OFFSET = 10_000
#: ``train --vec-env``: where the env copies run (the agents layout's ``subproc`` is SuperSuit's
#: process pool, one copy per process; the central layout and gymnasium ids use SB3's SubprocVecEnv).
VEC_ENVS = ("dummy", "subproc")


def prepare(
    algo: str,
    env_id: str,
    hyperparams: list[str] | None = None,
    conf_file: str | None = None,
    n_timesteps: int | None = None,
    env_kwargs: list[str] | None = None,
    eval_env_kwargs: list[str] | None = None,
) -> tuple[dict[str, Any], Path]:
    """Load, merge and validate the entry of ``env_id`` for ``algo``.

    A budget below the entry's ``n_timesteps`` keeps the entry's schedules in
    environment steps (:func:`~sb3_mqf.zoo.hyperparams.cut_budget`): the run
    is the full run stopped early.

    :param algo: algorithm name
    :param env_id: env id (the YAML's ``default`` entry serves ids it does not list)
    :param hyperparams: ``--hyperparams`` entries (override the YAML's keys)
    :param conf_file: ``--conf-file`` (default ``zoo_configs/<algo>.yml``)
    :param n_timesteps: ``-n`` (overrides the entry's ``n_timesteps``; environment steps)
    :param env_kwargs: ``--env-kwargs`` entries, merged over the entry's ``env_kwargs``
    :param eval_env_kwargs: ``--eval-env-kwargs`` entries, merged over the entry's ``eval_env_kwargs``
    :return: the merged hyperparameters (environment-step units) and the YAML path
    :raises ZooError: on any bad input
    """
    spec = get_algo(algo)
    cls = spec.load_class()
    check_env_id(env_id, spec.layout(), algo)
    entry, path = load_entry(algo, env_id, conf_file)
    overrides = parse_overrides(hyperparams)
    merged = {**entry, **overrides}
    sources = dict.fromkeys(overrides, "--hyperparams")
    for key, entries in (("env_kwargs", env_kwargs), ("eval_env_kwargs", eval_env_kwargs)):
        if entries:
            given = merged.get(key) or {}
            if not isinstance(given, dict):
                raise ZooError(f"{sources.get(key, path)}: {key} must be a mapping, got {given!r}")
            merged[key] = {**given, **parse_overrides(entries, "--" + key.replace("_", "-"))}
    if n_timesteps is not None:
        if n_timesteps <= 0:
            raise ZooError(f"-n/--n-timesteps must be positive, got {n_timesteps}")
        merged["n_timesteps"] = int(n_timesteps)
    validate_keys(merged, cls, env_id, path, sources)
    check_values(merged, env_id, path, sources)
    check_counts(merged, env_id, path, sources)
    cut_budget(merged, cls, entry, set(overrides))
    return merged, path


def check_values(
    hyperparams: dict[str, Any], env_id: str, path: str | Path, sources: dict[str, str] | None = None
) -> None:
    """Refuse NaN and infinite settings (trained on, they turn every weight into NaN),
    ``*_kwargs`` values that are not dicts and ``policy_kwargs`` strings that do not evaluate to one.

    :raises ZooError: naming the key, the value and where it was set
    """
    for key, value in hyperparams.items():
        where = (sources or {}).get(key, path)
        if isinstance(value, float) and not math.isfinite(value):
            raise ZooError(f"{where}: entry {env_id!r}: {key}={value!r} is not finite; give a finite number")
        if key == "policy_kwargs" and isinstance(value, str):
            check_policy_kwargs(value, f"{where}: entry {env_id!r}")
        elif key.endswith("_kwargs") and not isinstance(value, (dict, type(None))):
            raise ZooError(f"{where}: entry {env_id!r}: {key}={value!r} must be a dict, e.g. {key}:dict(...)")


#: Counts of a YAML entry and the least value each may take.
COUNTS = {
    "n_timesteps": 1,
    "full_n_timesteps": 1,
    "n_envs": 1,
    "n_eval_envs": 1,
    "buffer_size": 1,
    "learning_starts": 0,
}


def check_counts(
    hyperparams: dict[str, Any], env_id: str, path: str | Path, sources: dict[str, str] | None = None
) -> None:
    """Refuse a count (``n_timesteps``, ``n_envs``, ``buffer_size``, ``learning_starts``, ...) that is
    not an integer in range, before it is converted to SB3's units (the constructor checks the rest).

    :raises ZooError: naming the key, where it was set and the value
    """
    for key, least in COUNTS.items():
        value = hyperparams.get(key, 1)  # an absent key: the constructor's default
        if isinstance(value, float) and value.is_integer():
            value = hyperparams[key] = int(value)
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            where = (sources or {}).get(key, path)
            want = "a positive integer" if least == 1 else f"an integer >= {least}"
            raise ZooError(f"{where}: entry {env_id!r}: {key} must be {want}, got {value!r}")


def env_layout(algo: str) -> str:
    """The ``make_vec_env`` layout of ``algo`` (single-agent QF: gymnasium ids ignore the layout)."""
    layout = get_algo(algo).layout()
    return "agents" if layout == "single" else layout


def build_vec_env(
    algo: str,
    env_id: str,
    hyperparams: dict[str, Any],
    n_envs: int,
    seed: int,
    render_mode: str | None = None,
    vec_env: str = "dummy",
) -> Any:
    """A VecEnv of ``algo``'s layout with the entry's ``env_kwargs`` (``module:callable`` ids are imported),
    its copies in this process (``vec_env="dummy"``) or one process each (``"subproc"``, see :data:`VEC_ENVS`).

    :raises ZooError: when the env refuses its ``env_kwargs`` or the layouts cannot hold it
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from sb3_mqf.envs import make_vec_env

    if vec_env not in VEC_ENVS:
        raise ZooError(f"--vec-env {vec_env!r}: choose one of {', '.join(VEC_ENVS)}")
    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv

    env_kwargs = dict(hyperparams.get("env_kwargs") or {})
    if render_mode is not None:
        env_kwargs["render_mode"] = render_mode
    env = checked_factory(env_id) if is_factory_id(env_id) else env_id
    try:
        return make_vec_env(
            env, n_envs=n_envs, layout=env_layout(algo), seed=seed, env_kwargs=env_kwargs, vec_env_cls=cls
        )
    except (TypeError, ValueError) as exc:
        raise ZooError(f"cannot build {env_id!r} with env_kwargs {env_kwargs}: {exc}") from None


def build_vec_envs(
    algo: str, env_id: str, hyperparams: dict[str, Any], seed: int, vec_env: str = "dummy"
) -> tuple[Any, Any]:
    """The training VecEnv (``n_envs`` copies) and the evaluation VecEnv (``n_eval_envs`` copies, default
    one, seed + 10 000; ``eval_env_kwargs`` over ``env_kwargs``), both of ``vec_env`` (:func:`build_vec_env`).

    Training episodes are written to the run folder by
    :class:`~sb3_mqf.zoo.monitors.MonitorCallback`, not by ``monitor_dir``,
    so that every layout's monitor files have the scenario metrics as columns.
    """
    venv = build_vec_env(algo, env_id, hyperparams, int(hyperparams.get("n_envs", 1)), seed, vec_env=vec_env)
    eval_kwargs = {**(hyperparams.get("env_kwargs") or {}), **(hyperparams.get("eval_env_kwargs") or {})}
    eval_hyperparams = {**hyperparams, "env_kwargs": eval_kwargs}
    n_copies = int(hyperparams.get("n_eval_envs", 1))
    try:
        return venv, build_vec_env(
            algo, env_id, eval_hyperparams, n_copies, seed + EVAL_SEED_OFFSET, vec_env=vec_env
        )
    except BaseException:
        venv.close()
        raise


def build_model(
    algo: str,
    hyperparams: dict[str, Any],
    venv: Any,
    seed: int | None,
    device: str = "auto",
    tensorboard_log: str | None = None,
    verbose: int = 0,
) -> Any:
    """Construct the algorithm from a merged entry on ``venv``, its counts converted to SB3 timesteps.

    :raises ZooError: when the constructor refuses a value (the message names the algorithm)
    """
    from sb3_mqf.common.utils import indices_per_copy

    starts = hyperparams.get("learning_starts")
    if isinstance(starts, (int, float)) and starts >= hyperparams["n_timesteps"]:
        # The Python API only warns (filling a buffer is a use); a training run would learn nothing.
        raise ZooError(
            f"learning_starts={starts} is not below the budget n_timesteps={hyperparams['n_timesteps']} "
            "(environment steps): no gradient step would be taken; lower learning_starts or raise -n"
        )
    cls = get_algo(algo).load_class()
    try:
        policy, kwargs = algo_kwargs(cls, hyperparams, indices_per_copy(venv), venv.action_space)
        return cls(
            policy, venv, seed=seed, device=device, tensorboard_log=tensorboard_log, verbose=verbose, **kwargs
        )
    except (TypeError, ValueError, KeyError) as exc:
        raise ZooError(f"{cls.__name__}: {' '.join(str(exc).split())}") from None
    except (RuntimeError, MemoryError) as exc:
        error = memory_error(exc, hyperparams, "building the model")
        if error is None:
            raise
        raise error from None


def apply_schedules(model: Any, hyperparams: dict[str, Any]) -> None:
    """Give a loaded model the schedules of ``hyperparams`` (a resumed run whose budget changed).

    SB3 measures progress against the budget of each ``learn``; a resumed run
    with a new budget gets the learning-rate and exploration schedules that
    keep their lengths in environment steps (:func:`~sb3_mqf.zoo.hyperparams.rebudget`).
    """
    if "learning_rate" in hyperparams:
        model.learning_rate = make_schedule(hyperparams["learning_rate"], schedule_span(hyperparams))
        model._setup_lr_schedule()
    if "exploration_fraction" in hyperparams and hasattr(model, "exploration_schedule"):
        from stable_baselines3.common.utils import LinearSchedule

        model.exploration_fraction = float(hyperparams["exploration_fraction"])
        model.exploration_schedule = LinearSchedule(
            model.exploration_initial_eps, model.exploration_final_eps, model.exploration_fraction
        )


def check_device(device: str) -> None:
    """Refuse a ``--device`` torch does not know, or a CUDA device this machine lacks (torch would
    train on the CPU while the config says ``cuda``).

    :raises ZooError: naming the device and what is available
    """
    import torch

    try:
        kind = torch.device(device).type if device != "auto" else "auto"
    except (RuntimeError, ValueError):
        raise ZooError(f"--device {device!r} is not a torch device; use auto, cpu or cuda[:N]") from None
    if kind == "cuda" and not torch.cuda.is_available():
        raise ZooError(f"--device {device}: this machine has no CUDA GPU torch can use; use auto or cpu")


def _first_step(venv: Any) -> None:
    """Reset the env and take one random step, so that an env that fails at once (NaN at its
    first reset, a step that raises) fails here, before any folder exists.

    :raises ZooError: the env's own one-line error (a non-finite observation or reward)
    """
    import numpy as np

    from sb3_mqf.common.vec_env.parallel_env import NonFiniteEnvError

    try:
        venv.reset()
        venv.step(np.stack([venv.action_space.sample() for _ in range(venv.num_envs)]))
    except NonFiniteEnvError as exc:
        raise ZooError(str(exc)) from None


def check_buildable(
    algo: str, env_id: str, hyperparams: dict[str, Any], device: str = "auto", vec_env: str = "dummy"
) -> None:
    """Build the run's envs, model and ``callback`` key's callbacks once and discard them: every error of
    :func:`build_model`, before anything is written.

    :raises ZooError: as :func:`check_device`, :func:`build_vec_envs`, :func:`build_model` and
        :func:`~sb3_mqf.zoo.callbacks.make_callbacks`
    """
    from sb3_mqf.zoo.callbacks import make_callbacks

    check_device(device)
    make_callbacks(hyperparams.get("callback"))
    venv, eval_env = build_vec_envs(algo, env_id, hyperparams, seed=0, vec_env=vec_env)
    try:
        with warnings.catch_warnings():  # the real build warns again; say it once
            warnings.simplefilter("ignore")
            build_model(algo, hyperparams, venv, seed=0, device=device)
        _first_step(venv)
    finally:
        venv.close()
        eval_env.close()


_ALLOCATION_RE = re.compile(r"allocate (\d+ bytes|[\d.]+ ?[KMGT]i?B)", re.IGNORECASE)


def memory_error(exc: BaseException, hyperparams: dict[str, Any], when: str) -> ZooError | None:
    """A one-line :class:`ZooError` for running out of memory (``None`` for any other error).

    Torch signals it with a ``RuntimeError`` (``DefaultCPUAllocator: can't allocate memory``, ``CUDA out
    of memory``), NumPy with ``MemoryError``. The message names the values that size the model's
    arrays: ``n_action_samples``, ``batch_size``, ``buffer_size``.

    :param exc: the exception
    :param hyperparams: the run's merged entry
    :param when: what was running (``building the model``, ``training``)
    """
    text = str(exc)
    if not isinstance(exc, MemoryError) and not any(
        s in text.lower() for s in ("out of memory", "can't allocate memory", "not enough memory")
    ):
        return None
    match = _ALLOCATION_RE.search(text)
    size = match.group(1) if match else "more than is free"
    if match and match.group(1).endswith(" bytes"):
        gb = int(match.group(1).split()[0]) / 1e9
        size = f"{gb / 1000:.3g} TB" if gb >= 1000 else f"{gb:.3g} GB"
    values = _sizes(hyperparams)
    return ZooError(
        f"out of memory {when} (it asked for {size}) with {values}; lower these with --hyperparams "
        "(n_action_samples in policy_kwargs)"
    )


def _sizes(hyperparams: dict[str, Any]) -> str:
    from sb3_mqf.zoo.safe_eval import safe_eval

    policy_kwargs = hyperparams.get("policy_kwargs") or {}
    if isinstance(policy_kwargs, str):
        try:
            policy_kwargs = safe_eval(policy_kwargs)
        except ValueError:
            policy_kwargs = {}
    found = {
        "n_action_samples": policy_kwargs.get("n_action_samples")
        if isinstance(policy_kwargs, dict)
        else None,
        "batch_size": hyperparams.get("batch_size"),
        "buffer_size": hyperparams.get("buffer_size"),
    }
    return ", ".join(f"{k}={v}" for k, v in found.items() if v is not None) or "these hyperparameters"
