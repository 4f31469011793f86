"""One training job: a run folder trained to its budget, or continued from its checkpoint.

:func:`run_job` holds the run's lock (:meth:`~sb3_mqf.zoo.run_folder.RunFolder.lock`) throughout
and reads top to bottom: build the model and its envs (or load the run's checkpoint), start the
run's config (or bring the run's own up to this job), learn, finish.
``config.yml``'s ``status`` says ``running`` while the job trains,
``interrupted`` after Ctrl-C (which saves the model, a checkpoint and the
replay buffer first) and ``complete`` once the run reached its budget,
written after everything else (``stopped`` when a callback of the YAML's
``callback`` key ended training early, resumable). A resumed job starts from the latest good
checkpoint (:meth:`~sb3_mqf.zoo.run_folder.RunFolder.load_for_resume`) and drops the monitor rows and
evaluations logged after it. A new run that fails with a user error before
its first checkpoint removes its folder.
"""

from __future__ import annotations

import contextlib
import os
import platform
import shutil
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sb3_mqf.zoo.algos import get_algo, method_label
from sb3_mqf.zoo.build import apply_schedules, build_model, build_vec_envs, memory_error
from sb3_mqf.zoo.errors import RunFailedError, ZooError, one_line
from sb3_mqf.zoo.hyperparams import schedule_lengths, to_sb3_timesteps
from sb3_mqf.zoo.run_folder import TRACEBACK, RunFolder, env_folder_name
from sb3_mqf.zoo.runs import run_number
from sb3_mqf.zoo.trained_agent import continue_schedules, start_from

__all__ = ["INTERRUPTED", "TrainJob", "run_job", "tensorboard_folder"]

#: Exit status of a run stopped by Ctrl-C (the shell's convention for SIGINT).
INTERRUPTED = 130


@dataclass
class TrainJob:
    """Everything one training process needs (picklable, for ``--n-jobs``).

    :param algo: registered algorithm name
    :param env_id: env id
    :param seed: the run's seed
    :param run_dir: the run folder (created by :func:`~sb3_mqf.zoo.runs.allocate_run_dirs`)
    :param hyperparams: the merged entry, environment-step units
    :param conf_file: the YAML file the entry came from
    :param conf_entry: the entry's key in it (the env id, or ``default``)
    :param eval_freq: evaluation period in environment steps (<= 0: final evaluation only)
    :param eval_episodes: episodes per evaluation
    :param save_freq: checkpoint period in environment steps (``None``: on Ctrl-C and at the end only)
    :param keep_checkpoints: also keep the last K checkpoints as ``rl_model_<N>_steps.zip`` (0: all;
        ``None``: the rotating ``checkpoint.zip`` only)
    :param tensorboard_log: SB3's ``tensorboard_log`` folder (``None``: off), see :func:`tensorboard_folder`
    :param device: torch device
    :param progress: show a progress bar in environment steps
    :param progress_position: the bar's line among those of parallel jobs
    :param verbose: SB3 verbosity (1 also prints each evaluation)
    :param log_interval: episodes between SB3's rollout logs (-1: the algorithm's default)
    :param save_replay_buffer: keep the replay buffer after a completed run
    :param n_threads: torch threads of this process (``None``: torch's default)
    :param command: the command line, for the config
    :param callbacks: extra SB3 callbacks (in-process runs only; tests use it to interrupt a run); the
        YAML's ``callback`` key (in ``hyperparams``) names those of any run
    :param label: the run's name in plots and reports (``--label``, a variant's name); ``None``: the
        method's, from the algorithm and its settings (:func:`~sb3_mqf.zoo.algos.method_label`)
    :param tracking: experiment trackers (``--track``): tracker -> settings, see
        :func:`~sb3_mqf.zoo.tracking.tracking_settings`
    :param vec_env: ``dummy`` (every env copy in this process) or ``subproc`` (one process per copy)
    :param trained_agent: the saved agent the run starts from (``-i``), as
        :func:`~sb3_mqf.zoo.trained_agent.origin` and :func:`~sb3_mqf.zoo.trained_agent.check_start`
        describe it; ``None``: a fresh model
    """

    algo: str
    env_id: str
    seed: int
    run_dir: str
    hyperparams: dict[str, Any]
    conf_file: str
    conf_entry: str | None = None
    eval_freq: int = 10_000
    eval_episodes: int = 10
    save_freq: int | None = None
    keep_checkpoints: int | None = None
    tensorboard_log: str | None = None
    device: str = "auto"
    progress: bool = False
    progress_position: int = 0
    verbose: int = 1
    log_interval: int = -1
    save_replay_buffer: bool = False
    n_threads: int | None = None
    command: str = ""
    callbacks: list[Any] = field(default_factory=list)
    tracking: dict[str, dict[str, Any]] = field(default_factory=dict)
    label: str | None = None
    vec_env: str = "dummy"
    trained_agent: dict[str, Any] | None = None


def check_job_options(eval_episodes: int, save_freq: int | None) -> None:
    """Refuse ``--eval-episodes`` and ``--save-freq`` values no job can run with (train and sweep alike).

    :raises ZooError: one line naming the flag and the value
    """
    if eval_episodes < 1:
        raise ZooError(f"--eval-episodes must be >= 1, got {eval_episodes}")
    if save_freq is not None and save_freq <= 0:
        raise ZooError(f"--save-freq must be positive, got {save_freq}")


def tensorboard_folder(flag: str | None, run_dir: Path, env_id: str) -> str | None:
    """SB3's ``tensorboard_log`` for ``-tb``: off (``None``), ``<run_dir>/tb`` (bare ``-tb``) or ``<DIR>/<env_id>``.

    ``-tb DIR`` keeps rl-zoo's layout (``DIR/<env_id>/<algo>_<n>/``), bare
    ``-tb`` keeps the events inside the run folder.
    """
    if flag is None:
        return None
    return str(run_dir / "tb") if flag == "" else str(Path(flag) / env_folder_name(env_id))


def _versions() -> dict[str, str]:
    import stable_baselines3
    import torch

    import sb3_mqf

    return {
        "sb3_mqf": sb3_mqf.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": str(torch.__version__),
        "python": platform.python_version(),
    }


def _counts(job: TrainJob, indices_per_copy: int) -> dict[str, dict[str, int | None]]:
    """The job's counts in both units (see :func:`~sb3_mqf.zoo.hyperparams.to_sb3_timesteps`)."""
    hp = job.hyperparams
    env_steps: dict[str, int | None] = {
        "n_timesteps": int(hp["n_timesteps"]),
        "learning_starts": hp.get("learning_starts"),
        "buffer_size": hp.get("buffer_size"),
        "eval_freq": job.eval_freq,
        "save_freq": job.save_freq,
    }
    return {"env_steps": env_steps, "sb3_timesteps": to_sb3_timesteps(env_steps, indices_per_copy)}


def run_job(job: TrainJob, resume: bool = False) -> int:
    """Train one run to its ``n_timesteps`` (or continue it with ``resume``); 0, or 130 if interrupted.

    Holds the run's lock throughout. Ctrl-C (``KeyboardInterrupt``) saves the
    model, a checkpoint and the replay buffer before returning, so ``--resume``
    can continue from there. A new run that fails with a :class:`ZooError`
    before its first checkpoint removes its folder, except one whose loss turned
    non-finite (:class:`RunFailedError`): that folder stays, marked ``status: failed``.

    :raises ZooError: the run is locked by another process, a damaged checkpoint, out of memory, ...
    """
    import torch

    from sb3_mqf.common.utils import indices_per_copy

    run = RunFolder(job.run_dir)
    try:
        with run.lock():
            if job.n_threads is not None:
                torch.set_num_threads(job.n_threads)
            model, venv, eval_env = _build(job, run, resume)
            try:
                per_copy = indices_per_copy(venv)
                config = (
                    _continued_config(job, run, model, per_copy)
                    if resume
                    else _new_config(job, venv, per_copy)
                )
                if config is None:  # a resumed run at its budget already
                    return 0
                # The update ratio in SB3's units (VecEnv steps), as updates_per_vec_step converted it.
                config["sb3_updates"] = {
                    "train_freq": [int(model.train_freq.frequency), model.train_freq.unit.value],
                    "gradient_steps": int(model.gradient_steps),
                    "n_copies": int(venv.num_envs) // per_copy,
                }
                return _learn(job, run, resume, model, eval_env, config, per_copy)
            finally:
                venv.close()
                eval_env.close()
    except ZooError as exc:
        if not resume and not run.checkpoint.exists() and not isinstance(exc, RunFailedError):
            shutil.rmtree(run.path, ignore_errors=True)
        raise


def _build(job: TrainJob, run: RunFolder, resume: bool) -> tuple[Any, Any, Any]:
    """``(model, venv, eval_env)``: a new model on new envs, or the run's latest good checkpoint."""
    cls = get_algo(job.algo).load_class()
    if resume:
        run.remove_temporaries()  # of a killed process: nobody else writes here while we hold the lock
        # A resumed run reseeds its envs with seed + steps done, so it does not replay its first episodes.
        model, venv, eval_env = run.load_for_resume(
            cls,
            lambda steps: build_vec_envs(
                job.algo, job.env_id, job.hyperparams, job.seed + steps, job.vec_env
            ),
            device=job.device,
            tensorboard_log=job.tensorboard_log,
        )
        apply_schedules(model, job.hyperparams)  # their lengths in env steps, whatever the new budget
        if job.trained_agent is not None:
            continue_schedules(model, job.trained_agent["env_steps"], job.hyperparams)
        return model, venv, eval_env
    venv, eval_env = build_vec_envs(job.algo, job.env_id, job.hyperparams, job.seed, job.vec_env)
    try:
        model = build_model(
            job.algo, job.hyperparams, venv, job.seed, job.device, job.tensorboard_log, job.verbose
        )
        if job.trained_agent is not None:
            start_from(model, job.trained_agent, venv)
            continue_schedules(model, job.trained_agent["env_steps"], job.hyperparams)
    except BaseException:
        venv.close()
        eval_env.close()
        raise
    return model, venv, eval_env


def _new_config(job: TrainJob, venv: Any, per_copy: int) -> dict[str, Any]:
    number, uuid = run_number(job.run_dir)
    return {
        "algo": job.algo,
        "label": job.label or method_label(job.algo, job.hyperparams),
        "label_given": job.label is not None,
        "env": job.env_id,
        "env_folder": env_folder_name(job.env_id),
        "seed": job.seed,
        "run": number,
        **({"uuid": uuid} if uuid else {}),
        **({"trained_agent": dict(job.trained_agent)} if job.trained_agent else {}),
        "vec_env": job.vec_env,
        "layout": getattr(venv, "layout", "single"),
        "n_agents": int(getattr(venv, "n_agents", 1)),
        "indices_per_copy": per_copy,
        "conf_file": str(job.conf_file),
        "conf_entry": job.conf_entry or job.env_id,
        "hyperparams": job.hyperparams,
        "schedules": schedule_lengths(job.hyperparams),
        "timesteps": _counts(job, per_copy),
        "keep_checkpoints": job.keep_checkpoints,
        "eval_episodes": job.eval_episodes,
        "device": job.device,
        "tensorboard_log": job.tensorboard_log,
        "command": job.command,
        "versions": _versions(),
    }


def _continued_config(job: TrainJob, run: RunFolder, model: Any, per_copy: int) -> dict[str, Any] | None:
    """The run's own config brought up to this job (budget, hyperparameters, a ``resumed`` entry);
    ``None`` when the run is at its budget already (finished here if it stopped before its end)."""
    config = run.load_config()
    counts = _counts(job, per_copy)
    done = int(model.num_timesteps) // per_copy
    budget = int(job.hyperparams["n_timesteps"])
    if budget < done:
        raise ZooError(
            f"-n {budget} is below the {done} env steps {run} has trained; pass -n >= {done} (or leave -n out)"
        )
    if int(counts["sb3_timesteps"]["n_timesteps"]) <= int(model.num_timesteps):  # type: ignore[arg-type]
        if config.get("status") != "complete":  # stopped between its last checkpoint and the end
            _finish(job, run, model, config)
        print(f"{run}: already at {done} env steps, nothing to do")
        return None
    from sb3_mqf.zoo.monitors import read_monitors

    # Everything a resume rewrites (monitors, evaluations) is read before anything is written.
    read_monitors(run)
    run.read_evaluations(up_to=0)
    config["hyperparams"] = job.hyperparams
    config["schedules"] = schedule_lengths(job.hyperparams)
    config["timesteps"] = counts
    config["vec_env"] = job.vec_env
    config.setdefault("resumed", []).append({"from_env_steps": done, "command": job.command})
    return config


def _learn(
    job: TrainJob,
    run: RunFolder,
    resume: bool,
    model: Any,
    eval_env: Any,
    config: dict[str, Any],
    per_copy: int,
) -> int:
    """Train ``model`` to the budget with the run's callbacks, its tracker (``--track``) around them."""
    from sb3_mqf.zoo.callbacks import AtomicCheckpointCallback, GreedyEvalCallback, make_callbacks
    from sb3_mqf.zoo.tracking import open_tracking

    sb3 = config["timesteps"]["sb3_timesteps"]
    user_callbacks = make_callbacks(job.hyperparams.get("callback"))  # before anything is written
    tracker = open_tracking(job.tracking, config, run.path, per_copy, job.verbose) if job.tracking else None
    config["status"] = "running"
    try:
        run.write_config(config)
        evaluation = GreedyEvalCallback(
            eval_env,
            run,
            int(sb3["eval_freq"] or 0),
            job.eval_episodes,
            verbose=job.verbose,
            label=f"{job.algo} {job.env_id} seed {job.seed}: ",
        )
        callbacks: list[Any] = [evaluation, *job.callbacks, *user_callbacks]
        if tracker is not None:
            callbacks.insert(0, tracker.callback())  # first: the others log through the logger it extends
        if sb3["save_freq"]:
            callbacks.append(AtomicCheckpointCallback(run, int(sb3["save_freq"]), job.keep_checkpoints))
        code = _learn_to_the_end(job, run, resume, model, config, callbacks, per_copy)
        if tracker is not None and config["status"] == "complete" and evaluation.sb3_timesteps:
            tracker.log_final(evaluation.evaluations[-1], evaluation.sb3_timesteps[-1] // per_copy)
    except BaseException:
        if tracker is not None:
            tracker.finish("failed")
        raise
    if tracker is not None:
        tracker.finish(str(config["status"]))
    return code


def _learn_to_the_end(
    job: TrainJob,
    run: RunFolder,
    resume: bool,
    model: Any,
    config: dict[str, Any],
    callbacks: list[Any],
    per_copy: int,
) -> int:
    """Train ``model`` to the job's budget with ``callbacks`` (and the monitor files), and record how it ended
    in ``config.yml``'s ``status``."""
    from sb3_mqf.common.vec_env.parallel_env import NonFiniteEnvError
    from sb3_mqf.zoo.callbacks import EnvStepLogging, EnvStepProgressBar
    from sb3_mqf.zoo.monitors import MonitorCallback, trim_monitors

    model_path = run.model(job.env_id)
    budget = int(config["timesteps"]["sb3_timesteps"]["n_timesteps"])
    remaining = budget - int(model.num_timesteps)
    # Episodes logged after the checkpoint (by a killed run) are played again: drop their rows.
    monitor = MonitorCallback(run, job.env_id, resumed=trim_monitors(run, model.num_timesteps))
    learn_kwargs: dict[str, Any] = {"tb_log_name": job.algo}
    bar = None
    if job.progress:
        label = f"{job.algo} {job.env_id} seed {job.seed}"
        bar = EnvStepProgressBar(budget // per_copy, label, job.progress_position)
        callbacks = [*callbacks, bar]
    started = time.monotonic()
    if job.log_interval > 0:
        learn_kwargs["log_interval"] = job.log_interval
    try:
        model.learn(
            remaining,
            callback=[EnvStepLogging(), monitor, *callbacks],
            reset_num_timesteps=not resume,
            **learn_kwargs,
        )
    except KeyboardInterrupt:
        run.save_checkpoint(model, model_path)
        _add_training_time(config, started)
        config["status"] = "interrupted"
        run.write_config(config)
        print(
            f"\ninterrupted at {model.num_timesteps // per_copy} env steps: model saved to {model_path}; "
            f"continue with: sb3-mqf train --resume {run}",
            file=sys.stderr,
        )
        return INTERRUPTED
    except (FloatingPointError, NonFiniteEnvError) as exc:  # NaN in the loss or the env: say so and stop
        _add_training_time(config, started)
        config["status"] = "failed"
        run.write_config(config)
        raise RunFailedError(
            f"{run}: {exc}; the run is marked failed (lower learning_rate or check the env)"
        ) from None
    except OSError as exc:  # a full disk, a folder made read-only: resumable from the last checkpoint
        config["status"] = "stopped"
        config["stopped_by"] = " ".join(str(exc).split())
        # The disk may still be full; then a lock-less `running` reads as stopped.
        with contextlib.suppress(OSError):
            run.write_config(config)
        raise
    except Exception as exc:  # the env, a callback or the algorithm raised: keep why, and where
        error = (
            memory_error(exc, job.hyperparams, "training")
            if isinstance(exc, (RuntimeError, MemoryError))
            else None
        )
        if error is not None:
            raise error from None
        _add_training_time(config, started)
        config["status"] = "failed"
        config["failed_by"] = one_line(exc)
        run.traceback.write_text(traceback.format_exc())
        run.write_config(config)
        raise RunFailedError(
            f"{run}: training raised {config['failed_by']}; the run is marked failed, its traceback "
            f"in {TRACEBACK} there"
        ) from None
    finally:
        monitor.close()
        if bar is not None:
            bar.close()
    _add_training_time(config, started)
    if int(model.num_timesteps) < budget:  # a callback returned False
        done = model.num_timesteps // per_copy
        run.save_checkpoint(model, model_path)
        config["status"] = "stopped"
        config["stopped_by"] = f"a callback ended training at {done} env steps"
        run.write_config(config)
        print(
            f"{run}: a callback ended training at {done} env steps; model saved to {model_path}; "
            f"continue with: sb3-mqf train --resume {run}"
        )
        return 0
    _finish(job, run, model, config)
    print(f"{run}: trained {model.num_timesteps // per_copy} env steps; model saved to {model_path}")
    return 0


def _add_training_time(config: dict[str, Any], started: float) -> None:
    """Add this session's wall-clock seconds of ``learn`` (evaluations included) to the run's total,
    and name the machine, so that runs' durations can be compared (or not) across hosts."""
    config["training_seconds"] = round(
        float(config.get("training_seconds", 0.0)) + time.monotonic() - started, 1
    )
    import torch

    config["machine"] = {
        "host": platform.node(),
        "cpus": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
    }


def _finish(job: TrainJob, run: RunFolder, model: Any, config: dict[str, Any]) -> None:
    """Save the final model and checkpoint, drop the replay buffers, and mark the run complete (last)."""
    run.save_checkpoint(model, run.model(job.env_id), replay_buffer=job.save_replay_buffer)
    if not job.save_replay_buffer:
        run.discard_replay_buffers()
    config["status"] = "complete"
    run.write_config(config)
