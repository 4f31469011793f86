#!/usr/bin/env bash
# Does MQF-QMIX learn once its mixer reads a standardised global state?
#
# Runs of MQF-VDN (mqf), MQF-QMIX with the state standardisation (mqf_qmix, the default),
# the same with the standardised state scaled by 0.1 (qmix_scale01), MQF-QMIX on the raw
# concatenated observations (normalize_state:False) and pymarl's QMIX recipe
# (mqf_qmix_pymarl), and MQF-QMIX with softmax mixing weights that bound its gain
# (qmix_softmax, mixer_kwargs weights='softmax') on 2A2L, plus one seed each of VDN and QMIX on 2A1W, in the order listed
# at the bottom (the first ten were run for results/qmix/diagnosis.md).
#
# Every run logs SB3's train/q_mean (the mean predicted Q_tot of the training batches) to
# <folder>/train_logs/<job>.log, evaluates greedily every 2 000 steps on 10 episodes (2A1W:
# 10 000 steps, 5 episodes) and is then evaluated by `sb3-mqf evaluate -n 50` (2A1W: -n 10).
# experiments/qmix_diagnosis.py measure plays 20 greedy episodes of the final model (5 on 2A1W) and writes
# <run>/returns.json: the discounted team return G_0 of an episode; the discounted
# return-to-go G_t of its steps, with the rewards continued 300 steps past the time limit
# (the value Q_tot estimates, since the targets bootstrap through time limits); the model's
# own Q_tot of the greedy actions on the same states; the agents' sum_i Q_i; and the mixer's
# gain dQ_tot/dQ_i (VDN: 1); its table writes <OUT>/summary.md from all runs. Model files,
# replay buffers and checkpoints are deleted afterwards.
#
#   bash experiments/qmix_diagnosis.sh                # every job, JOBS=2 at a time
#   bash experiments/qmix_diagnosis.sh 2a2l:vdn:0 ... # some jobs: <scenario>:<variant>:<seed>
#
# One 2A2L run (20 000 steps, 1 000 action samples, one gradient step per step) takes about
# 10 minutes on one core. OMP_NUM_THREADS=1 and nice are set here.
set -euo pipefail
cd "$(dirname "$0")/.."
export OUT=${OUT:-results/qmix}
export PY=${PY:-.venv/bin/python} SB3MQF=${SB3MQF:-.venv/bin/sb3-mqf}
export N_2A2L=${N_2A2L:-20000} N_2A1W=${N_2A1W:-20000}
JOBS=${JOBS:-2}

export KW="net_arch=[256, 256, 256], activation_fn=nn.Tanh, basis='polynomial', rank=2, n_action_samples=1000"

one() {  # <scenario>:<variant>:<seed>
  IFS=: read -r scen variant seed <<< "$1"
  case $scen in
    2a2l) env=LandmarkCapture-2A2L-v0 n=$N_2A2L freq=2000 episodes=10 final=50
          # epsilon 1 -> 0.05 over the first 5 000 steps (see results/qmix/diagnosis.md)
          common=(learning_starts:1000 exploration_fraction:$(awk "BEGIN{print 5000/$N_2A2L}")) ;;
    2a1w) env=MultiWalkerLegs-2A1W-v0 n=$N_2A1W freq=10000 episodes=5 final=10 common=(learning_starts:1000) ;;
  esac
  case $variant in
    vdn) algo=mqf extra=() ;;
    qmix) algo=mqf_qmix extra=() ;;
    qmix_raw) algo=mqf_qmix extra=(normalize_state:False) ;;
    pymarl) algo=mqf_qmix_pymarl extra=() ;;
    qmix_scale01) algo=mqf_qmix extra=("policy_kwargs:dict($KW, state_norm_scale=0.1)") ;;
    qmix_softmax) algo=mqf_qmix extra=("mixer_kwargs:dict(weights='softmax')") ;;
  esac
  dir=$OUT/$scen/$variant
  mkdir -p "$dir/train_logs"
  log=$dir/train_logs/${variant}_seed$seed.log
  if ! { [ -f "$log" ] && grep -q "model saved" "$log"; }; then
    OMP_NUM_THREADS=1 nice -n 10 $SB3MQF train --algo "$algo" --env "$env" -n "$n" --seed "$seed" \
      -f "$dir" --eval-freq "$freq" --eval-episodes "$episodes" --no-progress --verbose 1 --log-interval 10 \
      --hyperparams "${common[@]}" "${extra[@]}" > "$log" 2>&1
  fi
  # The run of this seed, found by its config (a training log names the folder where it was trained).
  run=$(dirname "$(grep -l "^seed: $seed\$" "$dir/$algo"/*/config.yml | head -1)")
  [ -f "$run/final_evaluation.json" ] ||
    OMP_NUM_THREADS=1 nice -n 10 $SB3MQF evaluate "$run" -n "$final" >> "$log" 2>&1
  [ -f "$run/returns.json" ] || OMP_NUM_THREADS=1 nice -n 10 "$PY" experiments/qmix_diagnosis.py measure "$run" >> "$log" 2>&1
  [ -f "$run/returns.json" ] && rm -rf "$run"/*.zip "$run"/replay_buffer.pkl "$run"/checkpoint*
}
export -f one

if [ $# -eq 0 ]; then
  set -- 2a2l:vdn:0 2a2l:qmix:0 2a2l:vdn:1 2a2l:qmix:1 2a2l:vdn:2 2a2l:qmix:2 \
    2a2l:pymarl:0 2a2l:qmix_scale01:0 2a1w:vdn:0 2a1w:qmix:0 \
    2a2l:pymarl:1 2a2l:pymarl:2 2a2l:qmix_scale01:1 2a2l:qmix_scale01:2 2a2l:qmix_raw:0
fi
printf '%s\n' "$@" | xargs -P "$JOBS" -I{} bash -c 'one {}'
"$PY" experiments/qmix_diagnosis.py table "$OUT"
