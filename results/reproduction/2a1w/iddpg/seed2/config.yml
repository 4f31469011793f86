algo: iddpg
label: IDDPG
env: MultiWalkerLegs-2A1W-v0
env_folder: MultiWalkerLegs-2A1W-v0
seed: 2
run: '1'
layout: agents
n_agents: 2
indices_per_copy: 2
conf_file: /work/runner/v-da298e4/lib/python3.11/site-packages/sb3_mqf/zoo_configs/iddpg.yml
conf_entry: MultiWalkerLegs-2A1W-v0
hyperparams:
  n_timesteps: 1000000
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
  share_parameters: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, actor_activation_fn=nn.Tanh)
  full_n_timesteps: 10000000
schedules:
  full_budget: 10000000
  cut_budget: 1000000
  full_run_stopped_early: true
timesteps:
  env_steps:
    n_timesteps: 1000000
    learning_starts: 10000
    buffer_size: 500000
    eval_freq: 10000
    save_freq: 100000
  sb3_timesteps:
    n_timesteps: 2000000
    learning_starts: 20000
    buffer_size: 1000000
    eval_freq: 20000
    save_freq: 200000
keep_checkpoints: null
eval_episodes: 10
device: auto
tensorboard_log: null
command: sb3-mqf train --algo iddpg --env MultiWalkerLegs-2A1W-v0 -n 1000000 --seed
  2 -f logs/reproduction/2a1w/seed2 --eval-freq 10000 --eval-episodes 10 --save-freq
  100000 --no-progress --verbose 0
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
status: complete
training_seconds: 4396.8
machine:
  host: vm
  cpus: 2
  torch_threads: 1
