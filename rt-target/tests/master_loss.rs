//! What the drives do about their master, against emulated drives that watch their
//! communication as conforming ones do: a master that dies leaves no drive running (heartbeat
//! consumer 0x1016 and abort connection option 0x6007); a cycle the loop skips stops nothing
//! (no SYNC monitoring by 0x1006); the drives move by the master's cycle (interpolation period
//! 0x60C2, which a drive would otherwise default); an optional object a drive lacks is skipped.

mod common;

use common::SimRig;
use rt_target::bus::inproc::InprocEndpoint;
use rt_target::bus::CanBus;
use rt_target::canopen::cia402::DriveState;
use rt_target::canopen::nmt::NmtState;
use rt_target::emulator::{Axis, InertiaAxis};

/// The shipped rig, booted, with an extra endpoint on bus 0 to watch its frames.
fn booted() -> (SimRig, InprocEndpoint) {
    let mut rig = SimRig::default_rig();
    let watch = rig.buses[0].bus.endpoint();
    rig.boot().expect("boot");
    (rig, watch)
}

/// Runs `cycles` cycles with `torque` on axis 0 of every bus; returns when the master's last
/// heartbeat on bus 0 went out (µs), from the frames `watch` saw.
fn run(rig: &mut SimRig, watch: &mut InprocEndpoint, cycles: usize, torque: f64) -> Option<u64> {
    let heartbeat = 0x700 + u32::from(rig.desc.master.node_id);
    let mut last = None;
    for _ in 0..cycles {
        let now = rig.now_us;
        rig.cycle(|_, _, c| c.axes[0].torque = torque);
        while let Ok(Some(f)) = watch.recv() {
            if f.id() == heartbeat {
                last = Some(now);
            }
        }
    }
    last
}

#[test]
fn a_master_that_dies_leaves_no_drive_in_operation_enabled() {
    let (mut rig, mut watch) = booted();
    let master = rig.desc.master;
    // The axes under torque, moving.
    let last_heartbeat = run(&mut rig, &mut watch, 200, 0.3).expect("the master's heartbeat is on the bus");
    assert!(rig.buses.iter().all(|b| b.rack.drives().iter().all(|d| d.state() == DriveState::OperationEnabled)));
    let speed = |rig: &SimRig| rig.buses[0].rack.drives()[0].axis().velocity().abs();
    let moving = speed(&rig);
    assert!(moving > 1.0, "{moving}");

    // The master dies (no more frames of it); the drives go on by the clock.
    let death = rig.now_us;
    let mut left: Vec<Vec<Option<u64>>> = rig.buses.iter().map(|b| vec![None; b.rack.drives().len()]).collect();
    let mut emcy_8130 = 0;
    for t in (death..death + 100_000).step_by(1000) {
        for (b, left) in rig.buses.iter_mut().zip(&mut left) {
            b.rack.poll(&mut b.rack_ep, t);
            for (d, l) in b.rack.drives().iter().zip(left.iter_mut()) {
                if d.state() != DriveState::OperationEnabled && l.is_none() {
                    *l = Some(t);
                }
            }
        }
        while let Ok(Some(f)) = watch.recv() {
            emcy_8130 += usize::from((0x81..=0xFF).contains(&f.id()) && f.data()[..2] == [0x30, 0x81]);
        }
    }
    // Every drive of every bus left "operation enabled" within 1.5 heartbeat periods of the
    // master's last heartbeat (its consumer time), and said why.
    let bound = last_heartbeat + 3 * master.heartbeat_us() / 2;
    for (i, left) in left.iter().enumerate() {
        for (k, l) in left.iter().enumerate() {
            let l = l.unwrap_or_else(|| panic!("bus {i}, drive {k}: still in operation enabled 100 ms after"));
            assert!(l <= bound + 1000, "bus {i}, drive {k}: left at {l} µs, the bound is {bound} µs");
        }
    }
    assert_eq!(emcy_8130, rig.buses[0].rack.drives().len(), "EMCY 0x8130 (heartbeat error) from each drive of bus 0");
    // The quick stop (the shipped on_loss) braked the axis that was moving.
    let d = &rig.buses[0].rack.drives()[0];
    assert!(matches!(d.state(), DriveState::QuickStopActive | DriveState::SwitchOnDisabled), "{:?}", d.state());
    assert_eq!(d.nmt_state(), NmtState::PreOperational);
    assert!(speed(&rig) < 0.05 * moving, "{} from {moving}", speed(&rig));
}

#[test]
fn without_the_heartbeat_consumer_a_cst_drive_keeps_its_last_torque() {
    // The same death with the drives never told to watch the master (as a master that does not
    // configure 0x1016 leaves them): the axis keeps accelerating.
    let (mut rig, mut watch) = booted();
    run(&mut rig, &mut watch, 200, 0.3);
    let b = &mut rig.buses[0];
    let d = &mut b.rack.drives_mut()[0];
    d.forget_master();
    let v0 = d.axis().velocity();
    let death = rig.now_us;
    for t in (death..death + 100_000).step_by(1000) {
        b.rack.poll(&mut b.rack_ep, t);
    }
    let d = &b.rack.drives()[0];
    assert_eq!(d.state(), DriveState::OperationEnabled);
    assert!(d.axis().velocity() > v0 + 0.5, "{} then {}", v0, d.axis().velocity());
}

#[test]
fn a_cycle_the_loop_skips_stops_no_drive() {
    let (mut rig, mut watch) = booted();
    run(&mut rig, &mut watch, 50, 0.0);
    // Three overruns in a row: no SYNC, no RPDO for 4 ms (the drives are polled by the clock).
    let skipped = rig.now_us;
    for t in (skipped..skipped + 4000).step_by(1000) {
        for b in &mut rig.buses {
            b.rack.poll(&mut b.rack_ep, t);
        }
    }
    rig.now_us += 4000;
    run(&mut rig, &mut watch, 50, 0.0);
    for b in &rig.buses {
        for d in b.rack.drives() {
            assert_eq!((d.state(), d.nmt_state()), (DriveState::OperationEnabled, NmtState::Operational));
            assert_eq!(d.dictionary().cycle_period_us, 0, "no SYNC monitoring asked of the drive");
        }
        let h = b.master.health(rig.now_us);
        assert!(h.ok(), "{h}");
    }
}

#[test]
fn the_drives_move_by_the_masters_cycle() {
    let (mut rig, mut watch) = booted();
    let n = rig.desc.buses[0].nodes[0].clone();
    let sim = n.sim.unwrap();
    let (q0, qd0) = {
        let a = rig.buses[0].rack.drives()[0].axis();
        (a.position(), a.velocity())
    };
    // The drive's interpolation period is the master's cycle ...
    assert_eq!(rig.buses[0].rack.drives()[0].dictionary().interpolation_period_us(), rig.cycle_us as f64);
    // ... so 500 cycles of a torque move the axis as 0.5 s of it does (the emulator's own
    // default, 2 ms, would make it a second). The torque goes out as per mille of the rated
    // torque: the closed form takes the value the drive applied.
    run(&mut rig, &mut watch, 500, 0.25);
    let a = rig.buses[0].rack.drives()[0].axis();
    let tau = a.torque_actual();
    assert!((tau - 0.25).abs() < n.gear_ratio * n.rated_torque / 1000.0, "{tau}");
    let mut expected = (q0, qd0);
    // The first cycle's RPDO takes effect at its SYNC: 500 steps of the cycle.
    for _ in 0..500 {
        expected = InertiaAxis::step_exact(&sim, expected.0, expected.1, tau, rig.cycle_us as f64 * 1e-6);
    }
    assert!((a.position() - expected.0).abs() < 1e-9, "{} vs {}", a.position(), expected.0);
}

#[test]
fn an_optional_object_a_drive_lacks_is_skipped_and_counted() {
    // The emulated drives have no RPDO event timer (0x1400:5): the boot goes on without it.
    let (rig, _) = booted();
    for b in &rig.buses {
        let h = b.master.health(rig.now_us);
        for n in h.nodes.iter().flatten() {
            assert_eq!(n.optional_missing, 1, "node {}: the RPDO event timer", n.node_id);
        }
    }
}

#[test]
fn a_drive_told_the_cycle_period_takes_a_skipped_sync_for_a_lost_master() {
    // What the drives would do to a master that wrote 0x1006 = its cycle (as CANopenNode
    // does with it): one overrun of 1.5 periods and the drive is pre-operational.
    use rt_target::canopen::sdo::SdoRequest;
    let (mut rig, mut watch) = booted();
    run(&mut rig, &mut watch, 20, 0.0);
    let period = rig.cycle_us as u32;
    let set = SdoRequest::Download { index: 0x1006, sub: 0, value: period, len: 4 }.frame(1);
    let mut test_ep = rig.buses[0].bus.endpoint();
    test_ep.send(&set).unwrap();
    run(&mut rig, &mut watch, 20, 0.0);
    let d = &rig.buses[0].rack.drives()[0];
    assert_eq!(d.dictionary().cycle_period_us, period);
    assert_eq!((d.state(), d.nmt_state()), (DriveState::OperationEnabled, NmtState::Operational), "SYNCs on time");
    // Two cycles without SYNC.
    let skipped = rig.now_us;
    let b = &mut rig.buses[0];
    for t in [skipped, skipped + 1000, skipped + 2000] {
        b.rack.poll(&mut b.rack_ep, t);
    }
    let d = &rig.buses[0].rack.drives()[0];
    assert_eq!(d.nmt_state(), NmtState::PreOperational, "SYNC timeout");
    assert_ne!(d.state(), DriveState::OperationEnabled);
    let mut sync_timeout = false;
    while let Ok(Some(f)) = watch.recv() {
        sync_timeout |= f.id() == 0x81 && f.data()[..2] == [0x00, 0x81];
    }
    assert!(sync_timeout, "EMCY 0x8100 from node 1");
    // The other drives, not told the period, are unmoved.
    assert!(rig.buses[0].rack.drives()[1..].iter().all(|d| d.nmt_state() == NmtState::Operational));
}
