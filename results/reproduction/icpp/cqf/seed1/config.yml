algo: cqf
label: CQF
env: PredatorPrey-ICPP-v0
env_folder: PredatorPrey-ICPP-v0
seed: 1
run: '1'
layout: central
n_agents: 3
indices_per_copy: 1
conf_file: /work/runner/v-add1d6f/lib/python3.11/site-packages/sb3_mqf/zoo_configs/cqf.yml
conf_entry: PredatorPrey-ICPP-v0
hyperparams:
  n_timesteps: 500000
  policy: MlpQFunctional
  n_envs: 1
  learning_rate: 0.001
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
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial',
    rank=2, n_action_samples=1000)
  full_n_timesteps: 2000000
  exploration_fraction: 0.4
schedules:
  full_budget: 2000000
  cut_budget: 500000
  full_run_stopped_early: true
  exploration_env_steps: 200000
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
command: sb3-mqf train --algo cqf --env PredatorPrey-ICPP-v0 -n 500000 --seed 1 -f
  logs/reproduction/icpp/seed1 --eval-freq 10000 --eval-episodes 10 --save-freq 50000
  --no-progress --verbose 0
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
status: complete
training_seconds: 677.5
machine:
  host: vm
  cpus: 2
  torch_threads: 1
