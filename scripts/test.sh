#!/usr/bin/env bash
# The test command of README.md: installs what the tests need (.ci/setup: Xvfb and lavapipe,
# the wasm32 target, a Python venv with numpy and rerun-sdk under the target directory,
# Chromium, playwright-core, slurm-wlm and munge), runs every test of the workspace while the
# web site builds beside it (scripts/web.sh), runs a sweep on a one-node Slurm cluster
# (scripts/slurm_test.sh), the Python package's pytest suite on a wheel of the extension the
# workspace build made (scripts/python.sh --test), then the browser test (web/test/browser.mjs)
# in Debian's Chromium.
# Beside them it type-checks the GPU backend (crisp_learn's `wgpu` feature).
# Arguments go to `cargo test` (e.g. `-p crisp`); with a package or test filter among them the
# web, GPU, Slurm and Python checks are left out; CRISP_SKIP_WEB=1, CRISP_SKIP_GPU=1,
# CRISP_SKIP_SLURM=1 and CRISP_SKIP_PYTHON=1 leave out each.
# Idempotent: with everything installed, setup takes a few seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/setup
web=1
for a in "$@"; do
  case "$a" in --locked|--release|--no-fail-fast) ;; *) web=0 ;; esac
done
# The web module builds (scripts/web.sh, its own target directory) while the native tests
# build and run: both are CPU-bound, but each leaves the other's idle moments to it (links,
# single-threaded tests, the Slurm test's two-minute requeue wait).
web_pid=""
web_log="${CARGO_TARGET_DIR:-target}-web.log"
if [ "$web" = 1 ] && [ "${CRISP_SKIP_WEB:-0}" != 1 ]; then
  mkdir -p "$(dirname "$web_log")"
  bash scripts/web.sh > "$web_log" 2>&1 &
  web_pid=$!
  trap 'kill "$web_pid" 2>/dev/null || true' EXIT
  t_web=$(date +%s)
fi
# The GPU backend (crisp_learn's `wgpu` feature: burn's wgpu backend, cubecl and its kernels)
# is type-checked in a target directory of its own, niced, so that it takes the cores only when
# the builds and tests beside it leave them idle (links, single-threaded tests, the Slurm test's
# requeue wait). A cold check costs about 10 CPU minutes here. `CRISP_DEVICE=wgpu cargo test -p
# crisp_learn --features wgpu` runs the SAC tests on a GPU (README.md, "On a GPU").
gpu_pid=""
gpu_log="${CARGO_TARGET_DIR:-target}-gpu.log"
if [ "$web" = 1 ] && [ "${CRISP_SKIP_GPU:-0}" != 1 ]; then
  mkdir -p "$(dirname "$gpu_log")"
  locked=()
  for a in "$@"; do [ "$a" = --locked ] && locked+=(--locked); done
  # CI's clippy wrapper (.ci/run), where set, lints the feature's code too.
  CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}-gpu" nice -n 19 \
    cargo check -p crisp_learn --features wgpu --lib --tests "${locked[@]}" > "$gpu_log" 2>&1 &
  gpu_pid=$!
  trap 'kill "$web_pid" "$gpu_pid" 2>/dev/null || true' EXIT
  t_gpu=$(date +%s)
fi
# crisp_py is an extension module: built with the workspace (the same features, so nothing is
# rebuilt for it) but with pyo3 told not to link libpython, as maturin would build it.
export PYO3_BUILD_EXTENSION_MODULE=1
if [ "$web" = 1 ]; then
  # The targets `cargo test` builds, so the features are the same, plus crisp_py's cdylib,
  # which has no test target of its own.
  build=()
  for a in "$@"; do case "$a" in --locked|--release) build+=("$a") ;; esac; done
  cargo build --workspace --lib --bins --tests --examples "${build[@]}"
fi
cargo test --workspace "$@"
if [ "$web" = 0 ]; then
  echo "test.sh: the Slurm test, the Python tests, the web build and the browser test left out"
  exit 0
fi
if [ "${CRISP_SKIP_PYTHON:-0}" = 1 ]; then
  echo "test.sh: the Python tests left out"
else
  t0=$(date +%s)
  profile=debug
  for a in "$@"; do [ "$a" = --release ] && profile=release; done
  bash scripts/python.sh --test "$profile"
  echo "test.sh: the Python tests took $(( $(date +%s) - t0 )) s"
fi
if [ "${CRISP_SKIP_SLURM:-0}" = 1 ]; then
  echo "test.sh: the Slurm test left out"
else
  t0=$(date +%s)
  bash scripts/slurm_test.sh
  echo "test.sh: the Slurm test took $(( $(date +%s) - t0 )) s"
fi
if [ -n "$gpu_pid" ]; then
  if ! wait "$gpu_pid"; then
    cat "$gpu_log" >&2
    echo "test.sh: the wgpu feature's check failed (log: $gpu_log)" >&2
    exit 1
  fi
  echo "test.sh: the wgpu feature's check ended $(( $(date +%s) - t_gpu )) s after it started"
fi
if [ -z "$web_pid" ]; then
  echo "test.sh: the web build and browser test left out"
  exit 0
fi
if ! wait "$web_pid"; then
  cat "$web_log" >&2
  echo "test.sh: the web build failed (log: $web_log)" >&2
  exit 1
fi
tail -2 "$web_log"
echo "test.sh: the web build ended $(( $(date +%s) - t_web )) s after it started"
t0=$(date +%s)
node web/test/browser.mjs
echo "test.sh: the browser test took $(( $(date +%s) - t0 )) s"
