#!/usr/bin/env bash
# The learning rungs of the fidelity ladder (docs/results/fidelity.md) on the faithful tasks:
#   bash scripts/fidelity_ladder.sh RUNG [JOBS]
# RUNG s2: pure bc; s3: flat and dac; hrl: crisp-irl, crisp-bc, rpl and hier. Each run trains
# under our preset (`--preset cpu`) for the epochs below and is scored by `crisp eval --json` on
# the training instances 0..100 (the authors' protocol) and the test instances 100..200 under
# both success rules; folders land in docs/results/fidelity/runs/<task>-cpu/<method>-seed<k>/
# (scripts/bench_protocol.sh does the runs; it resumes where it stopped). TASKS and SEEDS
# override the lists; CRISP_BIN uses an already built `crisp` binary.
set -euo pipefail
cd "$(dirname "$0")/.."
rung="${1:?usage: fidelity_ladder.sh s2|s3|hrl [JOBS]}"
case "$rung" in
  s2) methods="bc" ;;
  s3) methods="flat dac" ;;
  hrl) methods="crisp-irl crisp-bc rpl hier" ;;
  *) echo "unknown rung $rung (s2, s3, hrl)" >&2; exit 2 ;;
esac
export TASKS="${TASKS:-maze:300 pick:500 bin:500 hollow:500}" PRESETS=cpu METHODS="$methods" SEEDS="${SEEDS:-0 1 2}"
ROOT=docs/results/fidelity/runs REPORT="" bash scripts/bench_protocol.sh "${2:-1}"
python3 scripts/fidelity_report.py
