"""``train -i/--trained-agent``: a new run that starts from a saved agent, as rl-zoo's flag does.

The new run is built as any run is (its entry and ``--hyperparams``, seed, envs, its own run folder)
and then takes the saved model's weights, optimiser state and torch variables, and the replay buffer
saved beside the model (``replay_buffer.npz`` of the same step: a checkpoint's, or a final model's
with ``--save-replay-buffer``), where there is one. Its step counter starts at 0, so ``-n`` counts
the steps added and its evaluations and monitor files are its own; ``learning_starts`` applies again
(``learning_starts:0`` trains from the first step). The schedules (epsilon, ``lin_`` learning rates)
go on from the saved agent's env steps instead of starting over (rl-zoo restarts them): a trained
agent is not sent back to epsilon 1. ``config.yml``'s ``trained_agent`` names where the run started.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

from sb3_mqf.zoo.errors import ZooError, one_line
from sb3_mqf.zoo.run_folder import REPLAY_BUFFER, REPLAY_BUFFER_PREV, RunFolder

__all__ = ["ContinuedSchedule", "check_start", "continue_schedules", "origin", "run_mismatch", "start_from"]

#: the model's schedules that :func:`continue_schedules` moves on (those a class has)
_SCHEDULES = ("lr_schedule", "exploration_schedule", "critic_lr_schedule")


def _model_file(path: str) -> tuple[Path, dict[str, Any] | None]:
    """The model zip ``-i PATH`` names (a run folder: its final model) and the config of its run folder."""
    given = Path(path)
    if given.is_dir():
        run = RunFolder(given)
        if not run.is_run():
            raise ZooError(f"-i {path}: not a run folder (no config.yml) nor a model .zip; pass either")
        config = run.load_config()
        model = run.model(str(config["env"]))
        if not model.is_file():
            raise ZooError(
                f"-i {path}: the run has no final model {model.name} (status {config.get('status')}); "
                f"pass one of its checkpoints, e.g. -i {run.checkpoint}"
            )
        return model, config
    if not given.is_file() or given.suffix != ".zip":
        raise ZooError(f"-i {path}: no such model .zip or run folder; pass a model file or a run folder")
    folder = RunFolder(given.parent)
    return given, folder.load_config() if folder.is_run() else None


def run_mismatch(config: dict[str, Any], algo: str | None, env_id: str | None) -> tuple[str, str, str] | None:
    """The first of ``algo`` and ``env_id`` (``None``: not given) that is not the run's:
    ``(key, the run's value, the given one)``, the key being the flag's name too."""
    for key, given in (("algo", algo), ("env", env_id)):
        if given and str(config.get(key)) != given:
            return key, str(config.get(key)), given
    return None


def origin(path: str, algo: str, env_id: str) -> dict[str, Any]:
    """Where ``-i PATH`` starts a run of ``algo`` on ``env_id``: the model file, its SB3 step counter,
    its run folder and the replay buffer of the same step beside it (``None`` where there is none).

    :raises ZooError: no such file, or a model of another algorithm or env (one line)
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    from sb3_mqf.zoo.algos import get_algo
    from sb3_mqf.zoo.replay_buffer import buffer_steps

    model, config = _model_file(path)
    mismatch = run_mismatch(config, algo, env_id) if config is not None else None
    if mismatch is not None:
        key, found, given = mismatch
        raise ZooError(
            f"-i {path}: a run of {key} {found}, not {given}; pass --{key} {found} "
            "(a saved agent continues on its own algorithm and env)"
        )
    try:
        data, _, _ = load_from_zip_file(model, device="cpu", load_data=True)
    except Exception as exc:  # SB3 raises BadZipFile, KeyError, pickle errors...
        raise ZooError(
            f"-i {model}: not a readable model ({one_line(exc)}); start from another file of the run "
            "(checkpoint.zip, best_model.zip) or a fresh run"
        ) from None
    data = data or {}
    expected = get_algo(algo).load_class().__name__
    saved_by = data.get("saved_by", expected)
    if saved_by != expected:
        raise ZooError(f"-i {model}: was saved by {saved_by}, and --algo {algo} trains {expected}")
    steps = int(data.get("num_timesteps", 0))
    buffers = [model.parent / name for name in (REPLAY_BUFFER, REPLAY_BUFFER_PREV)]
    buffer = next((b for b in buffers if b.is_file() and _steps_or_none(buffer_steps, b) == steps), None)
    return {
        "path": str(model.resolve()),
        "run": str(model.parent.resolve()) if config is not None else None,
        "n_agents": None if config is None else config.get("n_agents"),
        "sb3_timesteps": steps,
        "replay_buffer": None if buffer is None else str(buffer.resolve()),
    }


def _steps_or_none(read: Any, path: Path) -> int | None:
    try:
        return int(read(path))
    except ZooError:  # a damaged buffer is not this model's
        return None


def start_from(model: Any, start: dict[str, Any], venv: Any) -> None:
    """Give a freshly built ``model`` the saved agent's weights, optimiser state, torch variables and
    replay buffer (``start`` as :func:`origin` returns it).

    :raises ZooError: a model of other spaces, agents or networks, or a buffer of another shape
    """
    from stable_baselines3.common.save_util import load_from_zip_file, recursive_setattr
    from stable_baselines3.common.utils import check_for_correct_spaces

    from sb3_mqf.zoo.replay_buffer import load_replay_buffer

    path = start["path"]
    n_agents = int(getattr(venv, "n_agents", 1))
    if start.get("n_agents") is not None and int(start["n_agents"]) != n_agents:
        raise ZooError(
            f"-i {path}: trained with {start['n_agents']} agents, this env has {n_agents}; give the "
            "origin's --env-kwargs"
        )
    try:
        data, params, variables = load_from_zip_file(path, device=model.device)
        check_for_correct_spaces(venv, data["observation_space"], data["action_space"])  # type: ignore[index]
        model.set_parameters(params, exact_match=True, device=model.device)
        for name, value in (variables or {}).items():
            if value is not None:
                recursive_setattr(model, f"{name}.data", value.data)
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:  # spaces (ValueError), state-dict shapes (RuntimeError), missing keys...
        raise ZooError(
            f"-i {path}: does not fit this run ({one_line(exc)}); give the origin's --env-kwargs and "
            "policy_kwargs"
        ) from None
    buffer = start.get("replay_buffer")
    if buffer is not None and getattr(model, "replay_buffer", None) is not None:
        try:
            load_replay_buffer(model.replay_buffer, buffer)
        except ZooError as exc:
            raise ZooError(
                f"-i {path}: its replay buffer {buffer} does not fit this run's ({exc}); give the origin's "
                "buffer_size and n_envs, or move the buffer away to start with an empty one"
            ) from None


def check_start(
    start: dict[str, Any], algo: str, env_id: str, hyperparams: dict[str, Any], device: str
) -> None:
    """Build the run once and start it from the saved agent, before any folder exists; adds the saved
    agent's ``env_steps`` to ``start``.

    :raises ZooError: as :func:`start_from`
    """
    from sb3_mqf.common.utils import indices_per_copy
    from sb3_mqf.zoo.build import build_model, build_vec_envs

    venv, eval_env = build_vec_envs(algo, env_id, hyperparams, seed=0)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = build_model(algo, hyperparams, venv, seed=0, device=device)
        start_from(model, start, venv)
        start["env_steps"] = int(start["sb3_timesteps"]) // indices_per_copy(venv)
    finally:
        venv.close()
        eval_env.close()


class ContinuedSchedule:
    """``schedule`` read ``shift`` budgets later: at this run's step ``t`` it is where a run that had
    done the saved agent's steps first would be at ``t``.

    :param schedule: an SB3 schedule (progress remaining -> value)
    :param shift: the saved agent's env steps over this run's budget
    """

    def __init__(self, schedule: Any, shift: float):
        self.schedule = schedule
        self.shift = float(shift)

    def __call__(self, progress_remaining: float) -> Any:
        return self.schedule(progress_remaining - self.shift)


def continue_schedules(model: Any, env_steps: int, hyperparams: dict[str, Any]) -> None:
    """Move ``model``'s schedules on by the saved agent's ``env_steps`` (again after a resume, which
    rebuilds them; a schedule moved on already is not moved twice)."""
    shift = int(env_steps) / int(hyperparams["n_timesteps"])
    for name in _SCHEDULES:
        schedule = getattr(model, name, None)
        if schedule is None:
            continue
        base = schedule.schedule if isinstance(schedule, ContinuedSchedule) else schedule
        setattr(model, name, ContinuedSchedule(base, shift))
