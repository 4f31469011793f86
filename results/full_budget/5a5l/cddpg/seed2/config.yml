algo: cddpg
label: CDDPG
label_given: false
env: LandmarkCapture-5A5L-v0
env_folder: LandmarkCapture-5A5L-v0
seed: 2
run: '1'
vec_env: dummy
layout: central
n_agents: 5
indices_per_copy: 1
conf_file: /work/runenv/lib/python3.11/site-packages/sb3_mqf/zoo_configs/cddpg.yml
conf_entry: LandmarkCapture-5A5L-v0
hyperparams:
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 1
  learning_rate: 2.5e-05
  critic_learning_rate: 0.00025
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 10
  gradient_steps: 1
  noise_type: ornstein-uhlenbeck
  noise_std: 0.15
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, actor_activation_fn=nn.Tanh)
schedules:
  full_budget: 500000
  cut_budget: 500000
  full_run_stopped_early: false
timesteps:
  env_steps:
    n_timesteps: 500000
    learning_starts: 10000
    buffer_size: 500000
    eval_freq: 5000
    save_freq: 50000
  sb3_timesteps:
    n_timesteps: 500000
    learning_starts: 10000
    buffer_size: 500000
    eval_freq: 5000
    save_freq: 50000
keep_checkpoints: null
eval_episodes: 10
device: cpu
tensorboard_log: null
command: python experiments/campaign.py run /work/main/experiments/studies/full_budget.yml
  --only LandmarkCapture-5A5L-v0 --arms cddpg --seeds 2 --jobs 1 --commit --deadline
  12:00
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
sb3_updates:
  train_freq:
  - 10
  - step
  gradient_steps: 1
  n_copies: 1
status: complete
training_seconds: 2153.7
machine:
  host: vm
  cpus: 2
  torch_threads: 1
