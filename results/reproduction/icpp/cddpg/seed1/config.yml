algo: cddpg
label: CDDPG
env: PredatorPrey-ICPP-v0
env_folder: PredatorPrey-ICPP-v0
seed: 1
run: '1'
layout: central
n_agents: 3
indices_per_copy: 1
conf_file: /work/runner/v-add1d6f/lib/python3.11/site-packages/sb3_mqf/zoo_configs/cddpg.yml
conf_entry: PredatorPrey-ICPP-v0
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
  train_freq: 50
  gradient_steps: 1
  noise_type: ornstein-uhlenbeck
  noise_std: 0.15
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, actor_activation_fn=nn.Tanh)
  full_n_timesteps: 2000000
schedules:
  full_budget: 2000000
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
    n_timesteps: 500000
    learning_starts: 10000
    buffer_size: 500000
    eval_freq: 10000
    save_freq: 50000
keep_checkpoints: null
eval_episodes: 10
device: auto
tensorboard_log: null
command: sb3-mqf train --algo cddpg --env PredatorPrey-ICPP-v0 -n 500000 --seed 1
  -f logs/reproduction/icpp/seed1 --eval-freq 10000 --eval-episodes 10 --save-freq
  50000 --no-progress --verbose 0
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
status: complete
training_seconds: 543.7
machine:
  host: vm
  cpus: 2
  torch_threads: 1
