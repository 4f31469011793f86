algo: matd3
label: MATD3-Ind
label_given: false
env: LandmarkCapture-2A2L-v0
env_folder: LandmarkCapture-2A2L-v0
seed: 1
run: '2'
vec_env: dummy
layout: agents
n_agents: 2
indices_per_copy: 2
conf_file: /work/runenv/lib/python3.11/site-packages/sb3_mqf/zoo_configs/matd3.yml
conf_entry: LandmarkCapture-2A2L-v0
hyperparams:
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 1
  reward: individual
  learning_rate: 0.001
  critic_learning_rate: 0.001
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
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)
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
    n_timesteps: 1000000
    learning_starts: 20000
    buffer_size: 1000000
    eval_freq: 10000
    save_freq: 100000
keep_checkpoints: null
eval_episodes: 10
device: cpu
tensorboard_log: null
command: python experiments/campaign.py run /work/main/experiments/studies/full_budget.yml
  --only LandmarkCapture-2A2L-v0 --arms matd3 --seeds 1 --jobs 1 --commit --deadline
  02:50
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
sb3_updates:
  train_freq:
  - 50
  - step
  gradient_steps: 1
  n_copies: 1
status: complete
training_seconds: 1116.3
machine:
  host: vm
  cpus: 2
  torch_threads: 1
