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
echo "== cargo xtask docs --check (docs/interface.md is what the FMUs' tables give, docs/urdf/ what the arms' data give)"
cargo xtask docs --check
echo "== cargo test"
rm -f target/fuzz-report.txt
cargo test --workspace --release
echo "== fuzzing: cases run (tests/fuzz, seed ${FUZZ_SEED:-0})"
cat target/fuzz-report.txt
# The FMUs' win64 binaries are loaded and stepped under Wine by the runner built for Windows
# (tests/python/test_win64.py).
echo "== the Windows runner (cross-built for the Wine tests)"
cargo build --release --target x86_64-pc-windows-gnu -p cosim --bin teleop-cosim
if [ -d tests/python ] && ls tests/python/test_*.py >/dev/null 2>&1; then
  echo "== pytest"
  .venv/bin/python -m pytest -q tests/python
fi

# --- VM tests (rt-target/vm) ---
# Real SocketCAN (vcan) in a small qemu VM: the harness's self-test, then teleop-rt and its
# drive emulators (moving the plant models) as two processes on vcan: closed loop to enabled,
# a silenced node's safe stop within the bound, the bus-load refusal. The scripts install what
# they need (qemu-system-x86 from backports, busybox-static, cpio, binutils, libc6-dev, a Debian
# kernel package unpacked into target/vm-cache, the Rust target of the static builds).
echo "== VM tests (rt-target/vm)"
vm_start=$SECONDS
bash rt-target/vm/setup-vm.sh
bash rt-target/vm/selftest.sh
bash rt-target/vm/test-rt.sh
echo "== VM tests took $((SECONDS - vm_start)) s"
