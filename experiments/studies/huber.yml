# MQF with the reference code's Huber loss on 2A2L at the reduced budget (docs/results.md,
# "Huber loss"). Its committed cells were run by the shell scripts of the time (see reduced_budget.yml).
out: results/huber
logs: logs/huber
lines:
  - env: LandmarkCapture-2A2L-v0
    budget: 10000
    seeds: 3
    arms: [mqf]
    hyperparams: [learning_starts:1000, loss:huber]
    eval_freq: 1000
    final_episodes: 100
    final_n_envs: 1
