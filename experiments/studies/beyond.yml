# Beyond the paper: FACMAC and MATD3 on 2A2L at the campaign's 50 000 env steps (docs/results.md,
# "Beyond the paper"). Its committed cells were run by `sb3-mqf train` and the collection script
# of the time (`git show 4500b8e:benchmarks/collect.sh`), as this line says.
out: results/beyond
logs: logs/beyond
lines:
  - env: LandmarkCapture-2A2L-v0
    budget: 50000
    seeds: 3
    arms: [facmac, matd3]
    final_episodes: 100
    final_n_envs: 1
