algo: mqf
label: MQF
env: LandmarkCapture-5A5L-v0
seed: 0
run: '1'
layout: agents
n_agents: 5
timestep_factor: 5
conf_file: /work/main/zoo_configs/mqf.yml
hyperparams:
  n_timesteps: 10000
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  share_parameters: false
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 1000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  exploration_fraction: 0.1
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial',
    rank=2, n_action_samples=1000)
timesteps:
  env_steps:
    n_timesteps: 10000
    learning_starts: 1000
    buffer_size: 500000
    eval_freq: 1000
    save_freq: null
  sb3_timesteps:
    n_timesteps: 50000
    learning_starts: 5000
    buffer_size: 2500000
    eval_freq: 5000
    save_freq: null
eval_episodes: 10
device: auto
tensorboard_log: null
command: sb3-mqf train --algo mqf --env LandmarkCapture-5A5L-v0 -n 10000 --seeds 0
  1 2 --n-jobs 1 -f logs/reproduce --eval-freq 1000 --eval-episodes 10 --no-progress
  --verbose 0 --hyperparams learning_starts:1000
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
