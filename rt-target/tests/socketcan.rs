//! SocketCAN without CAN in the kernel: opening a missing interface fails clearly.

use rt_target::bus::socketcan::SocketCanBus;

#[test]
fn opening_a_missing_interface_says_which_and_what_to_do() {
    for fd in [false, true] {
        let err = SocketCanBus::open("rtnocan7", fd).err().expect("no such interface here");
        let text = err.to_string();
        assert!(text.starts_with("cannot open CAN interface `rtnocan7`"), "{text}");
        assert!(text.contains("ip link add dev rtnocan7 type vcan") || text.contains("modprobe"), "{text}");
    }
}
