# MADDPG-Ind (agents layout, individual rewards)
# Hyperparameters of the paper's appendix tables, rl-baselines3-zoo format.
#
# reward: individual selects the variant; --algo maddpg_team (MADDPG-Team) reads this file with
# reward: team (sb3_mqf/zoo/algos.py).
# Appendix: gamma 0.99, learning starts 10 000, buffer 5e5, batch 512, Adam, lr 1e-3 for
# actors and critics (critics 1e-2 on the walker legs), tau 0.01, 3 x 256, one update every
# 50 steps. learning_rate is the actors', critic_learning_rate the critics'.
# Activations: the appendix has ReLU actors on the particle scenarios and tanh actors on the
# walker legs, ReLU critics everywhere; MADDPGPolicy has one activation_fn for actors and
# critics, so the walker entries use ReLU for both (the critics' value).
# Exploration: the appendix gives none ('--'); N(0, 0.1) Gaussian noise, the class default.
#
# Counting convention: n_timesteps, learning_starts and buffer_size count
# ENVIRONMENT steps (one step of all agents), as the paper reports them; so do
# sb3-mqf train's --eval-freq and --save-freq. On the agents layout (IQF, MQF,
# IDDPG, MADDPG) SB3 counts one timestep per agent, so the pipeline multiplies
# these counts by the number of agents (sb3_mqf.zoo.hyperparams.to_sb3_timesteps)
# and writes both numbers into the run's config.yml. train_freq and
# gradient_steps count environment steps in both.
#
# n_timesteps = the appendix's max_episode x episode length (50 steps for the
# particle scenarios; 500 for the walker legs, where an episode also ends at a
# fall, so the paper's budget in steps was at most this). The appendix's
# nb_runs is the number of seeds: --seeds 0 1 2 ... (listed per entry below).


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
  share_parameters: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)"
