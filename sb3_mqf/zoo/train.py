"""``sb3-mqf train``: run training jobs, one per seed, in this process or in parallel processes.

Every job trains one run folder (:mod:`sb3_mqf.zoo.run_folder` describes its
files) to its budget, or continues one with ``--resume``; Ctrl-C saves the
model, a checkpoint and the replay buffer first.
"""

from __future__ import annotations

import multiprocessing
import os
import platform
import random
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sb3_mqf.zoo.algos import get_algo, method_label
from sb3_mqf.zoo.build import EVAL_SEED_OFFSET, build_model, make_envs, prepare
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.hyperparams import to_sb3_timesteps
from sb3_mqf.zoo.run_folder import (
    CHECKPOINT,
    REPLAY_BUFFER,
    allocate_run_dirs,
    find_run,
    latest_run_of_each_seed,
    load_config,
    model_file,
    save_checkpoint,
    write_config,
)

__all__ = ["INTERRUPTED", "TrainJob", "resume_run", "run_job", "tensorboard_folder", "train"]

#: Exit status of a run stopped by Ctrl-C (the shell's convention for SIGINT).
INTERRUPTED = 130


@dataclass
class TrainJob:
    """Everything one training process needs (picklable, for ``--n-jobs``).

    :param algo: registered algorithm name
    :param env_id: env id
    :param seed: the run's seed
    :param run_dir: the run folder (created by :func:`~sb3_mqf.zoo.run_folder.allocate_run_dirs`)
    :param hyperparams: the merged entry, environment-step units
    :param conf_file: the YAML file the entry came from
    :param eval_freq: evaluation period in environment steps (<= 0: final evaluation only)
    :param eval_episodes: episodes per evaluation
    :param save_freq: checkpoint period in environment steps (``None``: on Ctrl-C and at the end only)
    :param tensorboard_log: SB3's ``tensorboard_log`` folder (``None``: off), see :func:`tensorboard_folder`
    :param device: torch device
    :param progress: show SB3's progress bar
    :param verbose: SB3 verbosity (1 also prints each evaluation)
    :param log_interval: episodes between SB3's rollout logs (-1: the algorithm's default)
    :param save_replay_buffer: keep the replay buffer after a completed run
    :param n_threads: torch threads of this process (``None``: torch's default)
    :param command: the command line, for the config
    :param callbacks: extra SB3 callbacks (in-process runs only; tests use it to interrupt a run)
    """

    algo: str
    env_id: str
    seed: int
    run_dir: str
    hyperparams: dict[str, Any]
    conf_file: str
    eval_freq: int = 10_000
    eval_episodes: int = 10
    save_freq: int | None = None
    tensorboard_log: str | None = None
    device: str = "auto"
    progress: bool = False
    verbose: int = 1
    log_interval: int = -1
    save_replay_buffer: bool = False
    n_threads: int | None = None
    command: str = ""
    callbacks: list[Any] = field(default_factory=list)


def tensorboard_folder(flag: str | None, run_dir: Path, env_id: str) -> str | None:
    """SB3's ``tensorboard_log`` for ``-tb``: off (``None``), ``<run_dir>/tb`` (bare ``-tb``) or ``<DIR>/<env_id>``.

    ``-tb DIR`` keeps rl-zoo's layout (``DIR/<env_id>/<algo>_<n>/``), bare
    ``-tb`` keeps the events inside the run folder.
    """
    if flag is None:
        return None
    return str(run_dir / "tb") if flag == "" else str(Path(flag) / env_id)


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


def _new_config(job: TrainJob, venv: Any, per_copy: int, counts: dict[str, Any]) -> dict[str, Any]:
    return {
        "algo": job.algo,
        "label": method_label(job.algo, job.hyperparams),
        "env": job.env_id,
        "seed": job.seed,
        "run": Path(job.run_dir).name.rsplit("_", 1)[-1],
        "layout": getattr(venv, "layout", "single"),
        "n_agents": int(getattr(venv, "n_agents", 1)),
        "indices_per_copy": per_copy,
        "conf_file": str(job.conf_file),
        "hyperparams": job.hyperparams,
        "timesteps": counts,
        "eval_episodes": job.eval_episodes,
        "device": job.device,
        "tensorboard_log": job.tensorboard_log,
        "command": job.command,
        "versions": _versions(),
    }


def run_job(job: TrainJob, resume: bool = False) -> int:
    """Train one run to its ``n_timesteps`` (or continue it with ``resume``); 0, or 130 if interrupted.

    Ctrl-C (``KeyboardInterrupt``) saves the model, a checkpoint and the replay
    buffer before returning, so ``--resume`` can continue from there.
    """
    import torch

    from sb3_mqf.common.utils import indices_per_copy
    from sb3_mqf.zoo.callbacks import AtomicCheckpointCallback, GreedyEvalCallback, MonitorCallback

    if job.n_threads is not None:
        torch.set_num_threads(job.n_threads)
    run_dir = Path(job.run_dir)
    cls = get_algo(job.algo).load_class()
    # A resumed run reseeds its envs with seed + steps done, so it does not replay its first episodes.
    env_seed = job.seed
    checkpoint = run_dir / CHECKPOINT
    if resume:
        from stable_baselines3.common.save_util import load_from_zip_file

        data, _, _ = load_from_zip_file(checkpoint, device="cpu", load_data=True)
        env_seed = job.seed + int(data["num_timesteps"])  # type: ignore[index]
    venv, eval_env = make_envs(job.algo, job.env_id, job.hyperparams, env_seed)
    per_copy = indices_per_copy(venv)
    counts = _counts(job, per_copy)
    sb3 = counts["sb3_timesteps"]
    if resume:
        model = cls.load(checkpoint, env=venv, device=job.device, tensorboard_log=job.tensorboard_log)
        if (run_dir / REPLAY_BUFFER).exists():
            model.load_replay_buffer(run_dir / REPLAY_BUFFER)
        else:
            print(
                f"warning: {run_dir / REPLAY_BUFFER} is missing; continuing with an empty replay buffer",
                file=sys.stderr,
            )
        config = load_config(run_dir)
        config["hyperparams"]["n_timesteps"] = int(job.hyperparams["n_timesteps"])
        config["timesteps"] = counts
        config.setdefault("resumed", []).append(
            {"from_env_steps": int(model.num_timesteps) // per_copy, "command": job.command}
        )
    else:
        model = build_model(
            job.algo, job.hyperparams, venv, job.seed, job.device, job.tensorboard_log, job.verbose
        )
        config = _new_config(job, venv, per_copy, counts)
    write_config(run_dir, config)

    remaining = int(sb3["n_timesteps"]) - int(model.num_timesteps)  # type: ignore[arg-type]
    model_path = run_dir / model_file(job.env_id)
    if remaining <= 0:
        print(f"{run_dir}: already at {model.num_timesteps // per_copy} env steps, nothing to do")
        return 0
    callbacks: list[Any] = [
        MonitorCallback(run_dir, job.env_id, append=resume),
        GreedyEvalCallback(
            eval_env, run_dir, int(sb3["eval_freq"] or 0), job.eval_episodes, verbose=job.verbose
        ),
        *job.callbacks,
    ]
    if sb3["save_freq"]:
        callbacks.append(AtomicCheckpointCallback(run_dir, int(sb3["save_freq"])))
    learn_kwargs: dict[str, Any] = {"tb_log_name": job.algo}
    if job.log_interval > 0:
        learn_kwargs["log_interval"] = job.log_interval
    try:
        model.learn(
            remaining,
            callback=callbacks,
            reset_num_timesteps=not resume,
            progress_bar=job.progress,
            **learn_kwargs,
        )
    except KeyboardInterrupt:
        save_checkpoint(model, run_dir, model_path)
        print(
            f"\ninterrupted at {model.num_timesteps // per_copy} env steps: model saved to {model_path}; "
            f"continue with: sb3-mqf train --resume {run_dir}",
            file=sys.stderr,
        )
        return INTERRUPTED
    finally:
        venv.close()
        eval_env.close()
    save_checkpoint(model, run_dir, model_path)
    if not job.save_replay_buffer:
        (run_dir / REPLAY_BUFFER).unlink(missing_ok=True)
    print(f"{run_dir}: trained {model.num_timesteps // per_copy} env steps; model saved to {model_path}")
    return 0


def _run_in_worker(job: TrainJob, resume: bool) -> tuple[int, str | None]:
    """Process-pool entry point: errors come back as one-line messages, not tracebacks."""
    try:
        return run_job(job, resume), None
    except ZooError as exc:
        return 2, str(exc)
    except KeyboardInterrupt:
        return INTERRUPTED, None


def _run_all(jobs: list[TrainJob], n_jobs: int, resume: bool) -> int:
    if n_jobs <= 1 or len(jobs) == 1:
        codes = [run_job(job, resume) for job in jobs]
        return max(codes, default=0)
    threads = max(1, (os.cpu_count() or 1) // n_jobs)
    for job in jobs:
        job.n_threads, job.progress = threads, False  # progress bars of parallel jobs would interleave
    # spawn, not fork: forking a process that already ran torch can deadlock its thread pools.
    with ProcessPoolExecutor(max_workers=n_jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        try:
            results = list(pool.map(_run_in_worker, jobs, [resume] * len(jobs)))
        except KeyboardInterrupt:
            # Ctrl-C reaches the workers too (one process group); each saves its run before exiting.
            print(
                "\ninterrupted: running jobs save their models; continue them with --resume", file=sys.stderr
            )
            return INTERRUPTED
    code = 0
    for job, (status, message) in zip(jobs, results, strict=True):
        if message is not None:
            print(f"sb3-mqf train: error: {job.run_dir}: {message}", file=sys.stderr)
        code = max(code, status)
    return code


def _job(args: Any, command: str, **run: Any) -> TrainJob:
    """A job of one run (``run``: its algo, env, seed, folder, hyperparameters and evaluation settings)
    with the options of this command line."""
    return TrainJob(
        **run,
        device=args.device,
        progress=args.progress,
        verbose=args.verbose,
        log_interval=args.log_interval,
        save_replay_buffer=args.save_replay_buffer,
        command=command,
        callbacks=list(getattr(args, "callbacks", None) or []),
    )


def train(args: Any) -> int:
    """Run ``sb3-mqf train`` from parsed arguments (see :func:`sb3_mqf.zoo.cli.build_parser`)."""
    command = "sb3-mqf train " + " ".join(args.argv) if getattr(args, "argv", None) else "sb3-mqf train"
    if args.resume is not None:
        return resume_run(args, command)
    seeds = list(args.seeds) if args.seeds else [args.seed]
    seeds = [s if s >= 0 else random.SystemRandom().randrange(2**31 - EVAL_SEED_OFFSET) for s in seeds]
    hyperparams, path = prepare(args.algo, args.env, args.hyperparams, args.conf_file, args.n_timesteps)
    run_dirs = allocate_run_dirs(args.log_folder, args.algo, args.env, len(seeds))
    jobs = [
        _job(
            args,
            command,
            algo=args.algo,
            env_id=args.env,
            seed=seed,
            run_dir=str(run_dir),
            hyperparams=dict(hyperparams),
            conf_file=str(path),
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            save_freq=args.save_freq,
            tensorboard_log=tensorboard_folder(args.tensorboard_log, run_dir, args.env),
        )
        for seed, run_dir in zip(seeds, run_dirs, strict=True)
    ]
    for job in jobs:
        print(f"{job.algo} on {job.env_id}, seed {job.seed}: {job.run_dir}")
    return _run_all(jobs, args.n_jobs, resume=False)


def resume_run(args: Any, command: str) -> int:
    """``train --resume [RUN_DIR]``: continue stopped runs from their checkpoints.

    Without a folder, resumes the latest run of ``--algo`` on ``--env`` (of each
    of ``--seeds`` when given). The run's own config decides everything except
    ``-n``, which may extend the budget.
    """
    if args.resume:
        run_dirs = [Path(args.resume)]
    elif not args.algo or not args.env:
        raise ZooError("--resume without a run folder needs --algo and --env")
    else:
        seeds = list(args.seeds) if args.seeds else ([args.seed] if args.seed >= 0 else None)
        try:
            if seeds:
                run_dirs = latest_run_of_each_seed(args.log_folder, args.algo, args.env, seeds)
            else:
                run_dirs = [find_run(args.log_folder, args.algo, args.env)]
        except ZooError as exc:
            raise ZooError(f"--resume: {exc}") from None
    jobs = []
    for run_dir in run_dirs:
        config = load_config(run_dir)
        if not (run_dir / CHECKPOINT).is_file():
            raise ZooError(f"--resume: {run_dir} has no {CHECKPOINT} to continue from")
        hyperparams = dict(config["hyperparams"])
        if args.n_timesteps is not None:
            hyperparams["n_timesteps"] = int(args.n_timesteps)
        steps = config["timesteps"]["env_steps"]
        jobs.append(
            _job(
                args,
                command,
                algo=config["algo"],
                env_id=config["env"],
                seed=int(config["seed"]),
                run_dir=str(run_dir),
                hyperparams=hyperparams,
                conf_file=config["conf_file"],
                eval_freq=int(steps["eval_freq"] or 0),
                eval_episodes=int(config["eval_episodes"]),
                save_freq=steps["save_freq"],
                tensorboard_log=config.get("tensorboard_log"),
            )
        )
    return _run_all(jobs, args.n_jobs, resume=True)
