#!/usr/bin/env bash
# `crisp sweep slurm` against a real Slurm: a one-node cluster on 127.0.0.1 (Debian's slurm-wlm
# and munge: slurmctld and slurmd from a generated slurm.conf, in a temporary folder), then
#   1. a 2-task x 2-method x 2-seed sweep of small maze runs submitted with `crisp sweep slurm
#      --submit`, one array task stopped part-way with `scancel --batch --signal=TERM` (the run
#      writes a checkpoint and exits 143) and requeued with `scontrol requeue` (it resumes);
#   2. the same manifest run by `crisp sweep local` meanwhile;
#   3. both collected, and every run's metrics.csv (throughput columns aside) and evaluations
#      compared, metric for metric.
# The cluster is stopped at the end, whatever happens.
#   bash scripts/slurm_test.sh [CRISP_BIN]
# CRISP_BIN defaults to the debug binary the test suite builds. Needs root (or sudo) for the
# daemons; run by scripts/test.sh after the Rust tests (CRISP_SKIP_SLURM=1 skips it).
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
crisp="$(realpath "${1:-$target/debug/crisp}")"
[ -x "$crisp" ] || { echo "slurm_test: no crisp binary at $crisp (build it: cargo build -p crisp_cli)" >&2; exit 1; }
for tool in slurmctld slurmd sbatch squeue scancel scontrol munged; do
  command -v "$tool" >/dev/null || [ -x "/usr/sbin/$tool" ] || { echo "slurm_test: $tool is missing (apt-get install slurm-wlm munge; .ci/setup does)" >&2; exit 1; }
done
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "slurm_test: slurmd must run as root here (it starts jobs as their user), and there is no sudo" >&2; exit 1; }
  SUDO=sudo
fi
PATH="$PATH:/usr/sbin"

work="$(mktemp -d /tmp/crisp-slurm.XXXXXX)"
chmod 755 "$work"
node="$(hostname -s)"
# Ports off Slurm's defaults (6817/6818), so that a real cluster on this host is not met.
ctld_port=$((20000 + RANDOM % 20000)); slurmd_port=$((ctld_port + 1))
mkdir -p "$work/state" "$work/spool"
cat > "$work/slurm.conf" <<EOF
ClusterName=crisptest
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
# A requeued task is eligible two minutes after its requeue; look for it every few seconds.
SchedulerParameters=bf_interval=5
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobRequeue=1
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm.conf"

started_munge=""
job=""
stop_cluster() {
  set +e
  # Jobs outlive slurmd (their slurmstepd goes on): cancel them first.
  if [ -n "$job" ]; then
    scancel "$job" 2>/dev/null
    for _ in $(seq 50); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.2; done
  fi
  for d in slurmd slurmctld; do
    [ -f "$work/$d.pid" ] && $SUDO kill "$(cat "$work/$d.pid")" 2>/dev/null
  done
  [ -n "$started_munge" ] && $SUDO kill "$started_munge" 2>/dev/null
  sleep 1
  if [ "${KEEP:-0}" != 1 ]; then $SUDO rm -rf "$work"; else echo "slurm_test: kept $work"; fi
}
trap stop_cluster EXIT

if ! munge -n >/dev/null 2>&1; then
  $SUDO mkdir -p /run/munge && $SUDO chown munge:munge /run/munge
  $SUDO runuser -u munge -- munged
  started_munge="$(cat /run/munge/munged.pid 2>/dev/null || pgrep -n munged)"
  munge -n >/dev/null || { echo "slurm_test: munged does not answer" >&2; exit 1; }
fi
$SUDO slurmctld -f "$SLURM_CONF"
$SUDO slurmd -f "$SLURM_CONF" -N "$node"
for _ in $(seq 60); do
  sinfo -h -o %t 2>/dev/null | grep -q idle && break
  sleep 1
done
sinfo -h -o %t | grep -q idle || { echo "slurm_test: the node never came up:" >&2; tail -20 "$work/slurmctld.log" "$work/slurmd.log" >&2; exit 1; }
echo "slurm_test: cluster up ($node, ports $ctld_port/$slurmd_port, $work)"

cat > "$work/grid.sweep.toml" <<'EOF'
name = "slurm-test"
tasks = ["maze", "maze-easy"]
methods = ["crisp-irl", "bc"]
seeds = [0, 1]
epochs = 40
checkpoint_every = 10

[config]
task = { demo_count = 3 }
budget = { updates_per_epoch = 2, batch_size = 32, expert_batch = 16, expert_rl_rows = 8, eval_every = 4, eval_episodes = 2 }
high = { hidden = [16] }
low = { hidden = [16] }
regularizer = { discriminator = { hidden = [16] } }

[[eval]]
name = "train"
instances = "0..4"
EOF
"$crisp" sweep plan "$work/grid.sweep.toml" --out "$work/slurm"
"$crisp" sweep plan "$work/grid.sweep.toml" --out "$work/local"

submitted="$("$crisp" sweep slurm "$work/slurm" --partition debug --time 00:20:00 --cpus 1 --submit)"
echo "$submitted"
job="$(echo "$submitted" | awk '/Submitted batch job/ {print $4}')"
[ -n "$job" ] || { echo "slurm_test: no job id from sbatch" >&2; exit 1; }

# Stop array task 0 part-way: once its metrics.csv has 3 epochs, SIGTERM to its batch step.
victim="$work/slurm/runs/maze/default/crisp-irl-seed0"
rows=0
for _ in $(seq 1500); do
  [ -f "$victim/metrics.csv" ] && rows=$(( $(wc -l < "$victim/metrics.csv") - 1 ))
  [ "$rows" -ge 3 ] && break
  sleep 0.1
done
[ "$rows" -ge 3 ] || { echo "slurm_test: array task 0 never reached epoch 3" >&2; exit 1; }
# scancel may answer "try again later" while the task is still starting; it retries, and what
# counts is that the run stops (its RUNNING marker goes).
scancel --batch --signal=TERM "${job}_0" || echo "slurm_test: scancel exited $?"
for _ in $(seq 300); do
  [ -f "$victim/RUNNING" ] || break
  sleep 0.2
done
[ ! -f "$victim/RUNNING" ] || { echo "slurm_test: array task 0 still runs a minute after SIGTERM" >&2; exit 1; }
state="$(squeue -h -j "${job}_0" -o %T 2>/dev/null || true)"
echo "slurm_test: array task 0 after SIGTERM: ${state:-ended}; $("$crisp" sweep status "$work/slurm" | head -1)"
[ ! -f "$victim/DONE" ] || { echo "slurm_test: array task 0 finished before the signal; nothing was tested" >&2; exit 1; }
[ -e "$victim/checkpoints/latest" ] || { echo "slurm_test: no checkpoint after SIGTERM" >&2; exit 1; }
# The stop made the array task fail (exit 143); requeue it, and it resumes from its checkpoint.
for _ in $(seq 100); do
  scontrol requeue "${job}_0" 2>/dev/null && break
  sleep 0.3
done

# The same manifest on this machine, while Slurm runs the rest (a requeued task waits two
# minutes before it is eligible again).
"$crisp" sweep local "$work/local" -j 1
for _ in $(seq 1800); do
  [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break
  sleep 1
done
[ -z "$(squeue -h -j "$job")" ] || { echo "slurm_test: the array job is still queued after 30 minutes" >&2; exit 1; }
"$crisp" sweep status "$work/slurm"
grep -q "resuming from" "$work/slurm/logs/${job}_0.out" || { echo "slurm_test: the requeued array task 0 did not resume from its checkpoint:" >&2; cat "$work/slurm/logs/${job}_0.out" >&2; exit 1; }

"$crisp" sweep collect "$work/slurm"
"$crisp" sweep collect "$work/local"

python3 - "$work/slurm" "$work/local" <<'EOF'
import csv, json, os, sys
a, b = sys.argv[1], sys.argv[2]
def rows(path):
    with open(path) as f:
        r = list(csv.reader(f))
    keep = [i for i, h in enumerate(r[0]) if not h.endswith("_per_s")]
    return [[row[i] for i in keep] for row in r]
manifest = json.load(open(os.path.join(a, "manifest.json")))
for e in manifest["entries"]:
    ra, rb = os.path.join(a, e["folder"]), os.path.join(b, e["folder"])
    for run in (ra, rb):
        assert os.path.isfile(os.path.join(run, "DONE")), f"{run}: not done"
    ma, mb = rows(os.path.join(ra, "metrics.csv")), rows(os.path.join(rb, "metrics.csv"))
    assert len(ma) == e["epochs"] + 1, f"{e['id']}: {len(ma) - 1} epochs under Slurm"
    assert ma == mb, f"{e['id']}: metrics.csv differ between Slurm and local"
    ea, eb = (json.load(open(os.path.join(r, "result.json")))["evals"] for r in (ra, rb))
    strip = lambda evals: [{k: v for k, v in x.items() if k != "checkpoint"} for x in evals]
    assert strip(ea) == strip(eb), f"{e['id']}: evaluations differ"
sa = [r[:7] + r[9:] for r in csv.reader(open(os.path.join(a, "summary.csv")))]
sb = [r[:7] + r[9:] for r in csv.reader(open(os.path.join(b, "summary.csv")))]
assert sa == sb, "summary.csv differ (wall seconds aside)"
print(f"slurm_test: {len(manifest['entries'])} runs under Slurm (one stopped by SIGTERM, requeued, resumed) match crisp sweep local, metric for metric")
EOF
echo "slurm_test: passed"
