# IC-PP of the reduced-budget reproduction at 150 000 env steps (docs/results.md, "IC-PP"), kept
# apart from results/reduced_budget: plot and report refuse to pool one method's runs of two
# budgets. Its committed cells were run by the shell scripts of the time (see reduced_budget.yml).
out: results/reduced_budget_150k
logs: logs/reduced_budget_150k
lines:
  - env: PredatorPrey-ICPP-v0
    budget: 150000
    seeds: 3
    arms: [mqf, iqf, iddpg, maddpg_team]
    hyperparams: [learning_starts:1000]
    eval_freq: 10000
    final_episodes: 100
    final_n_envs: 1
