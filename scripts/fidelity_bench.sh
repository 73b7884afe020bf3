#!/usr/bin/env bash
# The fidelity benchmark (docs/results/fidelity.md, "The benchmark"): one faithful task at a
# third of the paper's epochs (maze 700 of 2100, pick 700 of 2100, bin 800 of 2400, hollow 1167
# of 3500, kitchen 634 of 1900, rope 200 of 600), crisp-irl next to the flat methods (on the
# kitchen and the rope also crisp-bc, rpl and hier), 3 seeds, under our preset and the authors':
#   bash scripts/fidelity_bench.sh maze|pick|bin|hollow|kitchen|rope [JOBS]
# Each final checkpoint is scored on the training instances (the authors' protocol) and the
# test instances under both rules; folders land in docs/results/fidelity/bench/<task>-<preset>/
# (scripts/bench_protocol.sh does the runs and resumes where it stopped). METHODS, SEEDS and
# PRESETS override the lists; CRISP_BIN uses an already built `crisp` binary.
set -euo pipefail
cd "$(dirname "$0")/.."
task="${1:?usage: fidelity_bench.sh maze|pick|bin|hollow|kitchen|rope [JOBS]}"
methods="crisp-irl bc flat"
case "$task" in
  maze) epochs=700 ;;
  pick) epochs=700 ;;
  bin) epochs=800 ;;
  hollow) epochs=1167 ;;
  kitchen) epochs=634 methods="crisp-irl crisp-bc rpl hier flat bc" ;;
  rope) epochs=200 methods="crisp-irl crisp-bc rpl hier flat bc" ;;
  *) echo "unknown task $task (maze, pick, bin, hollow, kitchen, rope)" >&2; exit 2 ;;
esac
export TASKS="$task:$epochs" METHODS="${METHODS:-$methods}" SEEDS="${SEEDS:-0 1 2}" PRESETS="${PRESETS:-cpu authors}"
ROOT=docs/results/fidelity/bench REPORT="" bash scripts/bench_protocol.sh "${2:-1}"
