"""Small pieces shared by the algorithms: space, layout and settings checks, exploration noise,
a separate critic learning rate for SB3 actor-critics, and the counting convention."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.common.utils import FloatSchedule, update_learning_rate

if TYPE_CHECKING:
    from abc import abstractmethod

    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    # To the type checker a mixin below is the SB3 class it is mixed into, so that its super()
    # calls and the attributes it reads are checked against SB3's; at run time it is a plain class.
    _OffPolicyBase = OffPolicyAlgorithm
else:
    _OffPolicyBase = object

#: Exploration noises understood by ``noise_type`` (``None``: no noise).
NOISE_TYPES = ("ornstein-uhlenbeck", "normal")

#: Ornstein-Uhlenbeck mean reversion and time step of the paper's reference DDPG
#: (the common DDPG implementation it copies: theta 0.2, dt 1e-2; sigma is ``noise_std``).
OU_THETA = 0.2
OU_DT = 1e-2


# -- spaces and layouts ------------------------------------------------------------


def check_action_space(action_space: spaces.Space, algo: str = "a Q-functional policy") -> None:
    """Raise a clear ``ValueError`` unless ``action_space`` is a bounded ``Box``.

    Q-functionals sample candidate actions uniformly in the box and DDPG-style actors
    squash into it, so every algorithm here needs finite bounds.

    :param action_space: the (per-agent or joint) action space
    :param algo: who needs it, for the message
    """
    if not isinstance(action_space, spaces.Box):
        raise ValueError(
            f"{algo} needs a continuous Box action space, got {action_space} ({type(action_space).__name__}); "
            "for discrete actions use SB3's DQN"
        )
    if not (np.all(np.isfinite(action_space.low)) and np.all(np.isfinite(action_space.high))):
        raise ValueError(f"{algo} needs a bounded Box action space with finite bounds, got {action_space}")


def require_agents_layout(env: Any, algo: str) -> int:
    """The number of agents of an agents-layout VecEnv; a clear error for anything else.

    :param env: the resolved env (not ``None``)
    :param algo: algorithm name, for the message
    :raises ValueError: an env without ``n_agents`` or of another layout
    """
    n_agents = getattr(env, "n_agents", None)
    if n_agents is None or getattr(env, "layout", None) != "agents":
        raise ValueError(
            f"{algo} needs a multi-agent VecEnv with the agents layout "
            f"(sb3_mqf.envs.make_vec_env(env_id, layout='agents')), got {env!r}"
        )
    return int(n_agents)


def indices_per_copy(env: Any) -> int:
    """VecEnv indices per environment copy: ``n_agents`` on the agents layout, else 1.

    **The counting convention.** SB3 counts one timestep per VecEnv index. On the
    agents layout every agent of every copy is one index, so there ``learn(total_timesteps)``
    runs ``total_timesteps / n_agents`` environment steps and ``learning_starts`` and
    ``buffer_size`` count agent transitions, while ``train_freq`` and ``gradient_steps``
    count VecEnv steps (one step of every copy). This number converts: SB3 timesteps =
    environment steps * ``indices_per_copy``. It is also the stride between the first
    indices of two copies, where the layouts report each copy's episode.
    """
    return int(env.n_agents) if getattr(env, "layout", None) == "agents" else 1


# -- exploration noise -------------------------------------------------------------


def check_noise(noise_type: str | None, noise_std: float) -> None:
    """Raise a clear ``ValueError`` on an unknown ``noise_type`` or a negative ``noise_std``.

    :param noise_type: one of :data:`NOISE_TYPES` or ``None``
    :param noise_std: standard deviation of the noise
    """
    if noise_type is not None and noise_type not in NOISE_TYPES:
        raise ValueError(f"unknown noise_type {noise_type!r}; valid noise types: {list(NOISE_TYPES)} or None")
    if noise_std < 0:
        raise ValueError(f"noise_std must be >= 0, got {noise_std!r}")


def make_action_noise(
    noise_type: str | None, noise_std: float | Sequence[float], action_space: spaces.Box
) -> ActionNoise | None:
    """Build one index's exploration noise (SB3 vectorises it over the VecEnv indices itself).

    :param noise_type: ``"ornstein-uhlenbeck"`` (temporally correlated, the paper's
        choice for IDDPG and CDDPG), ``"normal"`` (Gaussian), or ``None`` for no noise
    :param noise_std: standard deviation (``sigma``) of the noise in the scaled
        ``[-1, 1]`` action space, where SB3 adds it; one number or one per action dimension
    :param action_space: the action space of one VecEnv index (sets the noise's shape)
    :return: the noise, or ``None`` when ``noise_type`` is ``None``
    :raises ValueError: unknown ``noise_type``, negative ``noise_std``, or one ``noise_std``
        per dimension of the wrong length
    """
    check_noise(noise_type, float(np.min(noise_std)))
    if noise_type is None:
        return None
    mean = np.zeros(action_space.shape, dtype=np.float32)
    try:
        sigma = np.broadcast_to(np.asarray(noise_std, dtype=np.float32), action_space.shape).copy()
    except ValueError:
        raise ValueError(
            f"noise_std {noise_std!r} does not fit the action shape {action_space.shape}: "
            "give one number or one per action dimension"
        ) from None
    if noise_type == "normal":
        return NormalActionNoise(mean=mean, sigma=sigma)
    return OrnsteinUhlenbeckActionNoise(mean=mean, sigma=sigma, theta=OU_THETA, dt=OU_DT)


# -- two learning rates ------------------------------------------------------------


class CriticLearningRate(_OffPolicyBase):
    """Mixin for an SB3 off-policy actor-critic: the actors train at ``learning_rate``, the
    critics at ``critic_learning_rate`` (``None``: the same), both schedules or floats.

    The paper's DDPG family uses two rates; SB3's ``DDPG`` has one. A class using it sets
    ``critic_learning_rate`` in ``__init__`` and returns its critics' optimizer from
    ``critic_optimizer``.
    """

    critic_learning_rate: float | Schedule | None
    critic_lr_schedule: Schedule

    if TYPE_CHECKING:

        @property
        @abstractmethod
        def critic_optimizer(self) -> th.optim.Optimizer:
            """The critics' optimizer, a property of the class using the mixin."""

    def _setup_model(self) -> None:
        super()._setup_model()
        rate = self.learning_rate if self.critic_learning_rate is None else self.critic_learning_rate
        self.critic_lr_schedule = FloatSchedule(rate)
        update_learning_rate(self.critic_optimizer, self.critic_lr_schedule(1.0))

    def _update_learning_rate(self, optimizers: list[th.optim.Optimizer] | th.optim.Optimizer) -> None:
        """Set the critics' optimizer to ``critic_learning_rate`` and every other to ``learning_rate``."""
        progress = self._current_progress_remaining
        actor_lr, critic_lr = self.lr_schedule(progress), self.critic_lr_schedule(progress)
        self.logger.record("train/learning_rate", actor_lr)
        self.logger.record("train/critic_learning_rate", critic_lr)
        for optimizer in optimizers if isinstance(optimizers, list) else [optimizers]:
            update_learning_rate(optimizer, critic_lr if optimizer is self.critic_optimizer else actor_lr)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "critic_lr_schedule"]


# -- settings that would train on nonsense -------------------------------------------


def check_finite_positive(name: str, value: Any, optional: bool = False) -> None:
    """Refuse a setting that is not a finite number > 0 (``None`` too, when ``optional``).

    A ``max_grad_norm`` below 0 makes torch's ``clip_grad_norm_`` flip every gradient (gradient
    ascent); an infinite learning rate turns every weight into NaN.
    """
    if optional and value is None:
        return
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and 0 < value < math.inf):
        expected = "None or a finite number > 0" if optional else "a finite number > 0"
        raise ValueError(f"{name}={value!r} is out of range: expected {expected}")


def check_train_freq(train_freq: Any) -> None:
    """Refuse a ``train_freq`` SB3 would only assert on once training starts: an int >= 1, or
    ``(n >= 1, "step" | "episode")``."""
    n, unit = (
        (train_freq, "step") if not isinstance(train_freq, (tuple, list)) else (tuple(train_freq) + ("",))[:2]
    )
    unit = getattr(unit, "value", unit)  # SB3's TrainFrequencyUnit
    if not (_is_int(n) and n >= 1 and unit in ("step", "episode")):
        raise ValueError(
            f"train_freq={train_freq!r} is out of range: expected an integer >= 1 or (n >= 1, 'step' | 'episode')"
        )


def check_optimizer(policy_kwargs: dict[str, Any] | None) -> None:
    """Refuse an optimizer whose ``step`` needs a closure (``LBFGS``): SB3-style updates call ``step()``."""
    optimizer = (policy_kwargs or {}).get("optimizer_class")
    if isinstance(optimizer, type) and issubclass(optimizer, th.optim.LBFGS):
        raise ValueError(
            f"optimizer_class={optimizer.__name__} needs a closure in step(), which these updates do not pass; "
            "use Adam, AdamW, RMSprop, SGD, ..."
        )


def check_learning_rate(learning_rate: Any, name: str = "learning_rate") -> None:
    """Refuse a constant learning rate that is not a finite number > 0 (schedules are callables)."""
    if not callable(learning_rate):
        check_finite_positive(name, learning_rate)


def check_finite_loss(algorithm: Any, value: float, what: str = "loss") -> None:
    """Stop training at a non-finite loss: every further step would spread NaN through the weights.

    :raises FloatingPointError: naming the algorithm, the loss, the update and the likely causes
    """
    if not math.isfinite(value):
        raise FloatingPointError(
            f"{type(algorithm).__name__}: the {what} is {value} at update {algorithm._n_updates} "
            f"({algorithm.num_timesteps} timesteps): the learning rate is too high or rewards / "
            "observations hold NaN or inf; the weights can no longer be trusted"
        )


def check_off_policy_args(
    buffer_size: int, learning_starts: int, batch_size: int, tau: float, gamma: float, gradient_steps: int
) -> None:
    """Refuse SB3 off-policy settings outside their range, naming the value and the range.

    SB3 accepts ``gamma=5`` or ``buffer_size=0`` and trains on them until the weights diverge
    or the buffer fails; these checks fail at construction instead.
    """
    checks = (
        ("gamma", gamma, isinstance(gamma, (int, float)) and 0.0 <= gamma <= 1.0, "a number in [0, 1]"),
        ("tau", tau, isinstance(tau, (int, float)) and 0.0 < tau <= 1.0, "a number in (0, 1]"),
        ("buffer_size", buffer_size, _is_int(buffer_size) and buffer_size >= 1, "an integer >= 1"),
        ("batch_size", batch_size, _is_int(batch_size) and batch_size >= 1, "an integer >= 1"),
        (
            "learning_starts",
            learning_starts,
            _is_int(learning_starts) and learning_starts >= 0,
            "an integer >= 0",
        ),
        (
            "gradient_steps",
            gradient_steps,
            _is_int(gradient_steps) and (gradient_steps >= 1 or gradient_steps == -1),
            "an integer >= 1, or -1 (as many as environment steps collected)",
        ),
    )
    for name, value, valid, expected in checks:
        if not valid:
            raise ValueError(f"{name}={value!r} is out of range: expected {expected}")


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


class WrongAlgorithmError(ValueError):
    """A model file saved by another algorithm class than the one loading it."""


class SameClassOnLoad(_OffPolicyBase):
    """Mixin for an SB3 off-policy algorithm: save the class's name with the model, and refuse to
    load a model that another class saved (SB3 would load ``mqf.zip`` into ``IQF`` without a word).

    Models saved before the name was recorded load as before.
    """

    saved_by: str

    def _setup_model(self) -> None:
        self.__dict__.setdefault("saved_by", type(self).__name__)  # at load, the saved name is already here
        super()._setup_model()

    @classmethod
    def load(cls, path: Any, *args: Any, **kwargs: Any) -> Any:
        model = super().load(path, *args, **kwargs)
        if model.saved_by != cls.__name__:
            raise WrongAlgorithmError(
                f"{path} was saved by {model.saved_by}, not by {cls.__name__}: load it with {model.saved_by}.load"
            )
        return model


class BudgetChecks(_OffPolicyBase):
    """Mixin for an SB3 off-policy algorithm: refuse a minibatch larger than the replay buffer
    holds, and warn of a budget that ends before ``learning_starts`` (no gradient step)."""

    def _setup_model(self) -> None:
        super()._setup_model()
        buffer = cast(ReplayBuffer, self.replay_buffer)  # built by OffPolicyAlgorithm._setup_model
        rows_per_sample = getattr(buffer, "n_agents", 1)  # a joint sample holds a copy's agents
        capacity = buffer.buffer_size * buffer.n_envs // rows_per_sample
        if self.batch_size > capacity:
            raise ValueError(
                f"batch_size={self.batch_size} is larger than the replay buffer holds ({capacity} "
                "samples): raise buffer_size or lower batch_size"
            )

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: Any = None,
        reset_num_timesteps: bool = True,
        *args: Any,
        **kwargs: Any,
    ) -> Any:
        budget = total_timesteps + (0 if reset_num_timesteps else self.num_timesteps)
        if self.learning_starts >= budget:
            # A warning, not an error: filling a buffer with random actions before timing or
            # loading is a use. The command line refuses such a budget outright.
            warnings.warn(
                f"learning_starts={self.learning_starts} is not below the budget of {budget} timesteps, "
                "so no gradient step will be taken: lower learning_starts or train longer",
                stacklevel=3,
            )
        return super()._setup_learn(total_timesteps, callback, reset_num_timesteps, *args, **kwargs)
