#!/usr/bin/env bash
# Where an epoch's time goes, per task: crisp-irl for one PIP period (the task's `p`: 50, rope
# and kitchen 100) at the task's defaults with `crisp train --profile`, one run at a time so
# the two levels' update threads have both cores, then docs/results/epoch_profile.md:
#   bash scripts/epoch_profile.sh [TASK...]        (default: every task)
# Each run's profile.csv and config.toml land in docs/results/epoch_profile/<task>/. CRISP_BIN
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
done
python3 scripts/epoch_profile_report.py
