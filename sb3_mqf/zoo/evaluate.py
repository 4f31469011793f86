"""``sb3-mqf evaluate``: greedy test episodes of a trained run, with 95% confidence intervals.

The paper's final numbers average 10 000 greedy test episodes after
training; the default here is 100 (``-n 10000`` for the paper's protocol).
The interval is Student's t over episodes, ``mean +- t_{0.975, n-1} s / sqrt(n)``
(:mod:`sb3_mqf.zoo.stats`). The result also goes to
``<run>/final_evaluation.json``, which ``sb3-mqf report`` prefers over the
last training-time evaluation.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from sb3_mqf.zoo.algos import get_algo
from sb3_mqf.zoo.errors import ZooError
from sb3_mqf.zoo.stats import mean_ci
from sb3_mqf.zoo.train import env_layout, load_config

__all__ = ["FINAL_EVALUATION", "evaluate_command", "evaluate_run", "find_run", "load_model", "write_gif"]

FINAL_EVALUATION = "final_evaluation.json"


def find_run(log_folder: str, algo: str, env_id: str, exp_id: int = 0) -> Path:
    """rl-zoo's ``-f logs --algo A --env E --exp-id N``: the run folder (``exp_id`` 0: the latest)."""
    get_algo(algo)
    root = Path(log_folder) / algo
    pattern = re.compile(rf"^{re.escape(env_id)}_(\d+)$")
    runs = sorted(
        (int(m.group(1)), p)
        for p in (root.iterdir() if root.is_dir() else [])
        if (m := pattern.match(p.name))
    )
    if not runs:
        raise ZooError(f"no runs of {algo} on {env_id} under {root}")
    if exp_id == 0:
        return runs[-1][1]
    for number, path in runs:
        if number == exp_id:
            return path
    raise ZooError(f"no run {env_id}_{exp_id} under {root}; runs: {', '.join(p.name for _, p in runs)}")


def load_model(
    run_dir: Path, config: dict[str, Any], env: Any, checkpoint: bool = False, device: str = "auto"
):
    """Load the run's final model (``<env_id>.zip``), or its ``checkpoint.zip``."""
    from sb3_mqf.zoo.callbacks import CHECKPOINT

    path = run_dir / (CHECKPOINT if checkpoint else f"{config['env']}.zip")
    if not path.is_file():
        hint = "" if checkpoint else " (the run has not finished; try --checkpoint)"
        raise ZooError(f"{run_dir}: no model file {path.name}{hint}")
    cls = get_algo(config["algo"]).load_class()
    return cls.load(path, env=env, device=device)


def _make_env(config: dict[str, Any], n_envs: int, seed: int, render_mode: str | None = None) -> Any:
    from sb3_mqf.envs.vec_env import make_vec_env

    env_kwargs = dict(config["hyperparams"].get("env_kwargs") or {})
    if render_mode is not None:
        env_kwargs["render_mode"] = render_mode
    return make_vec_env(
        config["env"], n_envs=n_envs, layout=env_layout(config["algo"]), seed=seed, env_kwargs=env_kwargs
    )


def evaluate_run(
    run_dir: str | Path,
    n_episodes: int = 100,
    n_envs: int = 1,
    seed: int = 0,
    checkpoint: bool = False,
    device: str = "auto",
) -> dict[str, dict[str, float]]:
    """Greedy evaluation of a run: ``{name: {"mean", "ci95", "std", "n"}}`` for reward, length and metrics."""
    from sb3_mqf.zoo.callbacks import collect_episodes

    run_dir = Path(run_dir)
    config = load_config(run_dir)
    env = _make_env(config, n_envs, seed)
    try:
        model = load_model(run_dir, config, env, checkpoint, device)
        episodes = collect_episodes(model, env, n_episodes, deterministic=True)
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
    run_dir: str | Path, path: str | Path, seed: int = 0, fps: int = 20, checkpoint: bool = False
) -> int:
    """Write an animation of one greedy episode (``render_mode="rgb_array"``); returns the frame count."""
    import imageio

    run_dir = Path(run_dir)
    config = load_config(run_dir)
    env = _make_env(config, 1, seed, render_mode="rgb_array")
    try:
        model = load_model(run_dir, config, env, checkpoint)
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
        run_dir = find_run(args.log_folder, args.algo, args.env, args.exp_id)
    else:
        raise ZooError("evaluate needs a run folder, or --algo and --env (with -f and --exp-id)")
    if args.n_episodes < 1 or args.n_envs < 1:
        raise ZooError("--n-episodes and --n-envs must be >= 1")
    config = load_config(run_dir)
    summary = evaluate_run(run_dir, args.n_episodes, args.n_envs, args.seed, args.checkpoint, args.device)
    print(f"{config.get('label', config['algo'])} on {config['env']} (seed {config['seed']}, {run_dir}):")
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
            "metrics": summary,
        }
        (run_dir / FINAL_EVALUATION).write_text(json.dumps(out, indent=2, allow_nan=True))
    if args.gif:
        frames = write_gif(run_dir, args.gif, args.seed, args.fps, args.checkpoint)
        print(f"wrote {args.gif} ({frames} frames)")
    return 0
