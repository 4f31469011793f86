# QF (single-agent Q-functionals) on gymnasium ids; not in the paper (a single-agent check)
# rl-baselines3-zoo format.
#
# Values of benchmarks/bench_pendulum.py (QF-polynomial2): 2 x 256 tanh, polynomial rank 2,
# 1000 action samples, N(0, 0.1) exploration noise, epsilon-greedy off.
#
# Single-agent: environment steps and SB3 timesteps coincide.


Pendulum-v1:
  n_timesteps: 20000
  policy: MlpQFunctional
  n_envs: 1
  learning_rate: 1.0e-3
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000)"


# default: any other registered gymnasium id with a Box action space (QF is single-agent):
# the Pendulum-v1 values above; tune n_timesteps to the env.
default:
  n_timesteps: 20000
  policy: MlpQFunctional
  n_envs: 1
  learning_rate: 1.0e-3
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000)"
