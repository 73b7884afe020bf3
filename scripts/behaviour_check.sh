#!/usr/bin/env bash
# Reruns the first EPOCHS epochs of committed benchmark runs with a `crisp` binary, to check
# that a change of code leaves behaviour unchanged:
#   bash scripts/behaviour_check.sh BIN OUT [EPOCHS]        # runs, into OUT/<run>/metrics.csv
#   bash scripts/behaviour_check.sh --compare OUT_A OUT_B   # the two must agree bit for bit
# Each run is compared with its committed metrics.csv as it goes: the success columns
# (train_success, subgoal_reach, and test_success where the committed run evaluated) must match
# exactly. --compare checks every column but the two timing ones (env_steps_per_s, updates_per_s).
# The runs: every method's branch of the trainer at least once.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="maze/crisp-irl-seed0 maze/crisp-bc-seed0 maze/rpl-seed0 maze/flat-seed0 maze/hier-seed0
maze-baselines/dac-seed0 maze-baselines/bc-seed0 maze-baselines/hac-seed0 maze-baselines/saga-seed0
maze-baselines/raps-seed0 maze-baselines/hier-neg-seed0 pick-baselines/crisp-irl-seed0"

strip() { cut -d, -f1-21 "$1"; }

if [ "${1:-}" = "--compare" ]; then
  a=$2 b=$3 bad=0
  for run in $RUNS; do
    if cmp -s <(strip "$a/$run/metrics.csv") <(strip "$b/$run/metrics.csv"); then echo "same       $run"; else echo "DIFFERENT  $run"; bad=1; fi
  done
  exit $bad
fi

bin=$1 out=$2 epochs=${3:-20}
mkdir -p "$out"
check() {
  local run=$1 dir="$out/$1" committed="docs/results/$1"
  rm -rf "$dir"  # a fresh run: `crisp train` refuses a folder that holds one
  # Task, method and seed come from the committed file (its version-1 task names are the
  # `-easy` variants now).
  "$bin" train --config "$committed/config.toml" --epochs "$epochs" \
    --checkpoint-every 0 --no-recording --out "$dir" >"$dir.log" 2>&1 || { echo "FAILED     $run (see $dir.log)"; return 1; }
  # The success columns of the first EPOCHS-1 epochs (the last one evaluates because the run ends there).
  if cmp -s <(cut -d, -f3-5 "$dir/metrics.csv" | head -n "$epochs") <(cut -d, -f3-5 "$committed/metrics.csv" | head -n "$epochs"); then
    echo "committed  $run: success columns match"
  else
    echo "COMMITTED  $run: success columns differ"; return 1
  fi
}
export -f check
export out epochs bin
printf '%s\n' $RUNS | xargs -P 2 -I{} bash -c 'mkdir -p "$out/$(dirname {})"; check {}'
