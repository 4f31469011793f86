# FACMAC (Peng et al., 2021; agents layout, team reward)
# Beyond the paper: FACMAC is not one of the paper's methods; the MQF authors' logs hold
# FACMAC runs (final team reward 2A2L 75.2, 5A5L 194.2, S-PP 47.3, IC-PP 105.5, 2A1W 74.4,
# 4A2W 64.5), but the paper reports no number. rl-baselines3-zoo format.
#
# Per-agent critics Q_i(o_i, a_i) mixed by QMIX's monotonic mixing network conditioned on the
# global state (the concatenated observations, standardised with running statistics:
# normalize_state, on by default for QMIX), decentralised deterministic actors trained through
# the mixed value of the actors' joint action. learning_rate is the actors',
# critic_learning_rate that of the critics and the mixer.
#
# Where the values come from:
# - The MQF authors' FACMAC run names (facmac_run_*_lr001_b32_l3_n256 on the particle
#   scenarios, ..._b512_l3_n256 on the walker legs): learning rate 0.01, batch 32 (512 on
#   the walker legs), 3 x 256 networks. Their 'nb-update' token (5 on the landmarks, 1 on
#   predator-prey, 2 on the walker legs) is not documented (updates per step, steps per
#   update or a run index), so it is not used: FACMAC's one update per step stays.
# - Everything else from FACMAC's reference configs (oxwhirl/facmac): the particle-world
#   config facmac_pp for the landmark and predator-prey scenarios, the MAMuJoCo config
#   facmac_mamujoco for the walker legs (continuous-control locomotion):
#   * particles: gamma 0.85, tau 0.001, grad-norm clip 0.5, Gaussian exploration N(0, 0.1),
#     Adam with eps 0.01 for actors and critics, QMIX mixer with mixing width 64 and
#     hypernetwork width 64, one shared actor and one shared critic for all agents with the
#     agent id in the actor's input, replay of 5000 episodes (5000 x 50 = 250 000 steps);
#     FACMAC starts learning once the replay holds batch_size = 32 episodes, here
#     learning_starts 32 x 50 = 1600 steps (SB3 acts uniformly at random before it, FACMAC
#     with its noisy policy).
#   * walker legs: gamma 0.99, tau 0.001, grad-norm clip 0.5, Gaussian N(0, 0.1), Adam eps
#     0.01, QMIX widths 64 / 64, shared actor and critic without the agent id in the actor's
#     input (a shared critic here always gets it), replay 1e6 steps, 10 000 uniformly random
#     steps first (FACMAC's start_steps).
#   * action_reg 1e-3: FACMAC's actor loss adds 1e-3 * mean(mu^2) (reference learner).
#   Not reproduced: FACMAC's recurrent actors on the particle worlds (MLPs here, 3 x 256 as
#   the run names say) and their single-layer hypernetworks there (QMixMixer's weight
#   hypernetworks have two layers, as facmac_mamujoco's); its gradient clipping is per
#   agent here (and on the mixer alone), as the DDPG family's, not one norm over all agents.
#   FACMAC's weight_decay and td_lambda settings are not read by its continuous learner.
#
# Counting convention: n_timesteps, learning_starts and buffer_size count
# ENVIRONMENT steps (one step of all agents), as in zoo_configs/maddpg.yml; on the
# agents layout the pipeline multiplies them by the number of agents
# (sb3_mqf.zoo.hyperparams.to_sb3_timesteps). train_freq and gradient_steps count
# environment steps. Budgets and runs per entry are the paper's (as MADDPG's):
# --seeds 0 1 2 ...


LandmarkCapture-2A2L-v0:  # 2A2L: 10000 episodes x 50 steps, 5 runs
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 1
  mixer: qmix
  mixer_kwargs: {embed_dim: 64, hypernet_embed: 64}
  normalize_state: true
  learning_rate: 1.0e-2  # actors (run names: lr001)
  critic_learning_rate: 1.0e-2  # critics and mixer
  buffer_size: 250000
  learning_starts: 1600
  batch_size: 32  # run names: b32
  tau: 0.001
  gamma: 0.85
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  max_grad_norm: 0.5
  action_reg: 1.0e-3
  share_parameters: true
  agent_id: true
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU, optimizer_kwargs=dict(eps=0.01))"

LandmarkCapture-5A5L-v0:  # 5A5L: 10000 episodes x 50 steps, 5 runs
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 1
  mixer: qmix
  mixer_kwargs: {embed_dim: 64, hypernet_embed: 64}
  normalize_state: true
  learning_rate: 1.0e-2  # actors (run names: lr001)
  critic_learning_rate: 1.0e-2  # critics and mixer
  buffer_size: 250000
  learning_starts: 1600
  batch_size: 32  # run names: b32
  tau: 0.001
  gamma: 0.85
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  max_grad_norm: 0.5
  action_reg: 1.0e-3
  share_parameters: true
  agent_id: true
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU, optimizer_kwargs=dict(eps=0.01))"

PredatorPrey-SPP-v0:  # S-PP: 120000 episodes x 50 steps, 3 runs
  n_timesteps: 6000000
  policy: MlpPolicy
  n_envs: 1
  mixer: qmix
  mixer_kwargs: {embed_dim: 64, hypernet_embed: 64}
  normalize_state: true
  learning_rate: 1.0e-2  # actors (run names: lr001)
  critic_learning_rate: 1.0e-2  # critics and mixer
  buffer_size: 250000
  learning_starts: 1600
  batch_size: 32  # run names: b32
  tau: 0.001
  gamma: 0.85
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  max_grad_norm: 0.5
  action_reg: 1.0e-3
  share_parameters: true
  agent_id: true
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU, optimizer_kwargs=dict(eps=0.01))"

PredatorPrey-ICPP-v0:  # IC-PP: 40000 episodes x 50 steps, 3 runs
  n_timesteps: 2000000
  policy: MlpPolicy
  n_envs: 1
  mixer: qmix
  mixer_kwargs: {embed_dim: 64, hypernet_embed: 64}
  normalize_state: true
  learning_rate: 1.0e-2  # actors (run names: lr001)
  critic_learning_rate: 1.0e-2  # critics and mixer
  buffer_size: 250000
  learning_starts: 1600
  batch_size: 32  # run names: b32
  tau: 0.001
  gamma: 0.85
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  max_grad_norm: 0.5
  action_reg: 1.0e-3
  share_parameters: true
  agent_id: true
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU, optimizer_kwargs=dict(eps=0.01))"

MultiWalkerLegs-2A1W-v0:  # 2A1W: 20000 episodes x 500 steps, 10 runs
  n_timesteps: 10000000
  policy: MlpPolicy
  n_envs: 1
  mixer: qmix
  mixer_kwargs: {embed_dim: 64, hypernet_embed: 64}
  normalize_state: true
  learning_rate: 1.0e-2  # actors (run names: lr001)
  critic_learning_rate: 1.0e-2  # critics and mixer
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 512  # run names: b512
  tau: 0.001
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  max_grad_norm: 0.5
  action_reg: 1.0e-3
  share_parameters: true
  agent_id: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU, optimizer_kwargs=dict(eps=0.01))"

MultiWalkerLegs-4A2W-v0:  # 4A2W: 30000 episodes x 500 steps, 5 runs
  n_timesteps: 15000000
  policy: MlpPolicy
  n_envs: 1
  mixer: qmix
  mixer_kwargs: {embed_dim: 64, hypernet_embed: 64}
  normalize_state: true
  learning_rate: 1.0e-2  # actors (run names: lr001)
  critic_learning_rate: 1.0e-2  # critics and mixer
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 512  # run names: b512
  tau: 0.001
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  max_grad_norm: 0.5
  action_reg: 1.0e-3
  share_parameters: true
  agent_id: false
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU, optimizer_kwargs=dict(eps=0.01))"


# default: any env this file does not list, e.g. a PettingZoo env given as module:callable
# (--env mpe2.simple_spread_v3:parallel_env --env-kwargs continuous_actions:True): the
# particle-world settings, as in the S-PP entry, with the particle scenarios' budget of
# 10 000 episodes x 50 steps; tune n_timesteps (and learning_starts, 32 episodes) to the env.
default:
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 1
  mixer: qmix
  mixer_kwargs: {embed_dim: 64, hypernet_embed: 64}
  normalize_state: true
  learning_rate: 1.0e-2  # actors (run names: lr001)
  critic_learning_rate: 1.0e-2  # critics and mixer
  buffer_size: 250000
  learning_starts: 1600
  batch_size: 32  # run names: b32
  tau: 0.001
  gamma: 0.85
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  max_grad_norm: 0.5
  action_reg: 1.0e-3
  share_parameters: true
  agent_id: true
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU, optimizer_kwargs=dict(eps=0.01))"
