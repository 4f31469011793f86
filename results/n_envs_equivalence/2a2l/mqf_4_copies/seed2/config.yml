algo: mqf
label: MQF, 4 env copies
label_given: true
env: LandmarkCapture-2A2L-v0
env_folder: LandmarkCapture-2A2L-v0
seed: 2
run: '3'
vec_env: dummy
layout: agents
n_agents: 2
indices_per_copy: 2
conf_file: /work/runenv3/lib/python3.11/site-packages/sb3_mqf/zoo_configs/mqf.yml
conf_entry: LandmarkCapture-2A2L-v0
hyperparams:
  n_timesteps: 25000
  policy: MlpQFunctional
  n_envs: 4
  mixer: vdn
  share_parameters: false
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  exploration_fraction: 2.0
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial',
    rank=2, n_action_samples=1000)
  full_n_timesteps: 500000
schedules:
  full_budget: 500000
  cut_budget: 25000
  full_run_stopped_early: true
  exploration_env_steps: 50000
timesteps:
  env_steps:
    n_timesteps: 25000
    learning_starts: 10000
    buffer_size: 500000
    eval_freq: 5000
    save_freq: 2500
  sb3_timesteps:
    n_timesteps: 50000
    learning_starts: 20000
    buffer_size: 1000000
    eval_freq: 10000
    save_freq: 5000
keep_checkpoints: null
eval_episodes: 10
device: cpu
tensorboard_log: null
command: python experiments/campaign.py run /work/main/experiments/studies/n_envs_equivalence.yml
  --commit
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
sb3_updates:
  train_freq:
  - 1
  - step
  gradient_steps: 4
  n_copies: 4
status: complete
training_seconds: 581.1
machine:
  host: vm
  cpus: 2
  torch_threads: 1
