#!/usr/bin/env bash
# Rung S4 of the fidelity ladder (docs/results/fidelity.md), oracles on the faithful tasks:
#   bash scripts/fidelity_s4.sh
# S4a: the bundled demos' PIP subgoals (parsed by the hand-made primitive) pursued by that
#      primitive (`crisp oracle`) -> docs/results/fidelity/s4a.txt;
# S4b: the same subgoals pursued by each trained crisp-irl run's learned primitive
#      (`crisp oracle --checkpoint`);
# S4c: each run's trained high level over the hand-made primitive (`crisp eval
#      --hand-made-low`, training and test instances, JSON) -> docs/results/fidelity/s4bc.txt.
# The runs are those of `scripts/fidelity_ladder.sh hrl` whose checkpoints are still in
# target/bench-fidelity/runs/<task>-cpu/crisp-irl-seed<k>. CRISP_BIN uses a built binary.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${CRISP_BIN:-}" ]; then
  cargo build --release -p crisp_cli
  CRISP_BIN="${CARGO_TARGET_DIR:-target}/release/crisp"
fi
out=docs/results/fidelity
"$CRISP_BIN" oracle > "$out/s4a.txt.tmp" && mv "$out/s4a.txt.tmp" "$out/s4a.txt"
{
  echo "# S4b and S4c (bash scripts/fidelity_s4.sh)"
  for run in target/bench-fidelity/runs/*-cpu/crisp-irl-seed*; do
    [ -d "$run/checkpoints" ] || continue
    echo "## $run"
    "$CRISP_BIN" oracle --checkpoint "$run"
    for split in train test; do
      "$CRISP_BIN" eval --checkpoint "$run" --instances "$split" --hand-made-low --json
    done
  done
} > "$out/s4bc.txt.tmp"
mv "$out/s4bc.txt.tmp" "$out/s4bc.txt"
