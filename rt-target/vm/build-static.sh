#!/usr/bin/env bash
# Builds a binary static for the VM (its initramfs has no libc and no loader): crt-static with
# an explicit --target, so the flag reaches neither build scripts nor proc macros; the caller's
# encoded rustflags are left out so that nothing but crt-static changes the build. Refuses a
# result that still names a program interpreter. Prints the binary's path.
#
# Usage: build-static.sh DIR TARGET_DIR NAME [cargo build options...]
set -euo pipefail

dir=$1 target_dir=$2 name=$3
shift 3
(
  cd "$dir"
  unset CARGO_ENCODED_RUSTFLAGS
  CARGO_TARGET_DIR="$target_dir" RUSTFLAGS="-C target-feature=+crt-static" \
    cargo build --quiet --release --target x86_64-unknown-linux-gnu "$@"
)
bin="$target_dir/x86_64-unknown-linux-gnu/release/$name"
if grep -q 'program interpreter' <<<"$(readelf -l "$bin")"; then
  echo "build-static: $bin is not static" >&2
  exit 1
fi
echo "$bin"
