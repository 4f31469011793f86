algo: mqf_authors
label: MQF-authors, linear epsilon
label_given: true
env: LandmarkCapture-5A5L-v0
env_folder: LandmarkCapture-5A5L-v0
seed: 0
run: '1'
layout: agents
n_agents: 5
indices_per_copy: 5
conf_file: /work/runenv2/lib/python3.11/site-packages/sb3_mqf/zoo_configs/mqf_authors.yml
conf_entry: LandmarkCapture-5A5L-v0
hyperparams:
  n_timesteps: 50000
  policy: MlpQFunctional
  n_envs: 1
  mixer: vdn
  independent_minibatches: true
  mixed_terminal: all
  loss: huber
  share_parameters: false
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.01
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  reward_clip: 100
  exploration_episode_power: null
  warmup_policy: greedy
  stored_action_scale: 5.0
  policy_kwargs: dict(net_arch=[256, 256, 256, 256], activation_fn=nn.Tanh, basis='polynomial',
    rank=2, scale_by_norm=True, n_action_samples=10000)
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  exploration_fraction: 0.1
  full_n_timesteps: 500000
schedules:
  full_budget: 500000
  cut_budget: 50000
  full_run_stopped_early: true
  exploration_env_steps: 5000
timesteps:
  env_steps:
    n_timesteps: 50000
    learning_starts: 10000
    buffer_size: 500000
    eval_freq: 5000
    save_freq: 5000
  sb3_timesteps:
    n_timesteps: 250000
    learning_starts: 50000
    buffer_size: 2500000
    eval_freq: 25000
    save_freq: 25000
keep_checkpoints: null
eval_episodes: 10
device: auto
tensorboard_log: null
command: sb3-mqf train --algo mqf_authors --env LandmarkCapture-5A5L-v0 -n 50000 --seed
  0 -f logs/ablation/5a5l/seed0/a_linear_epsilon --eval-freq 5000 --eval-episodes
  10 --save-freq 5000 --no-progress --verbose 0 --hyperparams exploration_episode_power:None
  exploration_initial_eps:1.0 exploration_final_eps:0.05 exploration_fraction:0.1
  --label MQF-authors, linear epsilon
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
sb3_updates:
  train_freq:
  - 1
  - step
  gradient_steps: 1
  n_copies: 1
status: complete
training_seconds: 7049.7
machine:
  host: vm
  cpus: 2
  torch_threads: 1
