#!/usr/bin/env bash
# Prepares everything run-in-vm.sh needs to boot a small Linux VM with SocketCAN (vcan):
#   - Debian packages: qemu-system-x86 (from backports, so the installed qemu-utils stays),
#     busybox-static, cpio, xz-utils, zstd, binutils, libc6-dev;
#   - the Rust target x86_64-unknown-linux-gnu of the static test builds (rustup target add);
#   - a Debian kernel package, downloaded (not installed) and unpacked into the cache: the
#     kernel as an uncompressed PVH vmlinux (boots in about half the time of the bzImage under
#     TCG) and the CAN modules, decompressed, in load order.
# Idempotent: a second run checks its stamps and returns in well under a second.
#
# Environment:
#   VM_CACHE_DIR   where the kernel and modules go (default: <repo>/target/vm-cache, never committed)
#   VM_KERNEL_PKG  kernel package to use (default below); if the archive no longer has it, the
#                  newest linux-image-<version>-amd64 the archive offers is taken instead
#   VM_MODULES     modules to load in the guest, dependencies are added (default: can can-raw
#                  can-dev vcan)
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
cache=${VM_CACHE_DIR:-$repo/target/vm-cache}
want_pkg=${VM_KERNEL_PKG:-linux-image-6.1.0-58-amd64}
want_modules=${VM_MODULES:-can can-raw can-dev vcan}

say() { echo "setup-vm: $*"; }
die() { echo "setup-vm: error: $*" >&2; exit 1; }

mkdir -p "$cache"
# Parallel test runs may all call this script: one does the work, the others wait for it.
exec 9>"$cache/.setup.lock"
flock 9

apt_updated=0
apt_update_once() {
  if [ "$apt_updated" = 0 ]; then
    say "apt-get update"
    apt-get update -qq
    apt_updated=1
  fi
}

need_root() {
  [ "$(id -u)" = 0 ] || die "$1 (run as root, or install it by hand)"
}

# --- Debian packages -------------------------------------------------------------------------

# The bookworm qemu-system-x86 (7.2) conflicts with the qemu-utils from backports that this
# machine image carries, and installing it would remove qemu-utils. Backports has a matching
# qemu-system-x86, so use that suite; add it to apt's sources when it is missing (it has apt
# priority 100, so nothing else is pulled from it unless asked for by -t).
ensure_backports_suite() {
  # shellcheck source=/dev/null
  . /etc/os-release
  [ "${ID:-}" = debian ] && [ -n "${VERSION_CODENAME:-}" ] || return 0
  bpo="${VERSION_CODENAME}-backports"
  if ! grep -rqs -- "$bpo" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    need_root "apt suite $bpo is not configured"
    say "adding apt suite $bpo (/etc/apt/sources.list.d/$bpo.sources)"
    cat >"/etc/apt/sources.list.d/$bpo.sources" <<EOF
Types: deb
URIs: http://deb.debian.org/debian
Suites: $bpo
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
    apt_updated=0
  fi
}

install_qemu() {
  if command -v qemu-system-x86_64 >/dev/null; then
    say "qemu present: $(qemu-system-x86_64 --version | head -1)"
    return
  fi
  need_root "qemu-system-x86_64 is missing"
  ensure_backports_suite
  apt_update_once
  local target=()
  if [ -n "${bpo:-}" ] && grep -q -- "$bpo" <<<"$(apt-cache policy qemu-system-x86)"; then
    target=(-t "$bpo")
  fi
  # Never let this install remove anything (it would remove qemu-utils with the wrong suite).
  local removed
  removed=$(apt-get -s install --no-install-recommends "${target[@]}" qemu-system-x86 | sed -n 's/^Remv \([^ ]*\).*/\1/p')
  [ -z "$removed" ] || die "installing qemu-system-x86 ${target[*]} would remove: $removed"
  say "installing qemu-system-x86 ${target[*]}"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${target[@]}" qemu-system-x86 >/dev/null
  say "installed $(qemu-system-x86_64 --version | head -1)"
}

# binutils for readelf (the PVH note of the kernel, the static check of test binaries);
# libc6-dev for the static glibc (libc.a) that the crt-static test builds link.
tools=(busybox-static cpio xz-utils zstd binutils libc6-dev)

install_tools() {
  local missing=() p
  for p in "${tools[@]}"; do
    dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
  done
  if [ ${#missing[@]} = 0 ]; then
    say "${tools[*]} present"
    return
  fi
  need_root "missing Debian packages: ${missing[*]}"
  apt_update_once
  say "installing ${missing[*]}"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

# --- Rust target of the static test builds ---------------------------------------------------

# The test binaries are built with an explicit --target (so crt-static stays out of build
# scripts and proc macros); on an x86_64 host its standard library is the host's, elsewhere
# rustup adds it.
rust_target=x86_64-unknown-linux-gnu
ensure_rust_target() {
  if ! command -v rustup >/dev/null; then
    rustc --print sysroot >/dev/null 2>&1 || die "no Rust toolchain (rustc) on PATH"
    [ -d "$(rustc --print sysroot)/lib/rustlib/$rust_target" ] ||
      die "the Rust standard library for $rust_target is missing and there is no rustup to add it"
    return
  fi
  if grep -qx "$rust_target" <<<"$(rustup target list --installed 2>/dev/null)"; then
    say "Rust target $rust_target present"
    return
  fi
  say "rustup target add $rust_target"
  rustup target add "$rust_target" >/dev/null
}

# --- kernel package --------------------------------------------------------------------------

pkg_known() { apt-cache show --no-all-versions "$1" >/dev/null 2>&1; }

# The plain flavour only: the -cloud- kernels have no CAN modules, -rt- is not what the rig runs.
newest_kernel_pkg() {
  apt-cache pkgnames linux-image- | grep -E '^linux-image-[0-9][^ ]*-amd64$' |
    grep -v -E -- '-(cloud|rt)-amd64$' | sort -V | tail -1
}

resolve_kernel_pkg() {
  if pkg_known "$want_pkg"; then echo "$want_pkg"; return; fi
  apt_update_once >&2
  if pkg_known "$want_pkg"; then echo "$want_pkg"; return; fi
  local newest
  newest=$(newest_kernel_pkg)
  [ -n "$newest" ] || die "no linux-image-*-amd64 package in apt's lists"
  say "$want_pkg is not in the archive; taking the newest kernel, $newest" >&2
  echo "$newest"
}

download_deb() {
  local pkg=$1 dir=$2
  rm -f "$dir"/*.deb
  # As root apt would try (and warn about) its _apt sandbox user on this folder.
  if ! (cd "$dir" && apt-get download -q -o APT::Sandbox::User=root "$pkg" >/dev/null); then
    # A stale package list can name a file the mirror has replaced.
    apt_updated=0
    apt_update_once
    (cd "$dir" && apt-get download -q -o APT::Sandbox::User=root "$pkg" >/dev/null) ||
      die "apt-get download $pkg failed"
  fi
}

decompress_module() {
  local src=$1 dst=$2
  case "$src" in
    *.ko) cp "$src" "$dst" ;;
    *.ko.xz) xz -dc "$src" >"$dst" ;;
    *.ko.zst) zstd -q -dc "$src" >"$dst" ;;
    *.ko.gz) gzip -dc "$src" >"$dst" ;;
    *) die "unknown module format: $src" ;;
  esac
}

# Kernel module names treat '-' and '_' alike.
find_module() {
  local tree=$1 name=$2 alt
  alt=$(echo "$name" | tr '_-' '-_')
  find "$tree" \( -name "$name.ko*" -o -name "$alt.ko*" \) -print -quit
}

module_depends() {
  tr '\0' '\n' <"$1" | sed -n 's/^depends=//p' | tr ',' ' '
}

# Appends NAME to the load order after its dependencies (depth first, each module once).
add_module() {
  local tree=$1 out=$2 name=$3 src dep
  grep -qx -- "$name" "$out/load-order" 2>/dev/null && return 0
  src=$(find_module "$tree" "$name")
  [ -n "$src" ] || die "module $name is not in this kernel package"
  decompress_module "$src" "$out/$name.ko"
  for dep in $(module_depends "$out/$name.ko"); do
    add_module "$tree" "$out" "$dep"
  done
  echo "$name" >>"$out/load-order"
}

# The bzImage carries an xz (Debian) or zstd payload: the uncompressed ELF inside has a PVH
# entry point, which qemu -kernel boots directly and skips the slow decompression under TCG.
extract_vmlinux() {
  local bz=$1 out=$2 off
  off=$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$bz" | head -1 | cut -d: -f1 || true)
  if [ -n "$off" ]; then
    tail -c +$((off + 1)) "$bz" | xz -dc --single-stream >"$out" 2>/dev/null || true
  else
    off=$(LC_ALL=C grep -obUaP '\x28\xb5\x2f\xfd' "$bz" | head -1 | cut -d: -f1 || true)
    [ -n "$off" ] && { tail -c +$((off + 1)) "$bz" | zstd -q -dc >"$out" 2>/dev/null || true; }
  fi
  # XEN_ELFNOTE_PHYS32_ENTRY (type 0x12) is the PVH entry point.
  if [ -s "$out" ] && grep -q 'Unknown note type: (0x00000012)' <<<"$(readelf -n "$out" 2>/dev/null)"; then
    return 0
  fi
  rm -f "$out"
  return 1
}

unpack_kernel() {
  local pkg=$1 kdir=$2 tmp deb tree kver bz
  tmp="$cache/unpack.tmp"
  rm -rf "$tmp" "$kdir"
  mkdir -p "$tmp/deb" "$kdir/modules"
  say "downloading $pkg"
  download_deb "$pkg" "$tmp/deb"
  deb=$(ls "$tmp/deb"/*.deb)
  say "unpacking $(basename "$deb") ($(du -m "$deb" | cut -f1) MB)"
  dpkg-deb -x "$deb" "$tmp/root"
  tree=$(find "$tmp/root" -maxdepth 4 -type d -path '*/lib/modules/*' -print -quit)
  [ -n "$tree" ] || die "$pkg has no lib/modules"
  kver=$(basename "$tree")
  bz=$(find "$tmp/root/boot" -name "vmlinuz-$kver" -print -quit)
  [ -n "$bz" ] || die "$pkg has no boot/vmlinuz-$kver"
  cp "$bz" "$kdir/vmlinuz"
  if extract_vmlinux "$bz" "$kdir/vmlinux"; then
    image=vmlinux
  else
    say "no PVH vmlinux could be extracted; booting the bzImage (slower)"
    image=vmlinuz
  fi
  : >"$kdir/modules/load-order"
  for m in $want_modules; do
    add_module "$tree" "$kdir/modules" "$m"
  done
  cat >"$kdir/kernel.env" <<EOF
VM_KERNEL_PKG=$pkg
VM_KERNEL_VERSION=$kver
VM_KERNEL_IMAGE=$image
VM_MODULES="$want_modules"
EOF
  rm -rf "$tmp"
  say "kernel $kver: $image, modules in load order: $(tr '\n' ' ' <"$kdir/modules/load-order")"
}

setup_kernel() {
  local cur="$cache/current.env" pkg kdir
  # The stamp says which package request and module set it was made for.
  if [ -f "$cur" ]; then
    # shellcheck source=/dev/null
    . "$cur"
    if [ "${VM_KERNEL_PKG_REQUESTED:-}" = "$want_pkg" ] && [ "${VM_MODULES_REQUESTED:-}" = "$want_modules" ] &&
      [ -f "$cache/${VM_KERNEL_DIR:-none}/kernel.env" ]; then
      say "kernel ready: $cache/$VM_KERNEL_DIR"
      return
    fi
  fi
  pkg=$(resolve_kernel_pkg)
  kdir="kernel-$pkg"
  unpack_kernel "$pkg" "$cache/$kdir"
  cat >"$cur.tmp" <<EOF
VM_KERNEL_PKG_REQUESTED=$want_pkg
VM_MODULES_REQUESTED="$want_modules"
VM_KERNEL_DIR=$kdir
EOF
  mv "$cur.tmp" "$cur"
}

# --- main --------------------------------------------------------------------------------------

start=$(date +%s.%N)
elapsed() { awk -v s="$start" -v e="$(date +%s.%N)" 'BEGIN { printf "%.1f", e - s }'; }
install_qemu
install_tools
ensure_rust_target
# Captured, not piped into `head`/`grep -q`: under pipefail a reader that stops early can
# SIGPIPE busybox and fail the check at random.
case "$(/bin/busybox --help 2>&1 || true)" in
  *BusyBox*) ;;
  *) die "/bin/busybox is not usable" ;;
esac
setup_kernel
say "done in $(elapsed) s (cache: $cache)"
