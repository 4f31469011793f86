algo: iqf
label: IQF
env: MultiWalkerLegs-2A1W-v0
seed: 2
run: '3'
layout: agents
n_agents: 2
timestep_factor: 2
conf_file: /work/main/zoo_configs/iqf.yml
hyperparams:
  n_timesteps: 30000
  policy: MlpQFunctional
  n_envs: 1
  share_parameters: false
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 1000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 50
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.Tanh, basis='polynomial',
    rank=2, n_action_samples=10000)
timesteps:
  env_steps:
    n_timesteps: 30000
    learning_starts: 1000
    buffer_size: 500000
    eval_freq: 5000
    save_freq: null
  sb3_timesteps:
    n_timesteps: 60000
    learning_starts: 2000
    buffer_size: 1000000
    eval_freq: 10000
    save_freq: null
eval_episodes: 5
device: auto
tensorboard_log: null
command: sb3-mqf train --algo iqf --env MultiWalkerLegs-2A1W-v0 -n 30000 --seeds 0
  1 2 --n-jobs 1 -f logs/reproduce --eval-freq 5000 --eval-episodes 5 --no-progress
  --verbose 0 --hyperparams learning_starts:1000
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
