# MATD3-Ind (agents layout, individual rewards)
# Beyond the paper: MATD3 (MADDPG with TD3's twin critics, target policy smoothing and
# delayed actor updates) is not one of the paper's methods; there is no paper number to
# compare with. rl-baselines3-zoo format.
#
# reward: individual selects the variant; --algo matd3_team (MATD3-Team) reads this file with
# reward: team (sb3_mqf/zoo/algos.py).
# Where the values come from:
# - MADDPG's paper settings, as in zoo_configs/maddpg.yml (same budgets, networks, rates
#   and seeds): gamma 0.99, learning starts 10 000, buffer 5e5, batch 512, Adam, lr 1e-3
#   for actors and critics (critics 1e-2 on the walker legs), tau 0.01, 3 x 256 ReLU,
#   one update every 50 steps, N(0, 0.1) Gaussian exploration. learning_rate is the
#   actors', critic_learning_rate the critics'.
# - TD3's defaults (Fujimoto et al., 2018; SB3's TD3) for what MADDPG lacks: policy_delay 2
#   (actors and target networks updated every second critic update), target_policy_noise
#   0.2 and target_noise_clip 0.5 (in the scaled [-1, 1] action space), and twin critics
#   per agent (MATD3Policy's default n_critics=2).
#
# Counting convention: n_timesteps, learning_starts and buffer_size count
# ENVIRONMENT steps (one step of all agents), as in zoo_configs/maddpg.yml; on the
# agents layout the pipeline multiplies them by the number of agents
# (sb3_mqf.zoo.hyperparams.to_sb3_timesteps). train_freq and gradient_steps count
# environment steps. The runs per entry are MADDPG's: --seeds 0 1 2 ...


LandmarkCapture-2A2L-v0:  # 2A2L: 10000 episodes x 50 steps, 5 runs
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 1
  reward: individual
  learning_rate: 1.0e-3  # actors
  critic_learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  share_parameters: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)"

LandmarkCapture-5A5L-v0:  # 5A5L: 10000 episodes x 50 steps, 5 runs
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 1
  reward: individual
  learning_rate: 1.0e-3  # actors
  critic_learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  share_parameters: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)"

PredatorPrey-SPP-v0:  # S-PP: 120000 episodes x 50 steps, 3 runs
  n_timesteps: 6000000
  policy: MlpPolicy
  n_envs: 1
  reward: individual
  learning_rate: 1.0e-3  # actors
  critic_learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  share_parameters: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)"

PredatorPrey-ICPP-v0:  # IC-PP: 40000 episodes x 50 steps, 3 runs
  n_timesteps: 2000000
  policy: MlpPolicy
  n_envs: 1
  reward: individual
  learning_rate: 1.0e-3  # actors
  critic_learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  share_parameters: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)"

MultiWalkerLegs-2A1W-v0:  # 2A1W: 20000 episodes x 500 steps, 10 runs
  n_timesteps: 10000000
  policy: MlpPolicy
  n_envs: 1
  reward: individual
  learning_rate: 1.0e-3  # actors
  critic_learning_rate: 1.0e-2
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  share_parameters: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)"

MultiWalkerLegs-4A2W-v0:  # 4A2W: 30000 episodes x 500 steps, 5 runs
  n_timesteps: 15000000
  policy: MlpPolicy
  n_envs: 1
  reward: individual
  learning_rate: 1.0e-3  # actors
  critic_learning_rate: 1.0e-2
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  share_parameters: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)"


# default: any env this file does not list, e.g. a PettingZoo env given as module:callable
# (--env mpe2.simple_spread_v3:parallel_env --env-kwargs continuous_actions:True). The paper's
# common settings, as in the S-PP entry (its exploration noise and update period), with the
# particle scenarios' budget of 10 000 episodes x 50 steps; tune n_timesteps to the env.
default:
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 1
  reward: individual
  learning_rate: 1.0e-3  # actors
  critic_learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  share_parameters: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)"
