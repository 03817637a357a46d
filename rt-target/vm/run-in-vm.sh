#!/usr/bin/env bash
# Runs a command inside a small Linux VM (qemu, TCG) whose kernel has SocketCAN, with vcan0 and
# vcan1 up, and exits with the command's exit status.
#
# usage: run-in-vm.sh [options] -- <guest command...>
#   --timeout S          kill the VM after S seconds of wall clock (default 120); exit 124
#   --file HOST[:GUEST]  put a file or folder into the VM (repeatable); GUEST defaults to
#                        /usr/local/bin/<name>, which is on the guest's PATH; a GUEST ending in /
#                        gets the name appended. Binaries must be static: the VM has no libc.
#   --log FILE           also save the raw console log to FILE
#   --quiet              do not stream the console; print its tail only when something fails
#   --vcan N             number of vcan interfaces, vcan0..vcan<N-1> (default 2)
#   --can-mtu M          their MTU: 72 for CAN FD (default), 16 for classic CAN only
#   --mem SIZE           guest memory (default 512M)
# The guest command runs under busybox sh as root in /root, stdin from /dev/null; it can start
# several processes: -- sh -c 'emulator vcan0 & teleop-rt --can vcan0'.
#
# Exit status: the guest command's, read from the "VM-RESULT: <status>" line the guest's init
# prints; 124 on timeout; 125 when the VM gave no result (kernel panic, setup failure in the
# guest, qemu failure); 2 for a usage error on the host.
#
# Environment: VM_CACHE_DIR (see setup-vm.sh), VM_ACCEL (qemu accelerator, default tcg),
# VM_QEMU (qemu binary, default qemu-system-x86_64).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
cache=${VM_CACHE_DIR:-$repo/target/vm-cache}

usage() {
  sed -n '2,/^set -euo/{/^#/s/^# \{0,1\}//p}' "${BASH_SOURCE[0]}" >&2
  exit "${1:-2}"
}
fail() { echo "run-in-vm: $*" >&2; exit 2; }

timeout_s=120
files=()
log_out=
quiet=0
vcan=2
can_mtu=72
mem=512M
while [ $# -gt 0 ]; do
  case "$1" in
    --timeout) timeout_s=${2:?}; shift 2 ;;
    --file) files+=("${2:?}"); shift 2 ;;
    --log) log_out=${2:?}; shift 2 ;;
    --quiet) quiet=1; shift ;;
    --vcan) vcan=${2:?}; shift 2 ;;
    --can-mtu) can_mtu=${2:?}; shift 2 ;;
    --mem) mem=${2:?}; shift 2 ;;
    --) shift; break ;;
    -h | --help) usage 0 ;;
    *) fail "unknown option $1 (the guest command goes after --)" ;;
  esac
done
[ $# -gt 0 ] || usage
[[ "$timeout_s" =~ ^[0-9]+(\.[0-9]+)?$ ]] || fail "--timeout wants seconds, got $timeout_s"
[[ "$vcan" =~ ^[0-9]+$ ]] || fail "--vcan wants a count, got $vcan"
[[ "$can_mtu" =~ ^(16|72)$ ]] || fail "--can-mtu is 16 (classic) or 72 (CAN FD), got $can_mtu"

if [ ! -f "$cache/current.env" ]; then
  echo "run-in-vm: no VM cache at $cache yet: running setup-vm.sh" >&2
  VM_CACHE_DIR=$cache "$here/setup-vm.sh" >&2
fi
# shellcheck source=/dev/null
. "$cache/current.env"
kdir="$cache/$VM_KERNEL_DIR"
# shellcheck source=/dev/null
. "$kdir/kernel.env"

run=$(mktemp -d "${TMPDIR:-/tmp}/vm-run.XXXXXX")
trap 'rm -rf "$run"' EXIT
root="$run/root"
mkdir -p "$root"/{bin,etc,lib/modules,usr/local/bin,root}

# --- initramfs ---------------------------------------------------------------------------------

cp /bin/busybox "$root/bin/busybox"
cp "$here/init.sh" "$root/init"
chmod 755 "$root/init"
cp "$kdir/modules/"*.ko "$kdir/modules/load-order" "$root/lib/modules/"
printf 'VCAN_COUNT=%s\nCAN_MTU=%s\n' "$vcan" "$can_mtu" >"$root/etc/vm.conf"

is_dynamic_elf() {
  [ "$(head -c 4 "$1" | od -An -c | tr -d ' ')" = '177ELF' ] &&
    grep -q 'program interpreter' <<<"$(readelf -l "$1" 2>/dev/null)"
}

for spec in "${files[@]}"; do
  host=${spec%%:*}
  guest=/usr/local/bin/
  [ "$host" = "$spec" ] || guest=${spec#*:}
  [ -e "$host" ] || fail "--file $host: no such file"
  [[ "$guest" == /* ]] || fail "--file $spec: the guest path must be absolute"
  [[ "$guest" == */ ]] && guest="$guest$(basename "$host")"
  if [ -f "$host" ] && is_dynamic_elf "$host"; then
    echo "run-in-vm: warning: $host is dynamically linked and will not start in the VM (no libc" \
      "there); build it with RUSTFLAGS='-C target-feature=+crt-static' --target x86_64-unknown-linux-gnu" >&2
  fi
  mkdir -p "$root$(dirname "$guest")"
  cp -a "$host" "$root$guest"
done

# The command, one single-quoted word per argument, for the guest's sh.
{
  printf '#!/bin/sh\n'
  for arg in "$@"; do
    printf "'%s' " "${arg//\'/\'\\\'\'}"
  done
  printf '\n'
} >"$root/run.sh"

# Uncompressed: decompressing in the guest costs more under TCG than copying on the host.
(cd "$root" && find . | cpio -o -H newc -R 0:0 --quiet) >"$run/initrd.cpio"

# --- boot ----------------------------------------------------------------------------------------

log=${log_out:-$run/console.log}
mkdir -p "$(dirname "$log")"
qemu=(
  "${VM_QEMU:-qemu-system-x86_64}" -M pc -accel "${VM_ACCEL:-tcg}" -cpu max -smp 1 -m "$mem"
  -nodefaults -no-user-config -display none -serial stdio -monitor none -no-reboot
  -kernel "$kdir/$VM_KERNEL_IMAGE" -initrd "$run/initrd.cpio"
  -append "console=ttyS0 quiet panic=-1 random.trust_cpu=on"
)
# fd 3 is where the console goes (a dup, not a reopen of /dev/stdout, which would rewind a
# regular file that stdout points to).
if [ "$quiet" = 1 ]; then exec 3>/dev/null; else exec 3>&1; fi
set +e
timeout -k 5 "$timeout_s" "${qemu[@]}" </dev/null | tee "$log" | sed -u 's/\r$//' >&3
qemu_rc=${PIPESTATUS[0]}
set -e

tail_log() {
  if [ "$quiet" = 1 ]; then
    echo "run-in-vm: last console lines:" >&2
    tail -n 30 "$log" | sed 's/\r$//; s/^/  | /' >&2
  fi
  [ -z "$log_out" ] || echo "run-in-vm: console log: $log_out" >&2
}

if [ "$qemu_rc" = 124 ] || [ "$qemu_rc" = 137 ]; then
  echo "run-in-vm: TIMEOUT: the VM did not finish within $timeout_s s" >&2
  tail_log
  exit 124
fi
result=$(tr -d '\r' <"$log" | sed -n 's/^VM-RESULT: \([0-9]\{1,3\}\)$/\1/p' | tail -n 1)
if [ -n "$result" ]; then
  exit "$result"
fi
if grep -aq 'VM-SETUP-FAILED' "$log"; then
  echo "run-in-vm: the guest's setup failed: $(tr -d '\r' <"$log" | sed -n 's/^VM-SETUP-FAILED: //p' | head -1)" >&2
elif grep -aq 'Kernel panic' "$log"; then
  echo "run-in-vm: KERNEL PANIC in the VM: $(tr -d '\r' <"$log" | grep -a 'Kernel panic' | head -1)" >&2
else
  echo "run-in-vm: no VM-RESULT line on the console (qemu exit status $qemu_rc)" >&2
fi
tail_log
exit 125
