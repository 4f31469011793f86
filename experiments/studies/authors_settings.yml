# The authors'-settings study (docs/results.md, "The authors' settings"): MQF and IQF as the
# authors' code runs them (zoo_configs/*_authors.yml), and MQF on the paper's team reward.
#   python experiments/campaign.py run experiments/studies/authors_settings.yml --commit
out: results/authors_settings
logs: logs/authors_settings
lines:
  - {env: MultiWalkerLegs-2A1W-v0, budget: 1000000, seeds: 5, arms: [mqf_authors, mqf, iqf_authors]}
  - {env: LandmarkCapture-5A5L-v0, budget: 50000, seeds: 5, arms: [mqf_authors, iqf_authors]}
