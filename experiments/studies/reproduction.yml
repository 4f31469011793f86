# The reproduction campaign (docs/results.md, "The reproduction campaign"): the paper's settings
# (zoo_configs/) on every scenario. Budgets are env steps, warm-up included. The authors' code ran
# (--max_step in their services/) 2A2L and 5A5L 500 000, IC-PP 2 000 000, S-PP 6 000 000, 2A1W
# 1 000 000 and 4A2W 1 500 000 steps: the walker lines are at the full budget, the others are
# cut budgets (the full run stopped early: schedules keep their full-budget length).
#   python experiments/campaign.py run experiments/studies/reproduction.yml --tier 1 --commit
out: results/reproduction
logs: logs/reproduction
lines:
  - {tier: 1, env: LandmarkCapture-2A2L-v0, budget: 50000, seeds: 5, arms: [mqf, iqf]}
  - {tier: 1, env: LandmarkCapture-2A2L-v0, budget: 50000, seeds: 3, arms: [mqf_qmix, cqf, iddpg, cddpg, maddpg, maddpg_team]}
  - {tier: 1, env: MultiWalkerLegs-2A1W-v0, budget: 1000000, seeds: 5, arms: [mqf, iqf]}
  - {tier: 1, env: MultiWalkerLegs-2A1W-v0, budget: 1000000, seeds: 3, arms: [iddpg, maddpg_team]}
  - {tier: 2, env: LandmarkCapture-5A5L-v0, budget: 50000, seeds: 5, arms: [mqf, iqf]}
  - {tier: 2, env: LandmarkCapture-5A5L-v0, budget: 50000, seeds: 3, arms: [mqf_qmix, cqf, iddpg, cddpg, maddpg, maddpg_team]}
  - {tier: 2, env: PredatorPrey-ICPP-v0, budget: 500000, seeds: 5, arms: [mqf, iqf]}
  - {tier: 2, env: PredatorPrey-ICPP-v0, budget: 500000, seeds: 3, arms: [mqf_qmix, cqf, iddpg, cddpg, maddpg, maddpg_team]}
  - {tier: 2, env: MultiWalkerLegs-2A1W-v0, budget: 1000000, seeds: 3, arms: [mqf_qmix, cqf]}
  - {tier: 3, env: PredatorPrey-SPP-v0, budget: 500000, seeds: 5, arms: [mqf, iqf]}
  - {tier: 3, env: PredatorPrey-SPP-v0, budget: 500000, seeds: 3, arms: [iddpg, maddpg_team, cqf]}
  - {tier: 3, env: MultiWalkerLegs-4A2W-v0, budget: 1500000, seeds: 5, arms: [mqf, iqf]}
  - {tier: 3, env: MultiWalkerLegs-4A2W-v0, budget: 1500000, seeds: 3, arms: [iddpg, maddpg_team]}
