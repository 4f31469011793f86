"""The training run's callbacks: greedy evaluation, atomic checkpoints, env-step logging, the YAML's.

:class:`GreedyEvalCallback` follows the paper's protocol: every ``eval_freq``
environment steps the greedy policy (``deterministic=True``: no epsilon, no
action noise) plays ``eval_episodes`` episodes on a separate env of the same
layout, and the team reward plus the scenario's metrics (``success``,
``captures``, ``captures_3``, ``balanced``, ``fell``) go to
``evaluations.npz``, ``evaluations.csv`` and the SB3 logger (TensorBoard with
``-tb``) under ``eval/``. :class:`AtomicCheckpointCallback` saves with
:meth:`~sb3_mqf.zoo.run_folder.RunFolder.save_checkpoint`, so a run killed mid-write
keeps its previous checkpoint intact; :class:`TrialEvalCallback` reports each evaluation of an
``sb3-mqf optimize`` trial to Optuna (the monitor files' callback is in
:mod:`~sb3_mqf.zoo.monitors`; the evaluation episodes are played by
:func:`~sb3_mqf.common.evaluation.collect_episodes`). :func:`make_callbacks` builds
the user's callbacks of rl-zoo's ``callback`` YAML key, which a run trains with
beside these.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import (
    CSVOutputFormat,
    HumanOutputFormat,
    JSONOutputFormat,
    KVWriter,
    TensorBoardOutputFormat,
)
from stable_baselines3.common.vec_env import VecEnv

from sb3_mqf.common.evaluation import collect_episodes, record_evaluation
from sb3_mqf.common.utils import indices_per_copy
from sb3_mqf.zoo.checkpoints import checkpoint_steps
from sb3_mqf.zoo.errors import DamagedFileError, ZooError, one_line
from sb3_mqf.zoo.files import atomic_write
from sb3_mqf.zoo.run_folder import RunFolder

__all__ = [
    "TRUSTED_CALLBACK_PACKAGES",
    "AtomicCheckpointCallback",
    "GreedyEvalCallback",
    "MetricMissingError",
    "TrialEvalCallback",
    "callback_entries",
    "check_callback_trust",
    "make_callbacks",
]


class GreedyEvalCallback(BaseCallback):
    """Greedy evaluation every ``eval_freq_sb3`` SB3 timesteps, written to the run folder and the SB3 logger.

    Evaluations are recorded in both units (environment steps and SB3
    timesteps), so a resumed run and runs with several env copies evaluate at
    the same environment steps. On resume the evaluations already on disk are
    kept up to the checkpoint's step (later ones, from after the last
    checkpoint of an interrupted run, are dropped and redone).

    Whenever an evaluation's mean team reward is a new best, the model is
    written to ``best_model.zip`` (atomically), as SB3's ``EvalCallback``
    does. On resume the best so far is the best of the kept evaluations; a
    ``best_model.zip`` saved after the checkpoint (its evaluation was dropped)
    is removed, and the next new best writes it again.

    :param eval_env: evaluation VecEnv of the training layout
    :param run: the run folder (``evaluations.npz`` / ``.csv``)
    :param eval_freq_sb3: evaluation period in SB3 timesteps (<= 0: only the final evaluation)
    :param eval_episodes: test episodes per evaluation
    :param final_eval: also evaluate when training ends (unless it just did)
    :param save_best: write ``best_model.zip`` at each new best mean team reward
    :param verbose: 1 prints one line per evaluation
    :param label: the start of each printed line, e.g. ``"seed 0: "`` (runs of ``--n-jobs`` print together)
    """

    def __init__(
        self,
        eval_env: VecEnv,
        run: RunFolder,
        eval_freq_sb3: int,
        eval_episodes: int,
        final_eval: bool = True,
        save_best: bool = True,
        verbose: int = 0,
        label: str = "",
    ):
        super().__init__(verbose)
        self.label = label
        self.save_best = save_best
        self.best_mean_reward = -np.inf
        self.eval_env = eval_env
        self.run = run
        self.eval_freq_sb3 = int(eval_freq_sb3)
        self.eval_episodes = int(eval_episodes)
        self.indices_per_copy = indices_per_copy(eval_env)
        self.final_eval = final_eval
        self.sb3_timesteps: list[int] = []
        self.evaluations: list[dict[str, np.ndarray]] = []
        self._next_eval = self.eval_freq_sb3

    def _on_training_start(self) -> None:
        self.sb3_timesteps, self.evaluations = self.run.read_evaluations(up_to=self.num_timesteps)
        means = [float(np.mean(e["reward"])) for e in self.evaluations]
        self.best_mean_reward = max(means, default=-np.inf)
        best = self.run.best_model
        if self.save_best and best.is_file():
            try:
                stale = checkpoint_steps(best) > self.num_timesteps
            except DamagedFileError:
                stale = True
            if stale:
                best.unlink()
        if self.eval_freq_sb3 > 0:
            self._next_eval = (self.num_timesteps // self.eval_freq_sb3 + 1) * self.eval_freq_sb3

    def _on_step(self) -> bool:
        if self.eval_freq_sb3 > 0 and self.num_timesteps >= self._next_eval:
            self.evaluate()
            while self._next_eval <= self.num_timesteps:
                self._next_eval += self.eval_freq_sb3
        return True

    def _on_training_end(self) -> None:
        if self.final_eval and (not self.sb3_timesteps or self.sb3_timesteps[-1] != self.num_timesteps):
            self.evaluate()

    def evaluate(self) -> dict[str, np.ndarray]:
        """Run one evaluation now, rewrite the evaluation files and log it."""
        episodes = collect_episodes(self.model, self.eval_env, self.eval_episodes, deterministic=True)
        self.sb3_timesteps.append(int(self.num_timesteps))
        self.evaluations.append(episodes)
        self.run.write_evaluations(self.sb3_timesteps, self.evaluations, self.indices_per_copy)
        mean_reward = float(np.mean(episodes["reward"]))
        if self.save_best and mean_reward > self.best_mean_reward:
            self.best_mean_reward = mean_reward
            atomic_write(self.run.best_model, self.model.save)
        env_steps = self.num_timesteps // self.indices_per_copy
        record_evaluation(self.logger, episodes)
        self.logger.record("eval/env_steps", env_steps)
        self.logger.dump(self.num_timesteps)
        if self.verbose:
            metrics = ", ".join(
                f"{k} {np.mean(v):.3f}" for k, v in episodes.items() if k not in ("reward", "length")
            )
            print(
                f"{self.label}eval at {env_steps} env steps: team reward {np.mean(episodes['reward']):.2f} "
                f"+- {np.std(episodes['reward']):.2f}" + (f", {metrics}" if metrics else "")
            )
        return episodes


class AtomicCheckpointCallback(BaseCallback):
    """Checkpoint (model + replay buffer, each replaced atomically) every ``save_freq_sb3`` SB3 timesteps.

    With ``keep`` set, each checkpoint is also copied to
    ``rl_model_<env steps>_steps.zip`` (rl-zoo's history, named in environment
    steps), of which the last ``keep`` are kept (0: all).

    :param run: the run folder
    :param save_freq_sb3: period in SB3 timesteps (from ``--save-freq`` in environment steps)
    :param keep: ``--keep-checkpoints`` (``None``: the rotating ``checkpoint.zip`` only)
    """

    def __init__(self, run: RunFolder, save_freq_sb3: int, keep: int | None = None, verbose: int = 0):
        super().__init__(verbose)
        self.run = run
        self.save_freq_sb3 = int(save_freq_sb3)
        self.keep = keep
        self._next = self.save_freq_sb3

    def _on_training_start(self) -> None:
        self._next = (self.num_timesteps // self.save_freq_sb3 + 1) * self.save_freq_sb3
        if self.keep is not None:
            self.run.drop_history_after(self.num_timesteps // indices_per_copy(self.training_env))

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self.run.save_checkpoint(self.model)
            if self.keep is not None:
                env_steps = self.num_timesteps // indices_per_copy(self.training_env)
                self.run.save_history(env_steps, self.keep)
            while self._next <= self.num_timesteps:
                self._next += self.save_freq_sb3
        return True


class MetricMissingError(ZooError):
    """``--metric`` is not among the evaluation's metrics: the whole search stops, not one trial."""


class TrialEvalCallback(GreedyEvalCallback):
    """:class:`GreedyEvalCallback` that reports each evaluation to an Optuna trial and stops a pruned one.

    Evaluations are reported at environment steps, so that trials of any number of agents and
    copies share the pruner's steps.

    :param trial: the Optuna trial
    :param metric: ``reward`` (team reward) or a scenario metric such as ``success``
    """

    def __init__(self, trial: Any, metric: str, *args: Any, **kwargs: Any):
        # mypy fears args reach save_best's position; callers pass four at most
        super().__init__(*args, save_best=False, **kwargs)  # type: ignore[misc]
        self.trial = trial
        self.metric = metric
        self.values: list[float] = []
        self.pruned = False

    def evaluate(self) -> dict[str, np.ndarray]:
        episodes = super().evaluate()
        if self.metric not in episodes:
            names = ", ".join(k for k in episodes if k != "length")
            raise MetricMissingError(
                f"--metric {self.metric!r} is not measured on this env; metrics: {names}"
            )
        value = float(np.nanmean(episodes[self.metric]))
        self.values.append(value)
        self.trial.report(value, int(self.num_timesteps // self.indices_per_copy))
        self.pruned = bool(self.trial.should_prune())
        return episodes

    def _on_step(self) -> bool:
        return super()._on_step() and not self.pruned

    def _on_training_end(self) -> None:
        if not self.pruned:
            super()._on_training_end()


class _EnvStepWriter(KVWriter):
    """One of SB3's logger outputs, in the pipeline's units: TensorBoard's x-axis in environment steps
    (SB3 passes its timesteps, ``n_agents`` per env step on the agents layout), ``time/episodes`` in
    team episodes (SB3 counts one per VecEnv index), and one table per step (SB3 dumps once per ended
    index whose count meets ``log_interval``, so several times when copies end together).

    :param writer: the SB3 output
    :param per_copy: VecEnv indices per env copy
    :param team_episodes: the team episodes ended so far
    """

    def __init__(self, writer: KVWriter, per_copy: int, team_episodes: Callable[[], int]):
        self.writer = writer
        self.per_copy = per_copy
        self.team_episodes = team_episodes
        self._step: int | None = None
        self._keys: set[str] = set()  # written at that step

    def write(self, key_values: dict[str, Any], key_excluded: dict[str, Any], step: int = 0) -> None:
        if step != self._step:
            self._step, self._keys = step, set()
        elif self._keys.issuperset(key_values):  # a table of this step again (an evaluation's is new)
            return
        self._keys.update(key_values)
        if "time/episodes" in key_values:
            key_values = {**key_values, "time/episodes": self.team_episodes()}
        self.writer.write(key_values, key_excluded, step // self.per_copy)

    def close(self) -> None:
        self.writer.close()


class EnvStepLogging(BaseCallback):
    """Puts SB3's own logger outputs (stdout, CSV, JSON, TensorBoard) in environment steps and team
    episodes, as the YAMLs, ``plot`` and the CSVs count (see :class:`_EnvStepWriter`). Each ``learn``
    makes a new logger, so the outputs are wrapped when training starts; the team episodes are
    counted from the layouts' ``info["episode"]`` (one per copy), before SB3 logs them."""

    def __init__(self) -> None:
        super().__init__()
        self.episodes = 0

    def _on_training_start(self) -> None:
        per_copy = indices_per_copy(self.training_env)
        self.episodes = self.model._episode_num // per_copy  # a resumed run's episodes so far
        formats = self.logger.output_formats
        for i, writer in enumerate(formats):
            if isinstance(writer, _SB3_WRITERS):
                formats[i] = _EnvStepWriter(writer, per_copy, lambda: self.episodes)

    def _on_step(self) -> bool:
        self.episodes += sum("episode" in info for info in self.locals["infos"])
        return True


class EnvStepProgressBar(BaseCallback):
    """SB3's progress bar counted in environment steps (one step of one copy), as ``-n`` is, and
    labelled, so that the bars of ``--n-jobs`` runs stand one per line (``position``) with their seed.

    :param total: the run's budget in environment steps
    :param label: the bar's name, e.g. ``"mqf seed 0"``
    :param position: the bar's line among those of parallel jobs (0: the first)
    """

    def __init__(self, total: int, label: str, position: int = 0):
        super().__init__()
        self.total = total
        self.label = label
        self.position = position
        self._bar: Any = None
        self._per_step = 1

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        per_copy = indices_per_copy(self.training_env)
        self._per_step = self.training_env.num_envs // per_copy  # env steps of one VecEnv step
        done = self.model.num_timesteps // per_copy
        self._bar = tqdm(
            total=self.total,
            initial=done,
            desc=self.label,
            unit=" env steps",
            position=self.position,
            leave=True,
            dynamic_ncols=True,
            mininterval=0.5,
        )

    def _on_step(self) -> bool:
        self._bar.update(self._per_step)
        return True

    def _on_training_end(self) -> None:
        self.close()

    def close(self) -> None:
        """Close the bar (also after an interrupted ``learn``, which skips ``_on_training_end``)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


_SB3_WRITERS = (HumanOutputFormat, CSVOutputFormat, JSONOutputFormat, TensorBoardOutputFormat)

#: Packages whose callback classes a run folder's ``config.yml`` may name without ``--trust-env``.
TRUSTED_CALLBACK_PACKAGES = ("sb3_mqf", "stable_baselines3")

_CALLBACK_FORM = "a class path module.Class, {module.Class: {argument: value}}, or a list of them"


def callback_entries(spec: Any) -> list[tuple[str, dict[str, Any]]]:
    """rl-zoo's ``callback`` key as ``(class path, keyword arguments)`` pairs.

    :param spec: ``module.Class``, a one-key mapping ``{module.Class: kwargs}``, a list of either, or ``None``
    :raises ZooError: an entry of another form, naming it
    """
    if spec is None:
        return []
    out = []
    kwargs: Any  # a YAML value until checked below
    for item in spec if isinstance(spec, list) else [spec]:
        if isinstance(item, str):
            path, kwargs = item, {}
        elif isinstance(item, dict) and len(item) == 1:
            path, kwargs = next(iter(item.items()))
        else:
            raise ZooError(f"callback {item!r}: expected {_CALLBACK_FORM}")
        module, _, name = str(path).rpartition(".")
        if not isinstance(path, str) or not module or not name:
            raise ZooError(
                f"callback {path!r}: expected a class path module.Class, e.g. mypackage.callbacks.MyCallback"
            )
        if not isinstance(kwargs, (dict, type(None))):
            raise ZooError(
                f"callback {path!r}: its arguments must be a mapping {{argument: value}}, got {kwargs!r}"
            )
        out.append((path, dict(kwargs or {})))
    return out


def check_callback_trust(spec: Any, run_dir: Any, trusted: bool) -> None:
    """A run folder is data: refuse to import a callback class its ``config.yml`` names from a package
    outside :data:`TRUSTED_CALLBACK_PACKAGES`, unless ``trusted`` (as :func:`~sb3_mqf.zoo.env_ids.check_run_env`
    does for env factories).

    :raises ZooError: naming the class, the folder and the flag
    """
    for path, _ in callback_entries(spec):
        package = path.split(".")[0]
        if not trusted and package not in TRUSTED_CALLBACK_PACKAGES:
            raise ZooError(
                f"{run_dir}: its config.yml names the callback {path!r}, and importing {package!r} runs that "
                "package's code; pass --trust-env if you trust this run folder"
            )


def make_callbacks(spec: Any) -> list[BaseCallback]:
    """The SB3 callbacks of rl-zoo's ``callback`` key, imported and constructed (see :func:`callback_entries`).

    :raises ZooError: a module that does not import, a name that is not a ``BaseCallback`` subclass,
        or arguments its constructor refuses
    """
    import importlib

    callbacks = []
    for path, kwargs in callback_entries(spec):
        module_name, _, name = path.rpartition(".")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            missing = exc.name or module_name
            raise ZooError(
                f"callback {path!r}: no module named {missing!r} (is it on the Python path?)"
            ) from None
        except Exception as exc:  # the module's own code failed
            raise ZooError(f"callback {path!r}: importing {module_name} failed: {one_line(exc)}") from None
        cls = getattr(module, name, None)
        if not (isinstance(cls, type) and issubclass(cls, BaseCallback)):
            what = "nothing" if cls is None else f"a {type(cls).__name__}"
            raise ZooError(
                f"callback {path!r}: {module_name}.{name} is {what}, not a subclass of SB3's BaseCallback"
            )
        try:
            callbacks.append(cls(**kwargs))
        except Exception as exc:
            raise ZooError(f"callback {path!r} with arguments {kwargs}: {one_line(exc)}") from None
    return callbacks
