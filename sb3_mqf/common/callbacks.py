"""SB3's ``EvalCallback`` for the multi-agent layouts: evaluations in team episodes.

SB3's ``EvalCallback`` evaluates with SB3's ``evaluate_policy``, which on the
agents layout returns each agent's own share of the team return as an episode
(see :mod:`sb3_mqf.common.evaluation`). So its ``best_model.zip``, its
``evaluations.npz`` and the callbacks it triggers (``StopTrainingOnRewardThreshold``)
would see per-agent returns. :class:`EvalCallback` here is SB3's, with each
evaluation played by :func:`~sb3_mqf.common.evaluation.collect_episodes`.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import EvalCallback as SB3EvalCallback
from stable_baselines3.common.vec_env import sync_envs_normalization

from sb3_mqf.common.evaluation import collect_episodes, record_evaluation, refuse_parallel_env

__all__ = ["EvalCallback"]


class EvalCallback(SB3EvalCallback):
    """SB3's ``EvalCallback`` that counts team episodes, once per env copy, on both layouts.

    Its arguments, files (``evaluations.npz`` with ``timesteps``, ``results``,
    ``ep_lengths`` and ``successes``), ``best_model.zip``, logger keys and the
    callbacks on a new best and after each evaluation are SB3's; the returns are
    team returns and ``successes`` is the scenario's ``success`` metric. The
    scenario's other metrics are logged beside them (``eval/captures``, ...).
    ``eval_freq`` counts calls, as SB3's does: one call is one step of every copy.
    An env without a layout (a single-agent one) is evaluated by SB3's code.

    :param eval_env: a VecEnv of the layout the model trains on (``make_vec_env``)
    :param args: SB3's ``EvalCallback`` arguments; ``render`` is refused on the
        multi-agent layouts (``sb3-mqf evaluate --render`` shows a run's episodes)
    """

    def __init__(self, eval_env: Any, *args: Any, **kwargs: Any):
        refuse_parallel_env("EvalCallback", eval_env)
        super().__init__(eval_env, *args, **kwargs)
        if self.render and self._multi_agent:
            raise ValueError(
                "EvalCallback(render=True) is not supported on the multi-agent layouts; "
                "watch a saved run with sb3-mqf evaluate --render"
            )

    @property
    def _multi_agent(self) -> bool:
        return getattr(self.eval_env, "layout", None) is not None

    def _on_step(self) -> bool:
        if not self._multi_agent:
            return super()._on_step()
        if self.eval_freq <= 0 or self.n_calls % self.eval_freq != 0:
            return True
        if self.model.get_vec_normalize_env() is not None:
            sync_envs_normalization(self.training_env, self.eval_env)
        episodes = collect_episodes(self.model, self.eval_env, self.n_eval_episodes, self.deterministic)
        returns = [float(r) for r in episodes["reward"]]
        if self.log_path is not None:
            self.evaluations_timesteps.append(self.num_timesteps)
            self.evaluations_results.append(returns)
            self.evaluations_length.append([int(n) for n in episodes["length"]])
            kwargs: dict[str, Any] = {}
            if "success" in episodes:
                self.evaluations_successes.append([bool(s) for s in episodes["success"]])
                kwargs["successes"] = self.evaluations_successes
            np.savez(
                self.log_path,
                timesteps=self.evaluations_timesteps,
                results=self.evaluations_results,
                ep_lengths=self.evaluations_length,
                **kwargs,
            )
        mean_reward = float(np.mean(returns))
        self.last_mean_reward = mean_reward
        if self.verbose >= 1:
            print(
                f"Eval num_timesteps={self.num_timesteps}, "
                f"team episode_reward={mean_reward:.2f} +/- {np.std(returns):.2f}"
            )
        record_evaluation(self.logger, episodes)
        if "success" in episodes:
            self.logger.record("eval/success_rate", float(np.mean(episodes["success"])))
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(self.num_timesteps)

        continue_training = True
        if mean_reward > self.best_mean_reward:
            if self.verbose >= 1:
                print("New best mean team reward!")
            if self.best_model_save_path is not None:
                self.model.save(os.path.join(self.best_model_save_path, "best_model"))
            self.best_mean_reward = mean_reward
            if self.callback_on_new_best is not None:
                continue_training = self.callback_on_new_best.on_step()
        if self.callback is not None:
            continue_training = continue_training and self._on_event()
        return continue_training
