#!/usr/bin/env bash
# Self-test of the VM harness: prepares it (setup-vm.sh), builds the probe (probe/, static), and
# checks that real SocketCAN works in the VM and that run-in-vm.sh reports exit statuses,
# timeouts and kernel panics. Prints timings, and "N passed, N failed" last; exit status 0 only
# when every check passed.
# The guest commands and patterns below are single-quoted on purpose: the guest's sh expands them.
# shellcheck disable=SC2016
set -euo pipefail

tag=selftest
# shellcheck source=checks.sh
. "$(dirname "${BASH_SOURCE[0]}")/checks.sh"
fresh_out selftest

t_all=$(now)

t=$(now)
"$here/setup-vm.sh"
echo "selftest: setup-vm.sh took $(since "$t") s"

# Static, for a VM without libc. The probe has its own workspace and target dir.
t=$(now)
probe=$("$here/build-static.sh" "$here/probe" "$cache/probe-target" vm-probe --locked)
echo "selftest: probe built in $(since "$t") s"

# check NAME WANT_STATUS 'PATTERN...' -- RUN-IN-VM ARGS...: see vm_check in checks.sh.
check() { vm_check "$@" || true; }

# Boot time: a VM that runs `true`, median of three.
boots=()
for _ in 1 2 3; do
  t=$(now)
  "$run" --quiet -- true
  boots+=("$(since "$t")")
done
boot_median=$(printf '%s\n' "${boots[@]}" | sort -n | sed -n 2p)
echo "selftest: boot + power-off with \`true\`: ${boots[*]} s, median $boot_median s"

check probe 0 '^PROBE-OK$
^probe: 1000 classic frames on vcan0 received in order
^probe: vcan1 is isolated from vcan0
^probe: CAN FD frame .* received whole' \
  -- --file "$probe" -- vm-probe

check classic-mtu 0 '^PROBE-OK$
CAN mtu 16: vcan0 vcan1$
^probe: vcan0 has mtu 16: CAN FD not checked' \
  -- --can-mtu 16 --file "$probe:/opt/probe/" -- /opt/probe/vm-probe

# Two guest processes: a receiver in the background, a sender once the receiver is bound.
check two-processes 0 '^probe: received 1000 frames from another process on vcan1
^probe: sent 1000 frames on vcan1' \
  -- --file "$probe" -- sh -c 'vm-probe recv vcan1 1000 /tmp/rx-ready & rx=$!
    while [ ! -e /tmp/rx-ready ] && kill -0 $rx 2>/dev/null; do sleep 0.05; done
    vm-probe send vcan1 1000 && wait $rx'

# A failing guest: the probe fails on a missing interface, the shell's own status comes back,
# and an argument with a quote and a $ survives the trip.
check failing-guest 3 '^PROBE-FAIL: open .* vcan7
^probe-status=1$
^it'\''s \$HOME$' \
  -- --file "$probe" -- sh -c 'vm-probe selftest vcan7 vcan1 10; echo "probe-status=$?"; echo "$0"; exit 3' "it's \$HOME"

check timeout 124 '| VM-READY: kernel
TIMEOUT: the VM did not finish within 15 s' \
  -- --quiet --timeout 15 -- sleep 600

check kernel-panic 125 'KERNEL PANIC in the VM' \
  -- --quiet -- sh -c 'echo c >/proc/sysrq-trigger'

check missing-file 2 'no such file' \
  -- --file /nonexistent/vm-probe -- true

echo "selftest: total $(since "$t_all") s (logs in $out)"
summary
