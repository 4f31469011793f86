"""``sb3-mqf train``: run training jobs, one per seed, in this process or in parallel processes.

Every job (:mod:`sb3_mqf.zoo.job`) trains one run folder
(:mod:`sb3_mqf.zoo.run_folder` describes its files) to its budget, or
continues one with ``--resume``. Everything the command line decides is
checked, and the model built once, before any folder is created or any
file rewritten.
"""

from __future__ import annotations

import importlib.util
import multiprocessing
import os
import random
import sys
from concurrent.futures import ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from tqdm import tqdm

from sb3_mqf.zoo.build import EVAL_SEED_OFFSET, check_buildable, check_counts, prepare
from sb3_mqf.zoo.callbacks import check_callback_trust
from sb3_mqf.zoo.env_ids import check_run_env
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.hyperparams import entry_key, rebudget
from sb3_mqf.zoo.job import INTERRUPTED, TrainJob, run_job, tensorboard_folder
from sb3_mqf.zoo.run_folder import CHECKPOINT, RunFolder
from sb3_mqf.zoo.runs import allocate_run_dirs, find_run, latest_run_of_each_seed
from sb3_mqf.zoo.tracking import tracking_settings
from sb3_mqf.zoo.trained_agent import check_start, origin, run_mismatch

__all__ = [
    "INTERRUPTED",
    "TrainJob",
    "check_tensorboard",
    "resume_run",
    "run_job",
    "tensorboard_folder",
    "train",
]


#: The evaluation defaults of a new run (a resumed run keeps those of its config.yml).
EVAL_FREQ = 10_000
EVAL_EPISODES = 10


def check_tensorboard(flag: str | None) -> None:
    """Refuse ``-tb`` when TensorBoard is not installed, or at a path that is a file (SB3 would fail
    once training starts)."""
    if flag is not None and importlib.util.find_spec("tensorboard") is None:
        raise ZooError(
            "-tb needs TensorBoard, which is not installed: pip install tensorboard (or pip install -e '.[dev]')"
        )
    if flag is not None and Path(flag).exists() and not Path(flag).is_dir():
        raise ZooError(f"-tb {flag}: is a file, not a folder for TensorBoard logs; name a folder")


def _run_in_worker(job: TrainJob, resume: bool) -> tuple[int, str | None]:
    """Process-pool entry point: errors come back as one-line messages, not tracebacks."""
    try:
        return run_job(job, resume), None
    except ZooError as exc:
        return 2, str(exc)
    except KeyboardInterrupt:
        return INTERRUPTED, None


def _status_of(run_dir: str) -> str:
    """A run's ``status`` once its job has ended, or why it has none."""
    try:
        return str(RunFolder(run_dir).load_config().get("status"))
    except ZooError:
        return "no config (removed or never written)"


def _run_all(jobs: list[TrainJob], n_jobs: int, resume: bool) -> int:
    if n_jobs <= 1 or len(jobs) == 1:
        codes = [run_job(job, resume) for job in jobs]
        return max(codes, default=0)
    for position, job in enumerate(jobs):
        if job.n_threads is None:  # torch's default, shared out among the parallel jobs
            job.n_threads = max(1, (os.cpu_count() or 1) // n_jobs)
        job.progress_position = position % n_jobs  # one line per running job
    # spawn, not fork: forking a process that already ran torch can deadlock its thread pools.
    context = multiprocessing.get_context("spawn")
    lock = context.RLock()  # tqdm's: the workers' bars redraw their own lines without tearing each other's
    with ProcessPoolExecutor(
        max_workers=n_jobs, mp_context=context, initializer=tqdm.set_lock, initargs=(lock,)
    ) as pool:
        futures = [pool.submit(_run_in_worker, job, resume) for job in jobs]
        try:
            results = [future.result() for future in futures]
        except KeyboardInterrupt:
            # A terminal's Ctrl-C reaches the workers too (one process group) and each saves its run;
            # a signal to this process alone does not, and they train on. Start no more, and say
            # what each run came to.
            for future in futures:
                future.cancel()
            print("\ninterrupted: waiting for the running jobs to save or finish", file=sys.stderr)
            for job, future in zip(jobs, futures, strict=True):
                if not future.cancelled():
                    wait([future])  # a second Ctrl-C stops waiting
                state = "not started" if future.cancelled() else _status_of(job.run_dir)
                print(f"  {job.run_dir}: {state}", file=sys.stderr)
            print("continue the unfinished ones with sb3-mqf train --resume RUN_DIR", file=sys.stderr)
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
    threads = getattr(args, "num_threads", 1)
    if threads < 0:
        raise ZooError(f"--num-threads must be >= 0 (0: torch's default), got {threads}")
    # A resumed run keeps its config's --vec-env unless the command names one.
    vec_env = getattr(args, "vec_env", None) or run.pop("vec_env", None) or "dummy"
    run.pop("vec_env", None)
    return TrainJob(
        **run,
        n_threads=threads or None,
        device=args.device,
        progress=args.progress,
        verbose=args.verbose,
        log_interval=args.log_interval,
        save_replay_buffer=args.save_replay_buffer,
        command=command,
        callbacks=list(getattr(args, "callbacks", None) or []),
        vec_env=vec_env,
    )


def refuse_start_options(args: Any) -> None:
    """A resumed run trains on the settings of its config.yml: refuse the flags that would be ignored."""
    get = vars(args).get
    given = [
        ("--hyperparams", bool(get("hyperparams"))),
        ("--conf-file", get("conf_file") is not None),
        ("--save-freq", get("save_freq") is not None),
        ("--eval-freq", get("eval_freq", EVAL_FREQ) != EVAL_FREQ),
        ("--eval-episodes", get("eval_episodes", EVAL_EPISODES) != EVAL_EPISODES),
        # without RUN_DIR, --seed / --seeds pick the runs to resume
        ("--seed", bool(get("resume")) and get("seed", -1) != -1),
        ("--seeds", bool(get("resume")) and bool(get("seeds"))),
    ]
    flags = [flag for flag, present in given if present]
    if flags:
        raise ZooError(
            f"{', '.join(flags)}: set when a run starts; a resumed run keeps those of its config.yml "
            "(to change them, start a new run from it: -i RUN_DIR)"
        )


def train(args: Any) -> int:
    """Run ``sb3-mqf train`` from parsed arguments (see :func:`sb3_mqf.zoo.cli.build_parser`)."""
    command = "sb3-mqf train " + " ".join(args.argv) if getattr(args, "argv", None) else "sb3-mqf train"
    if args.resume is not None:
        refuse_start_options(args)
        return resume_run(args, command)
    seeds = list(args.seeds) if args.seeds else [args.seed]
    if any(s < -1 for s in seeds):
        raise ZooError(f"seed {min(seeds)}: a seed is >= 0, or -1 to draw one (saved in config.yml)")
    repeated = sorted({s for s in seeds if s >= 0 and seeds.count(s) > 1})
    if repeated:
        raise ZooError(
            f"--seeds repeats {', '.join(map(str, repeated))}: runs of one seed are the same run; "
            "give each seed once"
        )
    seeds = [s if s >= 0 else random.SystemRandom().randrange(2**31 - EVAL_SEED_OFFSET) for s in seeds]
    overrides = args.hyperparams
    if getattr(args, "n_eval_envs", None) is not None:
        overrides = [*(overrides or []), f"n_eval_envs:{args.n_eval_envs}"]
    hyperparams, path = prepare(
        args.algo,
        args.env,
        overrides,
        args.conf_file,
        args.n_timesteps,
        args.env_kwargs,
        getattr(args, "eval_env_kwargs", None),
    )
    check_tensorboard(args.tensorboard_log)
    tracking = tracking_settings(args)
    vec_env = getattr(args, "vec_env", None) or "dummy"
    check_buildable(args.algo, args.env, hyperparams, args.device, vec_env)  # before any folder exists
    start = None
    if getattr(args, "trained_agent", None):
        start = origin(args.trained_agent, args.algo, args.env)
        check_start(start, args.algo, args.env, hyperparams, args.device)
        buffer = (
            f"its replay buffer {start['replay_buffer']}" if start["replay_buffer"] else "no replay buffer"
        )
        print(f"starting from {start['path']} ({start['env_steps']} env steps; {buffer})")
    run_dirs = allocate_run_dirs(
        args.log_folder, args.algo, args.env, len(seeds), getattr(args, "uuid", False)
    )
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
            conf_entry=entry_key(args.algo, args.env, args.conf_file),
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            save_freq=args.save_freq,
            keep_checkpoints=args.keep_checkpoints,
            tensorboard_log=tensorboard_folder(args.tensorboard_log, run_dir, args.env),
            tracking=tracking,
            label=getattr(args, "label", None),
            trained_agent=start,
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
    ``-n``, which may extend the budget. Everything is checked before any file
    is written.
    """
    if args.n_timesteps is not None and args.n_timesteps <= 0:
        raise ZooError(f"-n/--n-timesteps must be positive, got {args.n_timesteps}")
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
        run = RunFolder(run_dir)
        config = run.load_config()
        mismatch = run_mismatch(config, args.algo, args.env) if args.resume else None
        if mismatch is not None:
            key, found, given = mismatch
            raise ZooError(
                f"--resume {run_dir}: a run of {key} {found}, not {given}; "
                f"drop --{key} (the run's config decides) or resume a run of {given}"
            )
        check_run_env(str(config.get("env", "")), run_dir, getattr(args, "trust_env", False))
        check_callback_trust(
            config["hyperparams"].get("callback"), run_dir, getattr(args, "trust_env", False)
        )
        if config.get("status") == "failed":
            reason = config.get("failed_by", "its loss turned non-finite")
            raise ZooError(
                f"--resume: {run_dir} failed ({reason}); it is kept as the record: start a new run"
            )
        if "timesteps" not in config:
            raise ZooError(f"--resume: {run.config_file} has no timesteps (an older run's): start a new run")
        budget = int(config["timesteps"]["env_steps"]["n_timesteps"])
        if config.get("status") == "complete" and args.n_timesteps in (None, budget):
            print(f"{run_dir}: complete at {budget} env steps, nothing to do")  # nothing to load either
            continue
        if not run.resume_candidates():
            raise ZooError(f"--resume: {run_dir} has no {CHECKPOINT} to continue from")
        hyperparams = dict(config["hyperparams"])
        if args.n_timesteps is not None:
            rebudget(hyperparams, int(args.n_timesteps))  # schedules keep their lengths in env steps
        check_counts(hyperparams, config["env"], run.config_file, {"n_timesteps": "-n/--n-timesteps"})
        check_tensorboard(config.get("tensorboard_log"))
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
                conf_entry=config.get("conf_entry"),
                eval_freq=int(steps["eval_freq"] or 0),
                eval_episodes=int(config["eval_episodes"]),
                save_freq=steps["save_freq"],
                keep_checkpoints=config.get("keep_checkpoints"),
                tensorboard_log=config.get("tensorboard_log"),
                tracking=tracking_settings(args, config.get("tracking"), run_dir),
                trained_agent=config.get("trained_agent"),
                vec_env=config.get("vec_env"),
            )
        )
    return _run_all(jobs, args.n_jobs, resume=True) if jobs else 0
