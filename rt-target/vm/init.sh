#!/bin/busybox sh
# PID 1 of the test VM (busybox sh). Mounts the kernel file systems, loads the CAN modules,
# creates the vcan interfaces, runs /run.sh (the guest command written by run-in-vm.sh), prints
# "VM-RESULT: <exit status>" on the console and powers the VM off.
# Setup failures print "VM-SETUP-FAILED: <why>" and power off without a result line, so the host
# cannot mistake them for the command's own status.

/bin/busybox --install -s /bin
export PATH=/usr/local/bin:/bin HOME=/root TMPDIR=/tmp RUST_BACKTRACE=1

setup_failed() {
  echo "VM-SETUP-FAILED: $*"
  poweroff -f
}

mkdir -p /proc /sys /dev /tmp /run /root
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
mkdir -p /dev/shm /dev/pts
mount -t devpts devpts /dev/pts
mount -t tmpfs tmpfs /dev/shm
mount -t tmpfs tmpfs /tmp
hostname vm

# VCAN_COUNT and CAN_MTU, from run-in-vm.sh.
# shellcheck source=/dev/null
. /etc/vm.conf

while read -r m; do
  insmod "/lib/modules/$m.ko" || setup_failed "insmod $m"
done </lib/modules/load-order

ip link set lo up || setup_failed "loopback up"
i=0
ifaces=
while [ "$i" -lt "$VCAN_COUNT" ]; do
  ip link add dev "vcan$i" type vcan || setup_failed "ip link add vcan$i"
  ip link set "vcan$i" mtu "$CAN_MTU" || setup_failed "vcan$i mtu $CAN_MTU"
  ip link set up "vcan$i" || setup_failed "vcan$i up"
  ifaces="$ifaces vcan$i"
  i=$((i + 1))
done

echo "VM-READY: kernel $(uname -r), CAN mtu $CAN_MTU:$ifaces"
cd /root || setup_failed "cd /root"
sh /run.sh </dev/null
rc=$?
# The command's output may not end with a newline: the marker gets a line of its own.
echo
echo "VM-RESULT: $rc"
poweroff -f
