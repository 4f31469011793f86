algo: maddpg_team
label: MADDPG-Team
label_given: false
env: PredatorPrey-SPP-v0
env_folder: PredatorPrey-SPP-v0
seed: 2
run: '3'
vec_env: dummy
layout: agents
n_agents: 3
indices_per_copy: 3
conf_file: /work/runenv/lib/python3.11/site-packages/sb3_mqf/zoo_configs/maddpg.yml
conf_entry: PredatorPrey-SPP-v0
hyperparams:
  n_timesteps: 500000
  policy: MlpPolicy
  n_envs: 1
  reward: team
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
  share_parameters: false
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU)
  full_n_timesteps: 6000000
schedules:
  full_budget: 6000000
  cut_budget: 500000
  full_run_stopped_early: true
timesteps:
  env_steps:
    n_timesteps: 500000
    learning_starts: 10000
    buffer_size: 500000
    eval_freq: 10000
    save_freq: 50000
  sb3_timesteps:
    n_timesteps: 1500000
    learning_starts: 30000
    buffer_size: 1500000
    eval_freq: 30000
    save_freq: 150000
keep_checkpoints: null
eval_episodes: 10
device: cpu
tensorboard_log: null
command: python experiments/campaign.py run /work/main/experiments/studies/reproduction.yml
  --only PredatorPrey-SPP-v0 --arms maddpg_team --seeds 2 --jobs 1 --commit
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
training_seconds: 1552.3
machine:
  host: vm
  cpus: 2
  torch_threads: 1
