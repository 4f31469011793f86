# MQF-QMIX with pymarl's QMIX recipe (Rashid et al.'s reference code, default config):
# mqf_qmix.yml with RMSprop (lr 5e-4, alpha 0.99, eps 1e-5) instead of Adam, gradient-norm
# clipping at 10, double Q-learning, and a hard target copy every 200 episodes
# (target_update_interval, in environment steps: 200 x 50 = 10 000 for the particle
# scenarios, 200 x 500 = 100 000 for the walker legs) instead of soft updates with tau.
# The mixer reads the standardised state (normalize_state, on by default for QMIX).
# Everything else as mqf_qmix.yml; see that file for the sources and the counting convention.


LandmarkCapture-2A2L-v0:  # 2A2L: 10000 episodes x 50 steps, 5 runs
  n_timesteps: 500000
  policy: MlpQFunctional
  n_envs: 1
  mixer: qmix
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 5.0e-4  # pymarl
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  target_update_interval: 10000  # hard copy every 200 episodes (tau unused)
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  exploration_fraction: 0.1
  max_grad_norm: 10
  double_q: true
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000, optimizer_class=th.optim.RMSprop, optimizer_kwargs=dict(alpha=0.99, eps=1e-5))"

LandmarkCapture-5A5L-v0:  # 5A5L: 10000 episodes x 50 steps, 5 runs
  n_timesteps: 500000
  policy: MlpQFunctional
  n_envs: 1
  mixer: qmix
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 5.0e-4  # pymarl
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  target_update_interval: 10000  # hard copy every 200 episodes (tau unused)
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  exploration_fraction: 0.1
  max_grad_norm: 10
  double_q: true
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000, optimizer_class=th.optim.RMSprop, optimizer_kwargs=dict(alpha=0.99, eps=1e-5))"

PredatorPrey-SPP-v0:  # S-PP: 120000 episodes x 50 steps, 3 runs
  n_timesteps: 6000000
  policy: MlpQFunctional
  n_envs: 1
  mixer: qmix
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 5.0e-4  # pymarl
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  target_update_interval: 10000  # hard copy every 200 episodes (tau unused)
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  max_grad_norm: 10
  double_q: true
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000, optimizer_class=th.optim.RMSprop, optimizer_kwargs=dict(alpha=0.99, eps=1e-5))"

PredatorPrey-ICPP-v0:  # IC-PP: 40000 episodes x 50 steps, 3 runs
  n_timesteps: 2000000
  policy: MlpQFunctional
  n_envs: 1
  mixer: qmix
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 5.0e-4  # pymarl
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  target_update_interval: 10000  # hard copy every 200 episodes (tau unused)
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  max_grad_norm: 10
  double_q: true
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000, optimizer_class=th.optim.RMSprop, optimizer_kwargs=dict(alpha=0.99, eps=1e-5))"

MultiWalkerLegs-2A1W-v0:  # 2A1W: 20000 episodes x 500 steps, 10 runs
  n_timesteps: 10000000
  policy: MlpQFunctional
  n_envs: 1
  mixer: qmix
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 5.0e-4  # pymarl
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  target_update_interval: 100000  # hard copy every 200 episodes (tau unused)
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  max_grad_norm: 10
  double_q: true
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=10000, optimizer_class=th.optim.RMSprop, optimizer_kwargs=dict(alpha=0.99, eps=1e-5))"

MultiWalkerLegs-4A2W-v0:  # 4A2W: 30000 episodes x 500 steps, 5 runs
  n_timesteps: 15000000
  policy: MlpQFunctional
  n_envs: 1
  mixer: qmix
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 5.0e-4  # pymarl
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  target_update_interval: 100000  # hard copy every 200 episodes (tau unused)
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  max_grad_norm: 10
  double_q: true
  policy_kwargs: "dict(net_arch=[256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=10000, optimizer_class=th.optim.RMSprop, optimizer_kwargs=dict(alpha=0.99, eps=1e-5))"
