# The DDPG family at the paper's full landmark budget (docs/results.md, "The DDPG family at the
# paper's full budget"), so that it compares with the paper's QF-family numbers at equal env steps.
#   python experiments/campaign.py run experiments/studies/full_budget.yml --commit
out: results/full_budget
logs: logs/full_budget
lines:
  - {env: LandmarkCapture-2A2L-v0, budget: 500000, seeds: 3, arms: [iddpg, cddpg, maddpg, maddpg_team]}
  - {env: LandmarkCapture-5A5L-v0, budget: 500000, seeds: 3, arms: [iddpg, cddpg, maddpg, maddpg_team]}
  - {env: LandmarkCapture-2A2L-v0, budget: 500000, seeds: 3, arms: [facmac, matd3]}
  - {env: LandmarkCapture-5A5L-v0, budget: 500000, seeds: 3, arms: [facmac, matd3]}
