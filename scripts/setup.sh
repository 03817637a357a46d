#!/usr/bin/env bash
# Installs everything the project needs on a fresh Debian machine with the Rust toolchain:
# system packages (apt), the Python venv with pinned requirements, cargo components.
# Idempotent: a second run checks and returns quickly.
set -euo pipefail
cd "$(dirname "$0")/.."

# fonts-dejavu-core: the font the plot tests lay the plots' texts out with (cosim/tests/plots.rs).
# chromium, chromium-driver: the headless browser of the dashboard's test (tests/python/test_rt_dashboard.py).
# gcc-mingw-w64-x86-64: links the FMUs' win64 DLLs; wine64: runs the Windows closed loop in the
# tests (tests/win64/).
apt_packages=(libclang-dev clang pkg-config fonts-dejavu-core chromium chromium-driver gcc-mingw-w64-x86-64 wine64)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
  else
    echo "setup: missing Debian packages: ${missing[*]} (run as root, or install them)" >&2
    exit 1
  fi
fi

rustup component list --installed 2>/dev/null | grep -q '^clippy' || rustup component add clippy rustfmt
# The FMUs' win64 binaries are cross-built (`cargo xtask dist`).
rustup target list --installed 2>/dev/null | grep -q '^x86_64-pc-windows-gnu$' || rustup target add x86_64-pc-windows-gnu

if [ -f tests/requirements.txt ]; then
  if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
  fi
  stamp=.venv/.requirements.sha
  want=$(sha256sum tests/requirements.txt | cut -d' ' -f1)
  if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    .venv/bin/pip install -q --disable-pip-version-check -r tests/requirements.txt
    echo "$want" >"$stamp"
  fi
fi

# The linux64 FMU binaries are linked against glibc 2.17, so that they load on CentOS/RHEL 7
# and every distribution since (`cargo xtask dist`): cargo-zigbuild, and zig from the ziglang
# wheel in a tool folder (pip --target, outside the venv), both pinned; zig goes on the PATH
# beside cargo.
zig_version=0.14.1
zigbuild_version=0.25.0
tools="${TELEOP_TOOLS:-$HOME/.cache/teleop-tools}"
zig_dir="$tools/ziglang-$zig_version"
cargo_bin="${CARGO_HOME:-$HOME/.cargo}/bin"
if [ "$("$zig_dir/ziglang/zig" version 2>/dev/null)" != "$zig_version" ]; then
  .venv/bin/pip install -q --disable-pip-version-check --target "$zig_dir" "ziglang==$zig_version"
fi
mkdir -p "$cargo_bin"
ln -sfn "$zig_dir/ziglang/zig" "$cargo_bin/zig"
if [ "$(cargo-zigbuild --version 2>/dev/null)" != "cargo-zigbuild $zigbuild_version" ]; then
  cargo install -q --locked cargo-zigbuild --version "$zigbuild_version"
fi
