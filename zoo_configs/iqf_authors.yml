# iqf_authors: IQF as the authors' code ran it (yfindik/Mixed_Q-Functionals @ 39dcce4), on our engine.
# `sb3-mqf train --algo iqf_authors --env <scenario>`. The paper's text is `--algo iqf`;
# this file is for comparing with the published numbers and for the ablation of what differs.
# Every value below that differs from zoo_configs/iqf.yml is the authors' code's, cited:
#   TM = experiments/{mpe,walker}/training_mqf.py, AG = functional_critic/agents.py (MPE) and
#   agents_for_walkers.py (walkers), GH = hyper_parameters/global.hyper, SV = services/*.service.
#
# - budget n_timesteps: SV's --max_step (2A2L, 5A5L 500 000; IC-PP 2 000 000; S-PP 6 000 000;
#   2A1W 1 000 000; 4A2W 1 500 000). Their warm-up (learning_starts) comes before max_step;
#   ours counts inside the budget (1-2% of it at full budget).
# - train_freq: SV's --update_step (1 on the landmarks, 50 elsewhere), as in the paper.
# - net_arch: GH num_layers 3 on MPE, SV --num_layers 2 on the walkers; AG builds an input layer
#   plus num_layers hidden layers, all tanh (agents_for_walkers.py L144-154): 4 x 256 on MPE, 3 x 256
#   on the walkers (the paper: 3 x 256 and 2 x 256).
# - n_action_samples 10 000 everywhere: GH qstar_samples (targets) and interaction_qstar_samples
#   (acting), L17 and L40 (the paper: 1 000 on the particle scenarios).
# - tau 0.01: GH target_network_learning_rate L7, every scenario (the paper: 0.005 on MPE).
# - scale_by_norm: GH coefficient_scaling_exponent 2.0 L18, coefficients divided by ||k||^2
#   (agents_for_walkers.py L99-106, L464-468).
# - reward_clip 100: GH L11, rewards clipped per step before the target
#   (agents_for_walkers.py L571, agents.py L556).
# - loss mse: GH loss_type MSELoss L15 (IQF's own criterion, agents_for_walkers.py L182-187).
# - Landmarks (policy_type e_greedy in SV): exploration_episode_power 5, epsilon = 1 / episode^(1/5)
#   (GH policy_parameter 5.0 L12, agents_for_walkers.py L511-516), episodes counted from the first
#   after the warm-up (MPE TM L505: episodes + 1).
# - Gaussian-policy scenarios (IC-PP, S-PP, walkers): N(0, 0.05) noise on the greedy action, clipped
#   (GH noise_std 0.05 L22, agents_for_walkers.py L555-559; the paper: 0.1); epsilon off.
# - Particle scenarios: warmup_policy greedy, the untrained networks' greedy actions fill the
#   warm-up (MPE TM L366-390, L376: enact_policy(..., 'test')); the walkers warm up uniformly
#   (walker TM L466).
# - Particle scenarios: stored_action_scale, the agent's acceleration (5 landmark agents, 3
#   predators): their env scales the action array in place before it is stored
#   (multiagent/environment.py L185-189), while the greedy search samples a in [-1, 1]. A defect
#   emulated for the study only.
# - Walkers: replay_buffer_kwargs handle_timeout_termination False: their PettingZoo 1.23 reports the
#   500-step cut as a termination, so no bootstrap through it.
# Unchanged from the paper (and the same in their code): lr 1e-3, buffer 5e5, learning_starts
# 10 000, batch 512, gamma 0.99, rank-2 polynomial basis, uniform candidate sampling, one network
# per agent, Adam.

LandmarkCapture-2A2L-v0:  # 2A2L: SV --max_step 500000
  n_timesteps: 500000
  policy: MlpQFunctional
  n_envs: 1
  loss: mse
  share_parameters: false
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  reward_clip: 100
  exploration_episode_power: 5  # replaces the linear epsilon schedule
  warmup_policy: greedy
  stored_action_scale: 5.0
  policy_kwargs: "dict(net_arch=[256, 256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, scale_by_norm=True, n_action_samples=10000)"

LandmarkCapture-5A5L-v0:  # 5A5L: SV --max_step 500000
  n_timesteps: 500000
  policy: MlpQFunctional
  n_envs: 1
  loss: mse
  share_parameters: false
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  reward_clip: 100
  exploration_episode_power: 5  # replaces the linear epsilon schedule
  warmup_policy: greedy
  stored_action_scale: 5.0
  policy_kwargs: "dict(net_arch=[256, 256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, scale_by_norm=True, n_action_samples=10000)"

PredatorPrey-SPP-v0:  # S-PP: SV --max_step 6000000
  n_timesteps: 6000000
  policy: MlpQFunctional
  n_envs: 1
  loss: mse
  share_parameters: false
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  reward_clip: 100
  noise_type: normal
  noise_std: 0.05
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  warmup_policy: greedy
  stored_action_scale: 3.0
  policy_kwargs: "dict(net_arch=[256, 256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, scale_by_norm=True, n_action_samples=10000)"

PredatorPrey-ICPP-v0:  # IC-PP: SV --max_step 2000000
  n_timesteps: 2000000
  policy: MlpQFunctional
  n_envs: 1
  loss: mse
  share_parameters: false
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  reward_clip: 100
  noise_type: normal
  noise_std: 0.05
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  warmup_policy: greedy
  stored_action_scale: 3.0
  policy_kwargs: "dict(net_arch=[256, 256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, scale_by_norm=True, n_action_samples=10000)"

MultiWalkerLegs-2A1W-v0:  # 2A1W: SV --max_step 1000000
  n_timesteps: 1000000
  policy: MlpQFunctional
  n_envs: 1
  loss: mse
  share_parameters: false
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  reward_clip: 100
  noise_type: normal
  noise_std: 0.05
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  replay_buffer_kwargs: {handle_timeout_termination: false}
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, scale_by_norm=True, n_action_samples=10000)"

MultiWalkerLegs-4A2W-v0:  # 4A2W: SV --max_step 1500000
  n_timesteps: 1500000
  policy: MlpQFunctional
  n_envs: 1
  loss: mse
  share_parameters: false
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  reward_clip: 100
  noise_type: normal
  noise_std: 0.05
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  replay_buffer_kwargs: {handle_timeout_termination: false}
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, scale_by_norm=True, n_action_samples=10000)"
