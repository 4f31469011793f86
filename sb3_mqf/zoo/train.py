"""``sb3-mqf train``: one run (or several seeds in parallel processes) from a YAML entry.

A run folder is laid out as rl-baselines3-zoo lays it out,
``<log_folder>/<algo>/<env_id>_<run>/``, with ``<run>`` one more than the
largest existing::

    <env_id>.zip          the final model (also written on Ctrl-C)
    config.yml            the exact configuration: hyperparameters in environment steps,
                          the same counts converted to SB3 timesteps, seed, command, versions
    evaluations.npz/.csv  greedy evaluations (see sb3_mqf.zoo.callbacks)
    0.monitor.csv         training episodes of each env copy (SB3's monitor format)
    checkpoint.zip        the latest checkpoint (model + step counter), written atomically
    replay_buffer.pkl     its replay buffer (kept after the end with --save-replay-buffer)
    tb/                   TensorBoard events (with -tb)

Run it as ``sb3-mqf train ...`` or ``python -m sb3_mqf.zoo.train ...``.
"""

from __future__ import annotations

import multiprocessing
import os
import platform
import random
import re
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from sb3_mqf.zoo.algos import get_algo, method_label
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.hyperparams import (
    algo_kwargs,
    load_entry,
    parse_overrides,
    to_sb3_timesteps,
    validate_keys,
)

__all__ = [
    "TrainJob",
    "allocate_run_dirs",
    "build_model",
    "main",
    "prepare",
    "resume_run",
    "run_job",
    "train",
]

CONFIG = "config.yml"
#: The evaluation env of a run with seed ``s`` is seeded ``s + EVAL_SEED_OFFSET``.
EVAL_SEED_OFFSET = 10_000
#: Exit status of a run stopped by Ctrl-C (the shell's convention for SIGINT).
INTERRUPTED = 130


@dataclass
class TrainJob:
    """Everything one training process needs (picklable, for ``--n-jobs``).

    :param algo: registered algorithm name
    :param env_id: env id
    :param seed: the run's seed
    :param run_dir: the run folder (created by :func:`allocate_run_dirs`)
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


# ---------------------------------------------------------------------------
# preparing (everything that can fail on user input, before any folder exists)
# ---------------------------------------------------------------------------


def check_env_id(env_id: str, layout: str, algo: str) -> None:
    """Refuse env ids the algorithm cannot run, listing the valid ones.

    Multi-agent algorithms run the six scenarios; QF runs registered
    gymnasium ids (it is single-agent).
    """
    import gymnasium as gym

    from sb3_mqf.envs.registry import ENV_IDS

    if layout == "single":
        if env_id in ENV_IDS:
            raise ZooError(
                f"{algo} is single-agent and cannot run the multi-agent scenario {env_id!r}; "
                "use iqf, cqf or mqf, or a gymnasium id such as Pendulum-v1"
            )
        if env_id not in gym.envs.registry:
            raise ZooError(
                f"unknown env id {env_id!r}; {algo} runs registered gymnasium ids, e.g. Pendulum-v1"
            )
    elif env_id not in ENV_IDS:
        raise ZooError(f"unknown env id {env_id!r}; valid env ids for {algo}: {', '.join(ENV_IDS)}")


def prepare(
    algo: str,
    env_id: str,
    hyperparams: list[str] | None = None,
    conf_file: str | None = None,
    n_timesteps: int | None = None,
) -> tuple[dict[str, Any], Path]:
    """Load, merge and validate the entry of ``env_id`` for ``algo``.

    :param algo: algorithm name
    :param env_id: env id
    :param hyperparams: ``--hyperparams`` entries (override the YAML's keys)
    :param conf_file: ``--conf-file`` (default ``zoo_configs/<algo>.yml``)
    :param n_timesteps: ``-n`` (overrides the entry's ``n_timesteps``; environment steps)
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
    if n_timesteps is not None:
        if n_timesteps <= 0:
            raise ZooError(f"-n/--n-timesteps must be positive, got {n_timesteps}")
        merged["n_timesteps"] = int(n_timesteps)
    validate_keys(merged, cls, env_id, path, sources)
    return merged, path


def allocate_run_dirs(log_folder: str | Path, algo: str, env_id: str, count: int) -> list[Path]:
    """Create ``count`` new run folders ``<log_folder>/<algo>/<env_id>_<n>`` with rl-zoo's numbering.

    Folders are created here, in the parent process, with ``exist_ok=False``,
    so parallel jobs (or two ``train`` commands) never share one.
    """
    root = Path(log_folder) / algo
    root.mkdir(parents=True, exist_ok=True)
    pattern = re.compile(rf"^{re.escape(env_id)}_(\d+)$")
    runs: list[Path] = []
    while len(runs) < count:
        used = [int(m.group(1)) for p in root.iterdir() if (m := pattern.match(p.name))]
        candidate = root / f"{env_id}_{max(used, default=0) + 1}"
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        runs.append(candidate)
    return runs


# ---------------------------------------------------------------------------
# building
# ---------------------------------------------------------------------------


def env_layout(algo: str) -> str:
    """The ``make_vec_env`` layout of ``algo`` (single-agent QF: gymnasium ids ignore the layout)."""
    layout = get_algo(algo).layout()
    return "agents" if layout == "single" else layout


def make_envs(algo: str, env_id: str, hyperparams: dict[str, Any], seed: int) -> tuple[Any, Any, int]:
    """The training VecEnv, the evaluation VecEnv (same layout, one copy) and SB3 timesteps per env step.

    Training episodes are written to the run folder by
    :class:`~sb3_mqf.zoo.callbacks.MonitorCallback`, not by ``monitor_dir``,
    so that every layout's monitor files have the scenario metrics as columns.
    """
    from sb3_mqf.envs.vec_env import make_vec_env

    layout = env_layout(algo)
    env_kwargs = dict(hyperparams.get("env_kwargs") or {})
    n_envs = int(hyperparams.get("n_envs", 1))
    try:
        venv = make_vec_env(env_id, n_envs=n_envs, layout=layout, seed=seed, env_kwargs=env_kwargs)
        eval_env = make_vec_env(
            env_id, n_envs=1, layout=layout, seed=seed + EVAL_SEED_OFFSET, env_kwargs=env_kwargs
        )
    except (TypeError, ValueError) as exc:
        raise ZooError(f"cannot build {env_id!r} with env_kwargs {env_kwargs}: {exc}") from None
    factor = int(venv.n_agents) if getattr(venv, "layout", None) == "agents" else 1
    return venv, eval_env, factor


def build_model(
    algo: str,
    hyperparams: dict[str, Any],
    venv: Any,
    factor: int,
    seed: int | None,
    device: str = "auto",
    tensorboard_log: str | None = None,
    verbose: int = 0,
) -> Any:
    """Construct the algorithm from a merged entry on ``venv`` (the YAML's counts converted to SB3's).

    :raises ZooError: when the constructor refuses a value (the message names the algorithm)
    """
    cls = get_algo(algo).load_class()
    policy, kwargs = algo_kwargs(cls, hyperparams, factor, int(venv.action_space.shape[0]))
    try:
        return cls(
            policy, venv, seed=seed, device=device, tensorboard_log=tensorboard_log, verbose=verbose, **kwargs
        )
    except (TypeError, ValueError, KeyError) as exc:
        raise ZooError(f"{cls.__name__}: {' '.join(str(exc).split())}") from None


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


def _counts(job: TrainJob, factor: int) -> dict[str, dict[str, int | None]]:
    hp = job.hyperparams
    env_steps: dict[str, int | None] = {
        "n_timesteps": int(hp["n_timesteps"]),
        "learning_starts": hp.get("learning_starts"),
        "buffer_size": hp.get("buffer_size"),
        "eval_freq": job.eval_freq,
        "save_freq": job.save_freq,
    }
    return {"env_steps": env_steps, "sb3_timesteps": to_sb3_timesteps(env_steps, factor)}


def tensorboard_folder(flag: str | None, run_dir: Path, env_id: str) -> str | None:
    """SB3's ``tensorboard_log`` for ``-tb``: off (``None``), ``<run_dir>/tb`` (bare ``-tb``) or ``<DIR>/<env_id>``.

    ``-tb DIR`` keeps rl-zoo's layout (``DIR/<env_id>/<algo>_<n>/``), bare
    ``-tb`` keeps the events inside the run folder.
    """
    if flag is None:
        return None
    return str(run_dir / "tb") if flag == "" else str(Path(flag) / env_id)


def write_config(run_dir: Path, config: dict[str, Any]) -> None:
    """Write ``config.yml`` atomically (it is rewritten on resume)."""
    from sb3_mqf.zoo.callbacks import atomic_write

    def write(tmp: Path) -> None:
        tmp.write_text(yaml.safe_dump(config, sort_keys=False))

    atomic_write(run_dir / CONFIG, write)


# ---------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------


def run_job(job: TrainJob, resume: bool = False) -> int:
    """Train one run to its ``n_timesteps`` (or continue it with ``resume``); 0, or 130 if interrupted.

    Ctrl-C (``KeyboardInterrupt``) saves the model, a checkpoint and the replay
    buffer before returning, so ``--resume`` can continue from there.
    """
    import torch

    from sb3_mqf.zoo.callbacks import (
        CHECKPOINT,
        REPLAY_BUFFER,
        CheckpointCallback,
        EvalCallback,
        MonitorCallback,
        save_checkpoint,
    )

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
    venv, eval_env, factor = make_envs(job.algo, job.env_id, job.hyperparams, env_seed)
    counts = _counts(job, factor)
    sb3 = counts["sb3_timesteps"]
    tb_log = job.tensorboard_log
    if resume:
        model = cls.load(checkpoint, env=venv, device=job.device, tensorboard_log=tb_log)
        if (run_dir / REPLAY_BUFFER).exists():
            model.load_replay_buffer(run_dir / REPLAY_BUFFER)
        else:
            print(
                f"warning: {run_dir / REPLAY_BUFFER} is missing; continuing with an empty replay buffer",
                file=sys.stderr,
            )
    else:
        model = build_model(
            job.algo, job.hyperparams, venv, factor, job.seed, job.device, tb_log, job.verbose
        )

    config_path = run_dir / CONFIG
    if resume:
        config = yaml.safe_load(config_path.read_text())
        config["hyperparams"]["n_timesteps"] = int(job.hyperparams["n_timesteps"])
        config["timesteps"] = counts
        config.setdefault("resumed", []).append(
            {"from_env_steps": int(model.num_timesteps) // factor, "command": job.command}
        )
    else:
        config = {
            "algo": job.algo,
            "label": method_label(job.algo, job.hyperparams),
            "env": job.env_id,
            "seed": job.seed,
            "run": run_dir.name.rsplit("_", 1)[-1],
            "layout": getattr(venv, "layout", "single"),
            "n_agents": int(getattr(venv, "n_agents", 1)),
            "timestep_factor": factor,
            "conf_file": str(job.conf_file),
            "hyperparams": job.hyperparams,
            "timesteps": counts,
            "eval_episodes": job.eval_episodes,
            "device": job.device,
            "tensorboard_log": tb_log,
            "command": job.command,
            "versions": _versions(),
        }
    write_config(run_dir, config)

    remaining = int(sb3["n_timesteps"]) - int(model.num_timesteps)  # type: ignore[arg-type]
    model_path = run_dir / f"{job.env_id}.zip"
    if remaining <= 0:
        print(f"{run_dir}: already at {model.num_timesteps // factor} env steps, nothing to do")
        return 0
    callbacks: list[Any] = [
        MonitorCallback(run_dir, job.env_id, append=resume),
        EvalCallback(
            eval_env, run_dir, int(sb3["eval_freq"] or 0), job.eval_episodes, factor, verbose=job.verbose
        ),
        *job.callbacks,
    ]
    if sb3["save_freq"]:
        callbacks.append(CheckpointCallback(run_dir, int(sb3["save_freq"])))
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
            f"\ninterrupted at {model.num_timesteps // factor} env steps: model saved to {model_path}; "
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
    print(f"{run_dir}: trained {model.num_timesteps // factor} env steps; model saved to {model_path}")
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
        TrainJob(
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
            device=args.device,
            progress=args.progress,
            verbose=args.verbose,
            log_interval=args.log_interval,
            save_replay_buffer=args.save_replay_buffer,
            command=command,
            callbacks=list(getattr(args, "callbacks", None) or []),
        )
        for seed, run_dir in zip(seeds, run_dirs, strict=True)
    ]
    for job in jobs:
        print(f"{job.algo} on {job.env_id}, seed {job.seed}: {job.run_dir}")
    return _run_all(jobs, args.n_jobs, resume=False)


def load_config(run_dir: str | Path) -> dict[str, Any]:
    """The ``config.yml`` of a run folder.

    :raises ZooError: when ``run_dir`` is not a run folder
    """
    path = Path(run_dir) / CONFIG
    if not path.is_file():
        raise ZooError(
            f"{run_dir} is not a run folder (no {CONFIG}); expected <log_folder>/<algo>/<env_id>_<n>/"
        )
    try:
        config = yaml.safe_load(path.read_text())
    except yaml.YAMLError:
        config = None
    if not isinstance(config, dict) or not {"algo", "env", "hyperparams"} <= set(config):
        raise ZooError(f"{path} is not a sb3-mqf run config (needs algo, env and hyperparams)")
    return config


def _latest_runs(log_folder: str, algo: str, env_id: str, seeds: list[int] | None) -> list[Path]:
    root = Path(log_folder) / algo
    pattern = re.compile(rf"^{re.escape(env_id)}_(\d+)$")
    runs = sorted(
        (int(m.group(1)), p)
        for p in (root.iterdir() if root.is_dir() else [])
        if (m := pattern.match(p.name))
    )
    if not runs:
        raise ZooError(f"--resume: no runs of {algo} on {env_id} under {root}")
    if not seeds:
        return [runs[-1][1]]
    found: dict[int, Path] = {}
    for _, path in runs:
        if (path / CONFIG).is_file():
            found[int(load_config(path)["seed"])] = path  # the latest run of each seed wins
    missing = [s for s in seeds if s not in found]
    if missing:
        raise ZooError(f"--resume: no run of {algo} on {env_id} with seed(s) {missing} under {root}")
    return [found[s] for s in seeds]


def resume_run(args: Any, command: str) -> int:
    """``train --resume [RUN_DIR]``: continue stopped runs from their checkpoints.

    Without a folder, resumes the latest run of ``--algo`` on ``--env`` (of each
    of ``--seeds`` when given). The run's own config decides everything except
    ``-n``, which may extend the budget.
    """
    from sb3_mqf.zoo.callbacks import CHECKPOINT

    if args.resume:
        run_dirs = [Path(args.resume)]
    else:
        if not args.algo or not args.env:
            raise ZooError("--resume without a run folder needs --algo and --env")
        seeds = list(args.seeds) if args.seeds else ([args.seed] if args.seed >= 0 else None)
        run_dirs = _latest_runs(args.log_folder, args.algo, args.env, seeds)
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
            TrainJob(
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
                device=args.device,
                progress=args.progress,
                verbose=args.verbose,
                log_interval=args.log_interval,
                save_replay_buffer=args.save_replay_buffer,
                command=command,
                callbacks=list(getattr(args, "callbacks", None) or []),
            )
        )
    return _run_all(jobs, args.n_jobs, resume=True)


def main(argv: list[str] | None = None) -> int:
    """``python -m sb3_mqf.zoo.train``: the same as ``sb3-mqf train``."""
    from sb3_mqf.zoo.cli import main as cli_main

    return cli_main(["train", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
