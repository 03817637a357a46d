#!/usr/bin/env bash
# Runs every test of the project: formatting, lints, Rust unit and integration tests, and the
# fmpy-driven Python tests against the packaged FMUs.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy"
cargo clippy --workspace --all-targets -- -D warnings
echo "== teleop-core as no_std"
cargo build -p teleop-core --no-default-features
# The FMUs first: Rust import tests and pytest load them from dist/ (and target/test-fmus/).
echo "== cargo xtask dist --examples (every FMU into dist/, the layer's example FMU)"
cargo xtask dist --examples
echo "== cargo test"
cargo test --workspace --release
if [ -d tests/python ] && ls tests/python/test_*.py >/dev/null 2>&1; then
  echo "== pytest"
  .venv/bin/python -m pytest -q tests/python
fi
