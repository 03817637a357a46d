//! The in-process bus: every endpoint sees every other endpoint's frames in one total order,
//! never its own; overruns are counted; fault hooks act; threads may share it.

use rt_target::bus::inproc::{Corruption, InprocBus};
use rt_target::bus::{BusError, CanBus, Frame};

#[test]
fn broadcast_to_all_other_endpoints_in_send_order() {
    let bus = InprocBus::new(256);
    let (mut a, mut b, mut c) = (bus.endpoint(), bus.endpoint(), bus.endpoint());
    a.send(&Frame::classic(0x101, &[1])).unwrap();
    b.send(&Frame::classic(0x102, &[2])).unwrap();
    a.send(&Frame::fd(0x103, &[3; 10], true)).unwrap();
    let ids = |e: &mut rt_target::bus::inproc::InprocEndpoint| {
        let mut v = Vec::new();
        while let Some(f) = e.recv().unwrap() {
            v.push(f.id());
        }
        v
    };
    assert_eq!(ids(&mut c), vec![0x101, 0x102, 0x103]);
    assert_eq!(ids(&mut a), vec![0x102], "not its own frames");
    assert_eq!(ids(&mut b), vec![0x101, 0x103]);
    // The FD frame kept its kind, flags and padded length.
    a.send(&Frame::fd(0x104, &[7; 10], true)).unwrap();
    let f = c.recv().unwrap().unwrap();
    assert!(f.is_fd() && f.is_brs());
    assert_eq!(f.data(), &[7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 0, 0]);
    assert_eq!(c.status().rx_frames, 4);
}

#[test]
fn a_reader_that_falls_behind_loses_the_oldest_frames_and_counts_them() {
    let bus = InprocBus::new(256);
    let (mut tx, mut rx) = (bus.endpoint(), bus.endpoint());
    for i in 0..1000u32 {
        tx.send(&Frame::classic(0x200, &i.to_le_bytes())).unwrap();
    }
    let mut got = Vec::new();
    while let Some(f) = rx.recv().unwrap() {
        got.push(u32::from_le_bytes(f.data().try_into().unwrap()));
    }
    // The ring holds the newest 256; the 744 before are lost, and said so.
    assert_eq!(got, (744..1000).collect::<Vec<_>>());
    assert_eq!(rx.status().rx_lost, 744);
}

#[test]
fn threads_share_a_bus_without_losing_or_reordering() {
    let bus = InprocBus::new(1 << 16);
    let mut rx = bus.endpoint();
    let senders: Vec<_> = (0..3u16)
        .map(|s| {
            let mut ep = bus.endpoint();
            std::thread::spawn(move || {
                for i in 0..10_000u32 {
                    ep.send(&Frame::classic(0x300 + s, &i.to_le_bytes())).unwrap();
                }
            })
        })
        .collect();
    let mut next = [0u32; 3];
    let mut total = 0;
    while total < 30_000 {
        match rx.recv().unwrap() {
            Some(f) => {
                let s = (f.id() - 0x300) as usize;
                let i = u32::from_le_bytes(f.data().try_into().unwrap());
                assert_eq!(i, next[s], "sender {s} out of order");
                next[s] += 1;
                total += 1;
            }
            None => std::thread::yield_now(),
        }
    }
    for t in senders {
        t.join().unwrap();
    }
    assert_eq!(rx.status().rx_lost, 0);
    assert_eq!(rx.recv().unwrap(), None);
}

#[test]
fn fault_hooks_silence_corrupt_and_bus_off() {
    let bus = InprocBus::new(256);
    let (mut drive, mut master) = (bus.endpoint(), bus.endpoint());
    bus.silence_node(5, true);
    drive.send(&Frame::classic(0x185, &[1, 2])).unwrap(); // TPDO1 of node 5: dropped
    drive.send(&Frame::classic(0x186, &[1, 2])).unwrap(); // node 6: passes
    drive.send(&Frame::classic(0x080, &[])).unwrap(); // SYNC carries no node id: passes
    assert_eq!(master.recv().unwrap().map(|f| f.id()), Some(0x186));
    assert_eq!(master.recv().unwrap().map(|f| f.id()), Some(0x080));
    assert_eq!(master.recv().unwrap(), None);
    assert_eq!(bus.fault_dropped(), 1);
    bus.silence_node(5, false);

    bus.corrupt_next(0x186, 2, Corruption::Length(1));
    for _ in 0..3 {
        drive.send(&Frame::classic(0x186, &[1, 2, 3])).unwrap();
    }
    let lens: Vec<usize> = std::iter::from_fn(|| master.recv().unwrap()).map(|f| f.len()).collect();
    assert_eq!(lens, vec![1, 1, 3]);
    bus.corrupt_next(0x186, 1, Corruption::FlipBits { byte: 1, mask: 0x80 });
    drive.send(&Frame::classic(0x186, &[1, 2, 3])).unwrap();
    assert_eq!(master.recv().unwrap().unwrap().data(), &[1, 0x82, 3]);
    assert_eq!(bus.corrupted(), 3);

    bus.set_bus_off(drive.id(), true);
    assert_eq!(drive.send(&Frame::classic(0x186, &[])), Err(BusError::BusOff));
    assert!(drive.status().bus_off && !master.status().bus_off);
    bus.set_bus_off(drive.id(), false);
    assert!(drive.send(&Frame::classic(0x186, &[])).is_ok());
}
