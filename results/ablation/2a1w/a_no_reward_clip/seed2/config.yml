algo: mqf_authors
label: MQF-authors, no reward clip
label_given: true
env: MultiWalkerLegs-2A1W-v0
env_folder: MultiWalkerLegs-2A1W-v0
seed: 2
run: '3'
vec_env: dummy
layout: agents
n_agents: 2
indices_per_copy: 2
conf_file: /work/runenv/lib/python3.11/site-packages/sb3_mqf/zoo_configs/mqf_authors.yml
conf_entry: MultiWalkerLegs-2A1W-v0
hyperparams:
  n_timesteps: 1000000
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
  train_freq: 50
  gradient_steps: 1
  reward_clip: null
  noise_type: normal
  noise_std: 0.05
  exploration_initial_eps: 0.0
  exploration_final_eps: 0.0
  replay_buffer_kwargs:
    handle_timeout_termination: false
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial',
    rank=2, scale_by_norm=True, n_action_samples=10000)
schedules:
  full_budget: 1000000
  cut_budget: 1000000
  full_run_stopped_early: false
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
device: cpu
tensorboard_log: null
command: python experiments/campaign.py run /work/main/experiments/studies/ablation.yml
  --tier walkers --arms a_no_reward_clip --seeds 2 --jobs 1 --commit --deadline 14:58
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
sb3_updates:
  train_freq:
  - 50
  - step
  gradient_steps: 1
  n_copies: 1
status: complete
training_seconds: 2507.0
machine:
  host: vm
  cpus: 2
  torch_threads: 1
