"""``sb3-mqf evaluate``: greedy test episodes of a trained run, with 95% confidence intervals.

The paper's final numbers average 10 000 greedy test episodes after
training; the default here is 100 (``-n 10000`` for the paper's protocol).
The interval is Student's t over episodes (:func:`sb3_mqf.zoo.stats.mean_ci`).
The result also goes to ``<run>/final_evaluation.json``, which
``sb3-mqf report`` prefers over the last training-time evaluation. The
evaluation of another model of the run (``--load-best``: ``best_model.zip``;
``--load-checkpoint N``: ``rl_model_<N>_steps.zip``) goes to
``<run>/evaluation_<model>.json`` instead, so ``report`` only ever uses the
final model's (:func:`~sb3_mqf.zoo.run_folder.evaluation_file`).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.algos import get_algo
from sb3_mqf.zoo.build import make_env
from sb3_mqf.zoo.checkpoints import history, load_algorithm
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.run_folder import (
    BEST_MODEL,
    CHECKPOINT,
    evaluation_file,
    history_file,
    load_config,
    model_file,
    write_final_evaluation,
)
from sb3_mqf.zoo.runs import find_run, run_status
from sb3_mqf.zoo.stats import mean_ci

__all__ = ["choose_model", "evaluate_command", "evaluate_run", "load_model", "write_gif"]


def choose_model(
    run_dir: str | Path,
    config: dict[str, Any],
    checkpoint: bool = False,
    load_checkpoint: int | None = None,
    load_best: bool = False,
) -> str:
    """The model file to evaluate: the final model, ``checkpoint.zip``, ``rl_model_<N>_steps.zip`` or
    ``best_model.zip``.

    :raises ZooError: a history checkpoint or best model the run does not have (listing the steps it has)
    """
    run_dir = Path(run_dir)
    if load_best:
        if not (run_dir / BEST_MODEL).is_file():
            raise ZooError(
                f"{run_dir}: no {BEST_MODEL} (written at each new best evaluation during training)"
            )
        return BEST_MODEL
    if load_checkpoint is not None:
        name = history_file(load_checkpoint)
        if not (run_dir / name).is_file():
            steps = ", ".join(str(n) for n, _ in history(run_dir))
            have = (
                f"available steps: {steps}"
                if steps
                else "it has none (train with --save-freq N --keep-checkpoints K)"
            )
            raise ZooError(f"{run_dir}: no {name}; {have}")
        return name
    return CHECKPOINT if checkpoint else model_file(config["env"])


def load_model(
    run_dir: Path,
    config: dict[str, Any],
    env: Any,
    checkpoint: bool = False,
    device: str = "auto",
    model: str | None = None,
) -> Any:
    """Load the run's final model (``<env_id>.zip``), its ``checkpoint.zip``, or the file ``model``."""
    name = model or (CHECKPOINT if checkpoint else model_file(config["env"]))
    path = run_dir / name
    final = name == model_file(config["env"])
    if not path.is_file():
        hint = " (the run has not finished; try --checkpoint)" if final else ""
        raise ZooError(f"{run_dir}: no model file {path.name}{hint}")
    cls = get_algo(config["algo"]).load_class()
    if final:
        advice = "evaluate its checkpoint with --checkpoint, or train the run again"
    else:
        advice = "resume the run (train --resume) to write a new one"
    return load_algorithm(cls, path, advice, env=env, device=device)


def evaluate_run(
    run_dir: str | Path,
    n_episodes: int = 100,
    n_envs: int = 1,
    seed: int = 0,
    checkpoint: bool = False,
    device: str = "auto",
    model: str | None = None,
) -> dict[str, dict[str, float]]:
    """Greedy evaluation of a run: ``{name: {"mean", "ci95", "std", "n"}}`` for reward, length and metrics."""
    from sb3_mqf.zoo.callbacks import collect_episodes

    run_dir = Path(run_dir)
    config = load_config(run_dir)
    env = make_env(config["algo"], config["env"], config["hyperparams"], n_envs, seed)
    try:
        loaded = load_model(run_dir, config, env, checkpoint, device, model)
        episodes = collect_episodes(loaded, env, n_episodes, deterministic=True)
    finally:
        env.close()
    summary = {}
    for name, values in episodes.items():
        mean, half, n = mean_ci(values)
        summary[name] = {
            "mean": mean,
            "ci95": half,
            "std": float(np.std(values, ddof=1)) if n > 1 else math.nan,
            "n": n,
        }
    return summary


def write_gif(
    run_dir: str | Path,
    path: str | Path,
    seed: int = 0,
    fps: int = 20,
    checkpoint: bool = False,
    model_name: str | None = None,
) -> int:
    """Write an animation of one greedy episode (``render_mode="rgb_array"``); returns the frame count."""
    import imageio

    run_dir = Path(run_dir)
    config = load_config(run_dir)
    env = make_env(config["algo"], config["env"], config["hyperparams"], 1, seed, "rgb_array")
    try:
        model = load_model(run_dir, config, env, checkpoint, model=model_name)
        obs = env.reset()
        frames = [np.asarray(env.env_method("render", indices=[0])[0])]
        while True:
            actions, _ = model.predict(obs, deterministic=True)
            obs, _, _, infos = env.step(actions)
            if "episode" in infos[0]:  # copy 0 reports at its first index, 0
                break  # the copy has already been reset: its last frame would show the next episode
            frames.append(np.asarray(env.env_method("render", indices=[0])[0]))
    finally:
        env.close()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    imageio.mimsave(str(path), frames, duration=1000.0 / fps, loop=0)
    return len(frames)


def _fmt(value: float) -> str:
    return "nan" if math.isnan(value) else f"{value:.4g}" if abs(value) < 1e4 else f"{value:.6g}"


def evaluate_command(args: Any) -> int:
    """Run ``sb3-mqf evaluate`` from parsed arguments."""
    if args.run_dir is not None:
        run_dir = Path(args.run_dir)
    elif args.algo and args.env:
        get_algo(args.algo)
        run_dir = find_run(args.log_folder, args.algo, args.env, args.exp_id)
    else:
        raise ZooError("evaluate needs a run folder, or --algo and --env (with -f and --exp-id)")
    if args.n_episodes < 1 or args.n_envs < 1:
        raise ZooError("--n-episodes and --n-envs must be >= 1")
    import torch

    # Acting on a few env copies is a batch of a few rows: extra threads only add synchronisation
    # (5x slower on a loaded 2-core machine).
    torch.set_num_threads(1)
    config = load_config(run_dir)
    load_checkpoint, load_best = getattr(args, "load_checkpoint", None), getattr(args, "load_best", False)
    model_name = choose_model(run_dir, config, args.checkpoint, load_checkpoint, load_best)
    summary = evaluate_run(run_dir, args.n_episodes, args.n_envs, args.seed, False, args.device, model_name)
    print(
        f"{config.get('label', config['algo'])} on {config['env']} (seed {config['seed']}, {run_dir}, {model_name}):"
    )
    print(f"{args.n_episodes} greedy episodes, mean +- 95% CI (Student's t over episodes)")
    width = max(len(name) for name in summary)
    for name, s in summary.items():
        label = "team reward" if name == "reward" else name
        print(f"  {label:<{max(width, 11)}}  {_fmt(s['mean'])} +- {_fmt(s['ci95'])}")
    if not args.no_save:
        out = {
            "n_episodes": args.n_episodes,
            "seed": args.seed,
            "checkpoint": args.checkpoint,
            "model": model_name,
            "metrics": summary,
        }
        write_final_evaluation(run_dir, out, evaluation_file(model_name, config["env"]))
    if args.gif:
        frames = write_gif(run_dir, args.gif, args.seed, args.fps, model_name=model_name)
        print(f"wrote {args.gif} ({frames} frames)")
    status = run_status(run_dir, config)
    if status != "complete":
        print(f"note: {run_dir} is unfinished ({status}); report and plot leave it out", file=sys.stderr)
    return 0
