"""Greedy evaluation and atomic checkpoints during training.

:class:`EvalCallback` follows the paper's protocol: every ``eval_freq``
environment steps the greedy policy (``deterministic=True``: no epsilon, no
action noise) plays ``eval_episodes`` episodes on a separate env of the same
layout, and the team reward plus the scenario's metrics (``success``,
``captures``, ``captures_3``, ``balanced``, ``fell``) go to
``evaluations.npz``, ``evaluations.csv`` and the SB3 logger (TensorBoard with
``-tb``) under ``eval/``.

Checkpoints (:func:`save_checkpoint`) write the model and the replay buffer
to temporary files in the run folder and ``os.replace`` them into place, so a
run killed mid-write keeps its previous checkpoint intact.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv

__all__ = [
    "CHECKPOINT",
    "REPLAY_BUFFER",
    "CheckpointCallback",
    "EvalCallback",
    "MonitorCallback",
    "atomic_write",
    "collect_episodes",
    "save_checkpoint",
]

#: File names inside a run folder.
CHECKPOINT = "checkpoint.zip"
REPLAY_BUFFER = "replay_buffer.pkl"
EVALUATIONS_NPZ = "evaluations.npz"
EVALUATIONS_CSV = "evaluations.csv"

#: Keys of SB3's ``info["episode"]`` that are not scenario metrics.
_EPISODE_KEYS = ("r", "l", "t")


def atomic_write(path: str | Path, write: Any) -> None:
    """Call ``write(tmp_path)`` and move the result onto ``path`` atomically.

    The temporary file lies in the same folder (``os.replace`` is atomic only
    within one file system) and keeps ``path``'s suffix, because SB3 appends
    ``.zip`` / ``.pkl`` to paths without it.

    :param path: final location
    :param write: function writing a complete file at the path it is given
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def save_checkpoint(model: BaseAlgorithm, run_dir: str | Path, model_path: str | Path | None = None) -> None:
    """Write ``checkpoint.zip`` and ``replay_buffer.pkl`` (and ``model_path`` if given) atomically.

    The replay buffer is written first: a checkpoint is only ever newer than
    the buffer beside it by the time between the two replaces, never older.
    """
    run_dir = Path(run_dir)
    if getattr(model, "replay_buffer", None) is not None:
        atomic_write(run_dir / REPLAY_BUFFER, model.save_replay_buffer)  # type: ignore[attr-defined]
    atomic_write(run_dir / CHECKPOINT, model.save)
    if model_path is not None:
        atomic_write(model_path, model.save)


def _stride(env: VecEnv) -> int:
    """VecEnv indices per copy: ``n_agents`` on the agents layout (its ``layout`` attribute), else 1."""
    return int(env.n_agents) if getattr(env, "layout", None) == "agents" else 1  # type: ignore[attr-defined]


def collect_episodes(
    model: BaseAlgorithm, env: VecEnv, n_episodes: int, deterministic: bool = True
) -> dict[str, np.ndarray]:
    """Play ``n_episodes`` episodes and return each one's team return, length and metrics.

    Works on every layout: an episode's record is ``info["episode"]`` of the
    copy's first VecEnv index (``copy * n_agents`` on the agents layout, the
    copy's index otherwise), as ``make_vec_env`` writes it. As SB3's
    ``evaluate_policy`` does, copy ``c`` plays ``(n_episodes + c) // n_copies``
    episodes, so fast-ending episodes are not over-represented.

    :param model: the trained algorithm
    :param env: a VecEnv of the layout the model was trained on
    :param n_episodes: episodes to play
    :param deterministic: greedy actions (the paper's test episodes)
    :return: ``{"reward": [n], "length": [n], <metric>: [n], ...}``
    """
    stride = _stride(env)
    n_copies = env.num_envs // stride
    targets = np.array([(n_episodes + c) // n_copies for c in range(n_copies)])
    counts = np.zeros(n_copies, dtype=int)
    records: list[dict[str, float]] = []
    obs = env.reset()
    while (counts < targets).any():
        actions, _ = model.predict(obs, deterministic=deterministic)  # type: ignore[arg-type]
        obs, _, _, infos = env.step(actions)
        for copy in range(n_copies):
            episode = infos[copy * stride].get("episode")
            if episode is not None and counts[copy] < targets[copy]:
                counts[copy] += 1
                records.append({k: float(v) for k, v in episode.items() if k != "t"})
    metric_names = sorted({k for r in records for k in r} - set(_EPISODE_KEYS))
    out = {
        "reward": np.array([r["r"] for r in records]),
        "length": np.array([r["l"] for r in records]),
    }
    for name in metric_names:
        out[name] = np.array([r.get(name, np.nan) for r in records])
    return out


class EvalCallback(BaseCallback):
    """Greedy evaluation every ``eval_freq`` environment steps, logged to files and the SB3 logger.

    Frequencies are compared in SB3 timesteps (``eval_freq_sb3``, converted by
    :func:`sb3_mqf.zoo.hyperparams.to_sb3_timesteps`) and recorded in both
    units, so a resumed run and runs with several env copies evaluate at the
    same environment steps. On resume the evaluations already on disk are
    kept up to the checkpoint's step (later ones, from after the last
    checkpoint of an interrupted run, are dropped and redone).

    :param eval_env: evaluation VecEnv of the training layout
    :param run_dir: the run folder (``evaluations.npz`` / ``.csv``)
    :param eval_freq_sb3: evaluation period in SB3 timesteps (<= 0: only the final evaluation)
    :param eval_episodes: test episodes per evaluation
    :param factor: SB3 timesteps per environment step (``n_agents`` on the agents layout)
    :param final_eval: also evaluate when training ends (unless it just did)
    :param verbose: 1 prints one line per evaluation
    """

    def __init__(
        self,
        eval_env: VecEnv,
        run_dir: str | Path,
        eval_freq_sb3: int,
        eval_episodes: int,
        factor: int,
        final_eval: bool = True,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        self.eval_env = eval_env
        self.run_dir = Path(run_dir)
        self.eval_freq_sb3 = int(eval_freq_sb3)
        self.eval_episodes = int(eval_episodes)
        self.factor = int(factor)
        self.final_eval = final_eval
        self.history: dict[str, list[Any]] = {"sb3_timesteps": [], "episodes": []}
        self._next_eval = self.eval_freq_sb3

    def _on_training_start(self) -> None:
        self._load_history(self.num_timesteps)
        if self.eval_freq_sb3 > 0:
            self._next_eval = (self.num_timesteps // self.eval_freq_sb3 + 1) * self.eval_freq_sb3

    def _load_history(self, up_to: int) -> None:
        path = self.run_dir / EVALUATIONS_NPZ
        if not path.exists():
            return
        with np.load(path) as data:
            keep = data["sb3_timesteps"] <= up_to
            names = [
                k for k in data.files if k not in ("timesteps", "sb3_timesteps", "results", "ep_lengths")
            ]
            for i in np.flatnonzero(keep):
                episodes = {"reward": data["results"][i], "length": data["ep_lengths"][i]}
                episodes.update({name: data[name][i] for name in names})
                self.history["sb3_timesteps"].append(int(data["sb3_timesteps"][i]))
                self.history["episodes"].append(episodes)

    def _on_step(self) -> bool:
        if self.eval_freq_sb3 > 0 and self.num_timesteps >= self._next_eval:
            self.evaluate()
            while self._next_eval <= self.num_timesteps:
                self._next_eval += self.eval_freq_sb3
        return True

    def _on_training_end(self) -> None:
        done = self.history["sb3_timesteps"]
        if self.final_eval and (not done or done[-1] != self.num_timesteps):
            self.evaluate()

    def evaluate(self) -> dict[str, np.ndarray]:
        """Run one evaluation now, append it to the files and log it."""
        episodes = collect_episodes(self.model, self.eval_env, self.eval_episodes, deterministic=True)
        self.history["sb3_timesteps"].append(int(self.num_timesteps))
        self.history["episodes"].append(episodes)
        self._write()
        env_steps = self.num_timesteps // self.factor
        for name, values in episodes.items():
            key = "mean_reward" if name == "reward" else "mean_ep_length" if name == "length" else name
            self.logger.record(f"eval/{key}", float(np.mean(values)))
        self.logger.record("eval/env_steps", env_steps)
        self.logger.dump(self.num_timesteps)
        if self.verbose:
            metrics = ", ".join(
                f"{k} {np.mean(v):.3f}" for k, v in episodes.items() if k not in ("reward", "length")
            )
            print(
                f"eval at {env_steps} env steps: team reward {np.mean(episodes['reward']):.2f} "
                f"+- {np.std(episodes['reward']):.2f}" + (f", {metrics}" if metrics else "")
            )
        return episodes

    def _write(self) -> None:
        steps = np.array(self.history["sb3_timesteps"], dtype=np.int64)
        names = _union_keys(self.history["episodes"])
        arrays = {
            "timesteps": steps // self.factor,
            "sb3_timesteps": steps,
            "results": _stack(self.history["episodes"], "reward"),
            "ep_lengths": _stack(self.history["episodes"], "length"),
        }
        for name in names:
            if name not in ("reward", "length"):
                arrays[name] = _stack(self.history["episodes"], name)

        def write_npz(tmp: Path) -> None:
            with open(tmp, "wb") as f:
                np.savez(f, **arrays)

        def write_csv(tmp: Path) -> None:
            metric_names = [n for n in names if n not in ("reward", "length")]
            with open(tmp, "w", newline="") as f:
                writer = csv.writer(f)
                writer.writerow(
                    ["timesteps", "sb3_timesteps", "reward_mean", "reward_std", "length_mean"]
                    + [f"{n}_mean" for n in metric_names]
                )
                for i, step in enumerate(steps):
                    row = [int(step // self.factor), int(step)]
                    row += [
                        f"{np.mean(arrays['results'][i]):.6g}",
                        f"{np.std(arrays['results'][i]):.6g}",
                        f"{np.mean(arrays['ep_lengths'][i]):.6g}",
                    ]
                    row += [f"{np.nanmean(arrays[n][i]):.6g}" for n in metric_names]
                    writer.writerow(row)

        atomic_write(self.run_dir / EVALUATIONS_NPZ, write_npz)
        atomic_write(self.run_dir / EVALUATIONS_CSV, write_csv)


def _union_keys(episodes: Iterable[dict[str, np.ndarray]]) -> list[str]:
    keys: list[str] = []
    for e in episodes:
        keys += [k for k in e if k not in keys]
    return keys


def _stack(episodes: list[dict[str, np.ndarray]], name: str) -> np.ndarray:
    """``[n_evals, n_episodes]`` (NaN where an evaluation lacks the metric)."""
    width = max(len(e["reward"]) for e in episodes)
    out = np.full((len(episodes), width), np.nan)
    for i, e in enumerate(episodes):
        if name in e:
            out[i, : len(e[name])] = e[name]
    return out


class CheckpointCallback(BaseCallback):
    """Atomic checkpoint (model + replay buffer) every ``save_freq_sb3`` SB3 timesteps.

    :param run_dir: the run folder
    :param save_freq_sb3: period in SB3 timesteps (from ``--save-freq`` in environment steps)
    """

    def __init__(self, run_dir: str | Path, save_freq_sb3: int, verbose: int = 0):
        super().__init__(verbose)
        self.run_dir = Path(run_dir)
        self.save_freq_sb3 = int(save_freq_sb3)
        self._next = self.save_freq_sb3

    def _on_training_start(self) -> None:
        self._next = (self.num_timesteps // self.save_freq_sb3 + 1) * self.save_freq_sb3

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            save_checkpoint(self.model, self.run_dir)
            while self._next <= self.num_timesteps:
                self._next += self.save_freq_sb3
        return True


class MonitorCallback(BaseCallback):
    """SB3-format ``<copy>.monitor.csv`` of the training episodes, with the scenario metrics as columns.

    The layouts put each copy's episode record (team return ``r``, length
    ``l``, time ``t`` and the metrics) into ``info["episode"]`` of the copy's
    first VecEnv index; this callback writes those records with SB3's
    ``ResultsWriter``, so ``stable_baselines3.common.monitor.load_results``
    reads the files. It serves every layout in one way, and adds the metric
    columns that the layouts' own ``monitor_dir`` files do not have.

    :param run_dir: the run folder
    :param env_id: written in the files' headers
    :param append: keep existing files (a resumed run) instead of starting them anew
    """

    def __init__(self, run_dir: str | Path, env_id: str, append: bool = False, verbose: int = 0):
        super().__init__(verbose)
        self.run_dir = Path(run_dir)
        self.env_id = env_id
        self.append = append
        self._writers: dict[int, Any] = {}

    def _writer(self, copy: int, keys: tuple[str, ...]) -> Any:
        from stable_baselines3.common.monitor import ResultsWriter

        if copy not in self._writers:
            path = self.run_dir / f"{copy}.monitor.csv"
            append = self.append and path.exists()
            self._writers[copy] = ResultsWriter(
                str(path), header={"env_id": self.env_id}, extra_keys=keys, override_existing=not append
            )
        return self._writers[copy]

    def _on_step(self) -> bool:
        stride = _stride(self.training_env)
        infos = self.locals.get("infos", [])
        for copy in range(len(infos) // stride):
            episode = infos[copy * stride].get("episode")
            if episode is not None:
                keys = tuple(sorted(k for k in episode if k not in _EPISODE_KEYS))
                self._writer(copy, keys).write_row({k: episode[k] for k in (*_EPISODE_KEYS, *keys)})
        return True

    def _on_training_end(self) -> None:
        for writer in self._writers.values():
            writer.close()
        self._writers.clear()
