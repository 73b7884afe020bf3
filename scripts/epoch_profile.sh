#!/usr/bin/env bash
# Where an epoch's time goes, per task: crisp-irl for one PIP period (the task's `p`: 50, rope
# and kitchen 100) at the task's defaults with `crisp train --profile`, one run at a time so
# the two levels' update threads have both cores, then docs/results/epoch_profile.md:
#   bash scripts/epoch_profile.sh [TASK...]        (default: every task)
# Each run's profile.csv and config.toml land in docs/results/epoch_profile/<task>/, with
# pip_hand_made.json: the seconds of one PIP rebuild by the task's hand-made primitive
# (`crisp parse --hand-made` over the same bundled demos), a primitive that reaches its
# subgoals, as a trained one does later in training. CRISP_BIN
# uses an already built `crisp` binary; EPOCHS overrides the period (the table then says so).
# Run it on an otherwise idle machine: the seconds are wall time.
set -euo pipefail
cd "$(dirname "$0")/.."
tasks=("$@")
[ ${#tasks[@]} -eq 0 ] && tasks=(maze pick bin hollow rope kitchen maze-easy pick-easy)
if [ -z "${CRISP_BIN:-}" ]; then
  cargo build --release -p crisp_cli
  CRISP_BIN="${CARGO_TARGET_DIR:-target}/release/crisp"
fi
for task in "${tasks[@]}"; do
  case "$task" in rope|kitchen) period=100 ;; *) period=50 ;; esac
  epochs="${EPOCHS:-$period}"
  dir="target/epoch-profile/$task" results="docs/results/epoch_profile/$task"
  rm -rf "$dir"
  mkdir -p "$results" "$(dirname "$dir")"
  "$CRISP_BIN" train --task "$task" --method crisp-irl --seed 0 --epochs "$epochs" --checkpoint-every 0 --no-recording --profile --out "$dir" > "$dir.log" 2>&1
  cp "$dir/profile.csv" "$dir/config.toml" "$results/"
  echo "$task: $(tail -1 "$dir.log")"
  # One rebuild with a primitive that reaches its subgoals: the task's hand-made one (its
  # scripted expert pursuing the subgoal) over the same bundled demos, with the same PIP
  # settings; the rope has none.
  rm -f "$results/pip_hand_made.json"
  t0=$(date +%s.%N)
  if "$CRISP_BIN" parse --hand-made --demos "assets/demos/$task.npz" > "$dir.parse.log" 2>&1; then
    t1=$(date +%s.%N)
    secs=$(python3 -c "import sys; print(float(sys.argv[2]) - float(sys.argv[1]))" "$t0" "$t1")
    echo "{\"seconds\": $secs}" > "$results/pip_hand_made.json"
    echo "$task: a rebuild with the hand-made primitive took $secs s"
  else
    echo "$task: no hand-made primitive ($(tail -1 "$dir.parse.log"))"
  fi
done
# A few epochs at the paper's network and batch (`--paper`), for PIP's share at those shapes:
# PAPER_TASKS (default bin; empty for none) into docs/results/epoch_profile/paper/<task>/.
for task in ${PAPER_TASKS-bin}; do
  dir="target/epoch-profile/paper-$task" results="docs/results/epoch_profile/paper/$task"
  rm -rf "$dir"
  mkdir -p "$results"
  "$CRISP_BIN" train --task "$task" --method crisp-irl --seed 0 --paper --epochs 5 --checkpoint-every 0 --no-recording --profile --out "$dir" > "$dir.log" 2>&1
  cp "$dir/profile.csv" "$dir/config.toml" "$results/"
  echo "$task, paper shapes: $(tail -1 "$dir.log")"
done
python3 scripts/epoch_profile_report.py
