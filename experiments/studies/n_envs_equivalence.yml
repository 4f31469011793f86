# Do env copies change what a run learns? (docs/benchmarks.md, "Campaign throughput"). MQF on
# 2A2L with one env copy and with 4 acting together, the update ratio kept (a gradient step per
# env step of any copy, `updates_per_vec_step`), 3 seeds each at 25 000 env steps (the 500 000-step
# run stopped early, schedules kept). Copies start episodes from other seeds, so the two arms see
# different data: the test is whether their final values are distinguishable over seeds.
#   python experiments/campaign.py run experiments/studies/n_envs_equivalence.yml --commit
out: results/n_envs_equivalence
logs: logs/n_envs_equivalence
arms:
  mqf_4_copies:
    algo: mqf
    label: MQF, 4 env copies
    hyperparams: [n_envs:4]
lines:
  - {env: LandmarkCapture-2A2L-v0, budget: 25000, seeds: 3, arms: [mqf, mqf_4_copies]}
