#!/usr/bin/env bash
# The workbench in a browser: builds the web module (the crisp_workbench library for
# wasm32-unknown-unknown, cargo profile `web`) and runs wasm-bindgen over it, writing a
# self-contained static site to dist/web/ (index.html, worker.js, crisp_workbench.js,
# crisp_workbench_bg.wasm) that any static file server can serve.
#
#   bash scripts/web.sh                  # build dist/web/
#   bash scripts/web.sh --serve          # build, then serve it on http://127.0.0.1:8765/
#   bash scripts/web.sh --serve --port N
#   bash scripts/web.sh --no-build --serve
#
# The page takes the desktop's flags as its URL query: /?task=pick&tab=pip&pip_steps=3.
# Needs the wasm32 target (added here if missing) and the wasm-bindgen CLI at exactly the
# version in Cargo.lock, installed here with `cargo install` into $CRISP_TOOLS (default
# /var/cache/crisp-workbench/tools; the first time only, a few minutes; from crates.io, nothing
# else is downloaded). Not `--locked`: one of its locked dependencies is missing from the
# registry here. The module builds in its own target directory ($CRISP_WEB_TARGET_DIR, default
# $CARGO_TARGET_DIR-web), so that it can build while the native tests hold theirs
# (scripts/test.sh does so).
set -euo pipefail
cd "$(dirname "$0")/.."

CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/cache/crisp-workbench/target}"
export CARGO_TARGET_DIR="${CRISP_WEB_TARGET_DIR:-${CARGO_TARGET_DIR%/}-web}"
# CI lints the native build through clippy-driver (.ci/run); the web module is built as is.
unset RUSTC_WORKSPACE_WRAPPER CLIPPY_ARGS
TOOLS="${CRISP_TOOLS:-/var/cache/crisp-workbench/tools}"
PROFILE="${WEB_PROFILE:-web}"
OUT=dist/web
serve=0
build=1
port=8765
while [ $# -gt 0 ]; do
  case "$1" in
    --serve) serve=1 ;;
    --no-build) build=0 ;;
    --port) port="${2:?--port needs a number}"; shift ;;
    --port=*) port="${1#--port=}" ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "web.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
case "$port" in ''|*[!0-9]*) echo "web.sh: --port: expected a number, got '$port'" >&2; exit 2 ;; esac

if [ "$build" = 1 ]; then
  rustup target list --installed | grep -qx wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
  version=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)
  [ -n "$version" ] || { echo "web.sh: no wasm-bindgen in Cargo.lock" >&2; exit 1; }
  bindgen="$TOOLS/bin/wasm-bindgen"
  if ! "$bindgen" --version 2>/dev/null | grep -q " $version\$"; then
    echo "web.sh: installing wasm-bindgen-cli $version into $TOOLS"
    # No default features: they only add TLS (rustls and ring) for the test runner's downloads.
    # Unoptimized (`--debug`): a cold install costs 191 CPU seconds here against 395 for an
    # optimized one, and binding the 32 MB module 16 s against 3 s, with the same output
    # (docs/results/workbench.md, the web module's build cost).
    cargo install wasm-bindgen-cli --version "$version" --no-default-features --debug --root "$TOOLS" --target-dir "$TOOLS/target"
  fi
  t0=$(date +%s)
  cargo rustc --locked -p crisp_workbench --lib --profile "$PROFILE" --target wasm32-unknown-unknown --crate-type cdylib
  wasm="$CARGO_TARGET_DIR/wasm32-unknown-unknown/$PROFILE/crisp_workbench.wasm"
  tmp="$OUT.tmp"
  rm -rf "$tmp"
  mkdir -p "$tmp"
  "$bindgen" --target web --no-typescript --out-dir "$tmp" --out-name crisp_workbench "$wasm"
  cp web/index.html web/worker.js "$tmp/"
  # The finished site replaces the old one only once it is complete.
  rm -rf "$OUT"
  mv "$tmp" "$OUT"
  echo "web.sh: built $OUT in $(( $(date +%s) - t0 )) s ($(du -sh "$OUT" | cut -f1))"
fi

if [ "$serve" = 1 ]; then
  [ -f "$OUT/index.html" ] || { echo "web.sh: no site in $OUT (build it first)" >&2; exit 1; }
  echo "web.sh: serving $OUT on http://127.0.0.1:$port/ (Ctrl-C stops)"
  exec python3 -m http.server --bind 127.0.0.1 --directory "$OUT" "$port"
fi
