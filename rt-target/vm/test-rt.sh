#!/usr/bin/env bash
# teleop-rt over real SocketCAN in the qemu VM (see README.md here): the emulated drives
# (`teleop-rt emulate`, moving the plant-fmus models of the master arm with the operator's hand
# and of the Chula III) and the master (`teleop-rt --bus ...`) as two processes on vcan0/vcan1
# run the closed loop to "enabled"; a silenced node gives a safe stop within the configured
# bound; a description with four axes on one bus is refused with the numbers.
# Builds teleop-rt static first. Prints "N passed, N failed" last; exit status 0 only when every
# check passed.
# The guest commands are single-quoted on purpose: the guest's sh expands them.
# shellcheck disable=SC2016
set -euo pipefail

tag=test-rt
# shellcheck source=checks.sh
. "$(dirname "${BASH_SOURCE[0]}")/checks.sh"
fresh_out test-rt

# Packages, kernel and the Rust target first (idempotent: 0.1 s once done).
"$here/setup-vm.sh"

bin=$("$here/build-static.sh" "$repo" "${CARGO_TARGET_DIR:-$repo/target}" teleop-rt -p rt-target --bin teleop-rt)

# check NAME WANT_STATUS 'PATTERN...' GUEST COMMAND...: vm_check (checks.sh) with teleop-rt
# and the rig's data files in the guest.
check() {
  local name=$1 want=$2 patterns=$3
  shift 3
  vm_check "$name" "$want" "$patterns" -- --timeout 400 --file "$bin" --file "$repo/rt-target/data:/root/data" -- "$@"
}

# The drives in the background (ready once their sockets are open), the master in front; then
# the drives are stopped with SIGINT and print their own marker. $0: the master's extra options.
# Durations and injection times count the rig's cycles: teleop-vm.json runs them in slow motion
# (time_scale 10), so 4 s of the rig take 40 s in the VM.
two_processes='teleop-rt emulate --bus data/bus-vcan.json --config data/teleop-vm.json --ready /tmp/emu-ready &
  emu=$!
  while [ ! -e /tmp/emu-ready ] && kill -0 $emu 2>/dev/null; do sleep 0.05; done
  teleop-rt --bus data/bus-vcan.json --config data/teleop-vm.json --duration 4 $0
  status=$?
  kill -INT $emu; wait $emu
  exit $status'

check closed-loop 0 '^TELEOP-RT-DONE state=disabled furthest=enabled faults=0 .*enabled_cycles=[1-9][0-9]{3}
drives on SocketCAN vcan0, vcan1
^teleop-rt emulate: plants: master arm model \(plant-fmus\) held by the scripted operator .*Chula III model \(plant-fmus\) carrying 2 kg
^TELEOP-RT-EMULATE-DONE polls=[0-9]+ plant_steps master=[1-9][0-9]* slave=[1-9][0-9]*' \
  sh -c "$two_processes" "--quiet" || true

# Node 12 (slave joint 2) cut at 2.5 s (enabled by then): a fault names it, the safe stop comes
# within the bound.
if check silenced-node 3 '^TELEOP-RT-FAULT kind=(feedback_lost|heartbeat_lost) node=12
state enabled -> fault' \
  sh -c "$two_processes" "--inject silence:12@2.5"; then
  line=$(grep -E '^TELEOP-RT-FAULT' "$out/silenced-node.log" | head -1)
  reaction=$(sed -n 's/.*reaction_cycles=\([0-9]*\).*/\1/p' <<<"$line")
  bound=$(sed -n 's/.*bound_cycles=\([0-9]*\).*/\1/p' <<<"$line")
  if [ -n "$reaction" ] && [ "$reaction" -le "$bound" ]; then
    echo "test-rt: ok   silenced-node reaction $reaction cycles <= bound $bound"
    passed=$((passed + 1))
  else
    echo "test-rt: FAIL silenced-node reaction '$reaction' cycles, bound '$bound': $line"
    failed=$((failed + 1))
  fi
fi

check bus-load-refused 2 '^\s*\[OVER\] bus `master-a` at 1000 kbit/s: 90\.7 %
refused: bus load above the 70 % limit' \
  teleop-rt --bus data/bus-overload.json --duration 1 || true

echo "test-rt: logs in $out"
summary
