# MQF with the VDN mixer (agents layout); QMIX is zoo_configs/mqf_qmix.yml (--algo mqf_qmix)
# Hyperparameters of the paper's appendix tables, rl-baselines3-zoo format.
#
# Common to all scenarios (appendix): gamma 0.99, learning starts 10 000 steps, buffer 5e5,
# batch 512, Adam lr 1e-3, 256 units, tanh, polynomial basis of rank 2, uniform action
# sampling, one update (gradient step) every steps_per_update (= train_freq) steps.
# e-greedy: the appendix gives no schedule; we use DQN's (1.0 -> 0.05 over the first 10%).
# gaussian: N(0, 0.1) noise on the greedy action (the paper's Algorithm 1), epsilon off.
# Loss: MSE (the class default, the paper's). The ablation (docs/results.md, "What makes MQF
#   win") measured the Huber loss on independent learners with the authors' other settings
#   (iqf_authors --hyperparams loss:huber): +15.70 [+9.78, +21.62] on 5A5L (Welch p = 0.001,
#   3 seeds against 5), but -38.0 [-123.1, +47.1] on 2A1W (Welch p = 0.33, 5 seeds against 5).
#   It helps on one scenario of two, and on 5A5L only with an emulated defect (actions stored
#   scaled; unscaled, Huber minus MSE is -1.22, p = 0.70), so it is not the default; the paper-text IQF with Huber
#   (iqf_huber, 5A5L, two seeds) was 190.51 against IQF's 191.64 (Welch p = 0.30).
#   MQF with Huber on the paper's settings (p_huber, 5A5L, one seed): 190.43 against MQF's
#   182.64 +- 7.11 over five seeds, not established.
# The paper does not say which mixer its tables used; mqf (VDN) and mqf_qmix (QMIX) share
# every other value. `--algo mqf --hyperparams mixer:qmix` runs QMIX too (logged under logs/mqf/,
# labelled MQF-QMIX by plot and report).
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
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  exploration_fraction: 0.1
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000)"

LandmarkCapture-5A5L-v0:  # 5A5L: 10000 episodes x 50 steps, 5 runs
  n_timesteps: 500000
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  exploration_fraction: 0.1
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000)"

PredatorPrey-SPP-v0:  # S-PP: 120000 episodes x 50 steps, 3 runs
  n_timesteps: 6000000
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000)"

PredatorPrey-ICPP-v0:  # IC-PP: 40000 episodes x 50 steps, 3 runs
  n_timesteps: 2000000
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000)"

MultiWalkerLegs-2A1W-v0:  # 2A1W: 20000 episodes x 500 steps, 10 runs
  n_timesteps: 10000000
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=10000)"

MultiWalkerLegs-4A2W-v0:  # 4A2W: 30000 episodes x 500 steps, 5 runs
  n_timesteps: 15000000
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=10000)"


# default: any env this file does not list, e.g. a PettingZoo env given as module:callable
# (--env mpe2.simple_spread_v3:parallel_env --env-kwargs continuous_actions:True). The paper's
# common settings, as in the S-PP entry (its exploration noise and update period), with the
# particle scenarios' budget of 10 000 episodes x 50 steps; tune n_timesteps to the env.
default:
  n_timesteps: 500000
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000)"
