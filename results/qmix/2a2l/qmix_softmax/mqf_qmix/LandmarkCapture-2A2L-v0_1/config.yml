algo: mqf_qmix
label: MQF-QMIX
env: LandmarkCapture-2A2L-v0
env_folder: LandmarkCapture-2A2L-v0
seed: 0
run: '1'
layout: agents
n_agents: 2
indices_per_copy: 2
conf_file: /work/runner/v-33aea07/lib/python3.11/site-packages/sb3_mqf/zoo_configs/mqf_qmix.yml
conf_entry: LandmarkCapture-2A2L-v0
hyperparams:
  n_timesteps: 20000
  policy: MlpQFunctional
  n_envs: 1
  mixer: qmix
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
  exploration_fraction: 0.25
  policy_kwargs: dict(net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial',
    rank=2, n_action_samples=1000)
  mixer_kwargs:
    weights: softmax
  full_n_timesteps: 500000
schedules:
  full_budget: 500000
  cut_budget: 20000
  full_run_stopped_early: true
  exploration_env_steps: 5000
timesteps:
  env_steps:
    n_timesteps: 20000
    learning_starts: 1000
    buffer_size: 500000
    eval_freq: 2000
    save_freq: null
  sb3_timesteps:
    n_timesteps: 40000
    learning_starts: 2000
    buffer_size: 1000000
    eval_freq: 4000
    save_freq: null
keep_checkpoints: null
eval_episodes: 10
device: auto
tensorboard_log: null
command: sb3-mqf train --algo mqf_qmix --env LandmarkCapture-2A2L-v0 -n 20000 --seed
  0 -f docs/results_qmix/2a2l/qmix_softmax --eval-freq 2000 --eval-episodes 10 --no-progress
  --verbose 1 --log-interval 10 --hyperparams learning_starts:1000 exploration_fraction:0.25
  mixer_kwargs:dict(weights='softmax')
versions:
  sb3_mqf: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  python: 3.11.7
status: complete
training_seconds: 494.4
machine:
  host: vm
  cpus: 2
  torch_threads: 1
