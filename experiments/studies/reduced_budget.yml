# The first reproduction, at reduced budgets (docs/results.md, "Reduced-budget reproduction"):
# the paper's settings but learning from 1 000 env steps, final greedy evaluations of 100
# episodes in one env copy (2A1W: 20). Its committed cells were run by the shell scripts of the
# time (`git show 4500b8e:benchmarks/reproduce.sh`, `collect.sh`), as these lines say.
#   python experiments/campaign.py run experiments/studies/reduced_budget.yml --commit
out: results/reduced_budget
logs: logs/reduced_budget
lines:
  - env: LandmarkCapture-2A2L-v0
    budget: 10000
    seeds: 3
    arms: [mqf, iqf, iddpg, maddpg_team, maddpg, cddpg, cqf, mqf_qmix]
    hyperparams: [learning_starts:1000]
    eval_freq: 1000
    final_episodes: 100
    final_n_envs: 1
  - env: LandmarkCapture-5A5L-v0
    budget: 10000
    seeds: 3
    arms: [mqf, iqf, iddpg, maddpg_team, cqf, cddpg, maddpg, mqf_qmix]
    hyperparams: [learning_starts:1000]
    eval_freq: 1000
    final_episodes: 100
    final_n_envs: 1
  - env: PredatorPrey-SPP-v0
    budget: 50000
    seeds: 3
    arms: [mqf, iqf, iddpg, maddpg_team]
    hyperparams: [learning_starts:1000]
    eval_freq: 5000
    final_episodes: 100
    final_n_envs: 1
  - env: PredatorPrey-ICPP-v0
    budget: 50000
    seeds: 3
    arms: [mqf, iqf, iddpg, maddpg_team]
    hyperparams: [learning_starts:1000]
    eval_freq: 5000
    final_episodes: 100
    final_n_envs: 1
  - env: MultiWalkerLegs-2A1W-v0
    budget: 30000
    seeds: 3
    arms: [mqf, iqf, iddpg, maddpg_team]
    hyperparams: [learning_starts:1000]
    eval_freq: 5000
    eval_episodes: 5
    final_episodes: 20
    final_n_envs: 1
    authors_protocol: false
