algo: iddpg
label: IDDPG
env: PredatorPrey-SPP-v0
seed: 0
run: '1'
layout: agents
n_agents: 3
timestep_factor: 3
conf_file: /work/main/zoo_configs/iddpg.yml
hyperparams:
  n_timesteps: 50000
  policy: MlpPolicy
  n_envs: 1
  learning_rate: 2.5e-05
  critic_learning_rate: 0.00025
  buffer_size: 500000
  learning_starts: 1000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: ornstein-uhlenbeck
  noise_std: 0.15
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, actor_activation_fn=nn.Tanh)
timesteps:
  env_steps:
    n_timesteps: 50000
    learning_starts: 1000
    buffer_size: 500000
    eval_freq: 5000
    save_freq: null
  sb3_timesteps:
    n_timesteps: 150000
    learning_starts: 3000
    buffer_size: 1500000
    eval_freq: 15000
    save_freq: null
eval_episodes: 10
device: auto
tensorboard_log: null
command: sb3-mqf train --algo iddpg --env PredatorPrey-SPP-v0 -n 50000 --seeds 0 1
  2 --n-jobs 1 -f logs/reproduce --eval-freq 5000 --eval-episodes 10 --no-progress
  --verbose 0 --hyperparams learning_starts:1000
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
