# The main job's settings (scripts/quickstart.sh): MQF (VDN mixer) on 2A2L, short enough for a
# laptop. rl-baselines3-zoo format, read with --conf-file; counts are environment steps.
#
# The paper's 2A2L entry (zoo_configs/mqf.yml) with two changes that make it learn within a
# few minutes: the uniformly random warm-up is 5 000 steps instead of 10 000, and epsilon decays
# from 1.0 to 0.05 over the whole 15 000-step run instead of over 50 000 steps. Measured on
# 2 cores (seeds 0 and 1): greedy success 0.85 and 0.55 at 10 000 steps, 1.0 for seed 0 at
# 12 000. The paper reports MQF at team reward 80.5, success 0.88, after 500 000 steps.
LandmarkCapture-2A2L-v0:
  n_timesteps: 15000
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  share_parameters: false  # one coefficient network per agent, as the paper
  learning_rate: 1.0e-3
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  exploration_fraction: 1.0
  policy_kwargs: "dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000)"
