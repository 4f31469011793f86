#!/usr/bin/env bash
# The reproduction campaign: every cell of benchmarks/reproduction_plan.txt in the given tiers,
# JOBS (default 2) at a time, one thread each, under nice; cells already collected in
# $OUT (default results/reproduction) are skipped, stopped ones resumed.
#
#   benchmarks/campaign.sh TIER... [--only ENV_ID]    e.g. benchmarks/campaign.sh 1 --only LandmarkCapture-2A2L-v0
#   benchmarks/campaign.sh --list TIER...              the cells left, without running them
#
# Nice values order processes of different sessions only without autogroup scheduling (on by
# default on many Linux distributions): with it every session gets an equal share of the cores,
# so work started in another session, even under nice 19, takes half of them from the runs.
# `sysctl kernel.sched_autogroup_enabled=0` (as root) turns it off; the campaign warns when it is on.
#
# Within a plan line the seeds are interleaved across methods (seed 0 of each, then seed 1,
# ...), so a campaign stopped early has balanced seeds. Each cell is
# benchmarks/reproduce_cell.sh (COMMIT=1 commits its results as it finishes). Then
#   sb3-mqf report -f results/reproduction --paper --statistics --per-seed -o results/reproduction/report.md
#   sb3-mqf plot -f results/reproduction -o results/reproduction/figures [--metric success]
set -euo pipefail
cd "$(dirname "$0")/.."
list=0 only=
tiers=()
while [ $# -gt 0 ]; do
  case $1 in
    --list) list=1 ;;
    --only) only=$2; shift ;;
    *) tiers+=("$1") ;;
  esac
  shift
done
[ ${#tiers[@]} -gt 0 ] || { sed -n 2,18p "$0"; exit 2; }
cells() {
  grep -v '^\s*#' benchmarks/reproduction_plan.txt | while read -r tier env budget seeds algos; do
    [ -n "$tier" ] || continue
    [[ " ${tiers[*]} " == *" $tier "* ]] || continue
    [ -z "$only" ] || [ "$env" = "$only" ] || continue
    for ((seed = 0; seed < seeds; seed++)); do
      for algo in $algos; do
        [ -f "${OUT:-results/reproduction}/$(benchmarks/scenario_dir.sh "$env")/$algo/seed$seed/final_evaluation.json" ] ||
          echo "$env $algo $seed $budget"
      done
    done
  done
}
if [ $list = 1 ]; then cells; exit 0; fi
if [ "$(cat /proc/sys/kernel/sched_autogroup_enabled 2>/dev/null)" = 1 ]; then
  echo "campaign: autogroup scheduling is on, so other sessions' work takes cores from these runs" \
    "whatever its nice value; as root: sysctl kernel.sched_autogroup_enabled=0" >&2
fi
cells | nice xargs -P "${JOBS:-2}" -L 1 benchmarks/reproduce_cell.sh
