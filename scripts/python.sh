#!/usr/bin/env bash
# The Python package crisp_workbench (crates/crisp_py):
#   bash scripts/python.sh            builds the release wheel with maturin into dist/python/
#   bash scripts/python.sh --test [P] packs the extension the workspace build made (profile
#                                     directory P, default debug) into a wheel, installs it in a
#                                     fresh venv with its test extras, and runs pytest on it
# Then `pip install dist/python/crisp_workbench-*.whl` into any Python >= 3.10 venv. Only PyPI
# is reached (maturin, gymnasium, numpy, minari, h5py, pillow, pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
pip_flags=(--quiet --disable-pip-version-check)

if [ "${1:-}" = "--test" ]; then
  profile="${2:-debug}"
  so="$target/$profile/libcrisp_py.so"
  [ -f "$so" ] || { echo "python.sh: no $so; build the workspace first (scripts/test.sh does)" >&2; exit 1; }
  wheel=$(python3 scripts/py_wheel.py "$so" "$target/wheels")
  venv="$target/py-test-venv"
  python3 -m venv --clear "$venv"
  "$venv/bin/python" -m pip install "${pip_flags[@]}" "$wheel[test]"
  # From the crate folder, so that the tests import the installed package, not the sources.
  cd crates/crisp_py
  exec "$venv/bin/python" -m pytest -q -p no:cacheprovider pytests
fi

tools="$target/maturin-venv"
if [ ! -x "$tools/bin/maturin" ]; then
  python3 -m venv "$tools"
  "$tools/bin/python" -m pip install "${pip_flags[@]}" "maturin>=1.9,<2"
fi
mkdir -p dist/python
"$tools/bin/maturin" build --release -m crates/crisp_py/Cargo.toml --out dist/python
ls -1 dist/python/*.whl
