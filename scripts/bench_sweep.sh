#!/usr/bin/env bash
# A committed benchmark from its sweep file, on this machine:
#   bash scripts/bench_sweep.sh NAME [JOBS]
# plans sweeps/NAME.sweep.toml into target/sweeps/NAME, adopts the runs already committed where
# the file publishes (same config, every evaluation there), runs the rest JOBS at a time
# (default 2; `crisp sweep local`), collects, publishes every finished run into docs/results/,
# and writes that benchmark's report. Run again, it goes on where it stopped (a run stopped by a
# signal resumes from its checkpoint). CRISP_BIN uses an already built `crisp` binary. To run
# the same sweep on a cluster: `crisp sweep slurm target/sweeps/NAME --partition P --time T
# --submit`, then this script again to collect and report.
set -euo pipefail
cd "$(dirname "$0")/.."
name="${1:?usage: bench_sweep.sh NAME [JOBS] (NAME: $(cd sweeps && ls *.sweep.toml | sed 's/\.sweep\.toml$//' | tr '\n' ' '))}"
jobs="${2:-2}"
file="sweeps/$name.sweep.toml"
[ -f "$file" ] || { echo "bench_sweep: no $file" >&2; exit 2; }
if [ -z "${CRISP_BIN:-}" ]; then
  cargo build --release -p crisp_cli
  CRISP_BIN="${CARGO_TARGET_DIR:-target}/release/crisp"
fi
dir="target/sweeps/$name"
"$CRISP_BIN" sweep plan "$file" --out "$dir"
"$CRISP_BIN" sweep adopt "$dir"
status=0
"$CRISP_BIN" sweep local "$dir" -j "$jobs" || status=$?
"$CRISP_BIN" sweep collect "$dir" --publish
export CRISP_SWEEP="$name"
plot() {
  local venv="${CRISP_PLOT_VENV:-/var/cache/crisp-bench/plot-venv}"
  if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import matplotlib" 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q matplotlib numpy
  fi
  "$venv/bin/python" scripts/task_report.py "$@"
}
case "$name" in
  protocol) python3 scripts/protocol_report.py docs/results/protocol "$jobs" ;;
  fidelity) python3 scripts/fidelity_report.py ;;
  maze) plot docs/results/maze 300 "$jobs" maze ;;
  maze-baselines) plot docs/results/maze-baselines 300 "$jobs" maze maze-baselines ;;
  maze-hindredraw) plot docs/results/maze-hindredraw 300 "$jobs" maze maze-hindredraw ;;
  pick-baselines) plot docs/results/pick-baselines 500 "$jobs" pick pick-baselines ;;
  kitchen-rope-easy) plot docs/results/kitchen 500 "$jobs" kitchen && plot docs/results/rope 600 "$jobs" rope ;;
  *) echo "bench_sweep: no report for $name; the runs are in docs/results/ and $dir/summary.csv" ;;
esac
exit "$status"
