#!/usr/bin/env bash
# SAC update throughput, ours (burn) against PyTorch on the CPU, same shapes, one run.
# Installs torch from PyPI into a venv (CRISP_BENCH_VENV, default /var/cache/crisp-bench/venv),
# builds `crisp` in release, times both, and writes docs/results/sac_vs_pytorch.{json,md}.
#   bash scripts/bench_sac_vs_pytorch.sh [UPDATES]
# CRISP_BIN=path/to/crisp uses a release binary built already instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
updates="${1:-50}"
venv="${CRISP_BENCH_VENV:-/var/cache/crisp-bench/venv}"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import torch" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q torch
fi
bin="${CRISP_BIN:-${CARGO_TARGET_DIR:-target}/release/crisp}"
[ -n "${CRISP_BIN:-}" ] || cargo build --release -p crisp_cli
out=docs/results
mkdir -p "$out"
tmp="$(mktemp -d)"
"$bin" bench --updates "$updates" --out "$tmp/ours.json" > "$tmp/ours.txt"
# PyTorch on one thread, and on both cores (the same budget our two learners get).
"$venv/bin/python" scripts/sac_torch.py --threads 1 --updates "$updates" > "$tmp/torch.jsonl"
"$venv/bin/python" scripts/sac_torch.py --threads 2 --updates "$updates" >> "$tmp/torch.jsonl"
"$venv/bin/python" - "$tmp/ours.json" "$tmp/torch.jsonl" "$out" "$updates" <<'PY'
import json, sys, platform, os
ours = json.load(open(sys.argv[1]))
torch_rows = [json.loads(l) for l in open(sys.argv[2]) if l.strip()]
out, updates = sys.argv[3], sys.argv[4]
def shape(r): return (r["hidden"][0], len(r["hidden"]), r["activation"], r["batch"])
rows = []
for o in ours:
    k = shape(o)
    # As many PyTorch threads as ours, up to the machine's cores (two learners with two threads
    # each share two cores).
    threads = min(o["learners"] * o["threads_per_learner"], os.cpu_count())
    t = next(t for t in torch_rows if shape(t) == k and t["threads"] == threads)
    rows.append({"shape": f"{k[1]}x{k[0]} {k[2]} batch {k[3]}", "ours_learners": o["learners"], "ours_threads_per_learner": o["threads_per_learner"],
                 "ours_updates_per_s": o["updates_per_s"], "pytorch_threads": threads, "pytorch_updates_per_s": t["updates_per_s"],
                 "ratio_vs_pytorch_same_cores": o["updates_per_s"] / t["updates_per_s"],
                 "gflop_per_update": o["flops_per_update"] / 1e9, "ours_gemm_gflops": o["gemm_gflops"], "ours_roofline_fraction": o["roofline_fraction"],
                 "pytorch_gemm_gflops": t["gemm_gflops"],
                 "pytorch_gflop_per_update": o["tracked_critic_flops_per_update"] / 1e9,
                 "pytorch_roofline_fraction": t["updates_per_s"] * o["tracked_critic_flops_per_update"] / 1e9 / t["gemm_gflops"]})
json.dump({"updates_timed": int(updates), "torch": torch_rows[0]["torch"], "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "rows": rows}, open(f"{out}/sac_vs_pytorch.json", "w"), indent=2)
with open(f"{out}/sac_vs_pytorch.md", "w") as f:
    f.write("# SAC update throughput: burn (ours) against PyTorch, CPU\n\n")
    f.write(f"Written by `bash scripts/bench_sac_vs_pytorch.sh {updates}` ({updates} timed updates per cell; torch {torch_rows[0]['torch']} from PyPI; {os.cpu_count()} CPUs).\n")
    f.write("One update = critic step, actor step, soft target update, on the maze low level's shapes (127 inputs, 4 actions).\n")
    f.write("Each of our learners runs inside its own rayon pool, so the threads are what the row says: one learner on one core or on both, or two learners (what the trainer runs: the two levels at once) on a core each or in pools of two threads each (four threads on the two cores), counted together. Each row is compared with PyTorch on as many threads (`torch.set_num_threads`), one update at a time.\n\n")
    f.write("Roofline: each update's matrix-multiply FLOPs at the measured rate (ours `crisp_learn::bench::sac_update_flops`, 4 actor and 12 critic forward passes' worth: the actor step leaves the critics' weights out of its graph; PyTorch's `tracked_critic_sac_update_flops`, 4 and 14, as its script computes the critics' weight gradients there too), as a share of the sustained f32 GEMM rate at the update's main shape, `[batch, hidden] x [hidden, hidden]`, on the same threads: ours through burn-flex (the `gemm` crate), PyTorch's through its own BLAS.\n\n")
    f.write("| shape | our learners x threads each | ours (updates/s) | PyTorch threads | PyTorch (updates/s) | ours / PyTorch | GFLOP per update (ours / PyTorch's) | ours: % of our GEMM (GFLOP/s) | PyTorch: % of its GEMM (GFLOP/s) |\n|---|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        f.write(f"| {r['shape']} | {r['ours_learners']} x {r['ours_threads_per_learner']} | {r['ours_updates_per_s']:.1f} | {r['pytorch_threads']} | {r['pytorch_updates_per_s']:.1f} | {r['ratio_vs_pytorch_same_cores']:.2f}x | {r['gflop_per_update']:.2f} / {r['pytorch_gflop_per_update']:.2f} | {100 * r['ours_roofline_fraction']:.0f} % ({r['ours_gemm_gflops']:.0f}) | {100 * r['pytorch_roofline_fraction']:.0f} % ({r['pytorch_gemm_gflops']:.0f}) |\n")
print(open(f"{out}/sac_vs_pytorch.md").read())
PY
rm -rf "$tmp"
