algo: mqf_authors
label: MQF-authors, no norm scaling
label_given: true
env: LandmarkCapture-5A5L-v0
env_folder: LandmarkCapture-5A5L-v0
seed: 0
run: '1'
vec_env: dummy
layout: agents
n_agents: 5
indices_per_copy: 5
conf_file: /work/runenv/lib/python3.11/site-packages/sb3_mqf/zoo_configs/mqf_authors.yml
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
  exploration_episode_power: 5
  warmup_policy: greedy
  stored_action_scale: 5.0
  policy_kwargs: dict(net_arch=[256,256,256,256],activation_fn=nn.Tanh,basis='polynomial',rank=2,scale_by_norm=False,n_action_samples=10000)
  full_n_timesteps: 500000
  exploration_fraction: 1.0
schedules:
  full_budget: 500000
  cut_budget: 50000
  full_run_stopped_early: true
  exploration: 1 / episode^(1/5)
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
device: cpu
tensorboard_log: null
command: python experiments/campaign.py run /work/main/experiments/studies/ablation.yml
  --tier arms --arms a_no_norm_scaling --seeds 0 --jobs 1 --commit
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
training_seconds: 5961.1
machine:
  host: vm
  cpus: 2
  torch_threads: 1
