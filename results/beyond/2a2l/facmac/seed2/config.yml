algo: facmac
label: FACMAC
env: LandmarkCapture-2A2L-v0
env_folder: LandmarkCapture-2A2L-v0
seed: 2
run: '3'
layout: agents
n_agents: 2
indices_per_copy: 2
conf_file: /work/main/zoo_configs/facmac.yml
conf_entry: LandmarkCapture-2A2L-v0
hyperparams:
  n_timesteps: 50000
  policy: MlpPolicy
  n_envs: 1
  mixer: qmix
  mixer_kwargs:
    embed_dim: 64
    hypernet_embed: 64
  normalize_state: true
  learning_rate: 0.01
  critic_learning_rate: 0.01
  buffer_size: 250000
  learning_starts: 1600
  batch_size: 32
  tau: 0.001
  gamma: 0.85
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  max_grad_norm: 0.5
  action_reg: 0.001
  share_parameters: true
  agent_id: true
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.ReLU, optimizer_kwargs=dict(eps=0.01))
  full_n_timesteps: 500000
schedules:
  full_budget: 500000
  cut_budget: 50000
  full_run_stopped_early: true
timesteps:
  env_steps:
    n_timesteps: 50000
    learning_starts: 1600
    buffer_size: 250000
    eval_freq: 5000
    save_freq: null
  sb3_timesteps:
    n_timesteps: 100000
    learning_starts: 3200
    buffer_size: 500000
    eval_freq: 10000
    save_freq: null
keep_checkpoints: null
eval_episodes: 10
device: auto
tensorboard_log: null
command: sb3-mqf train --algo facmac --env LandmarkCapture-2A2L-v0 -n 50000 --seeds
  0 1 2 --n-jobs 2 -f logs/beyond --eval-freq 5000 --eval-episodes 10 --no-progress
  --verbose 0
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
status: complete
