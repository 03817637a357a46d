//! The master and 12 emulated drives on in-process buses: boot, cyclic exchange against closed
//! forms, heartbeat loss, corrupted frames, drive faults, quick stop, boot errors.

mod common;

use common::SimRig;
use rt_target::bus::description::{Arm, BusDescription, JointKind, NodeConfig};
use rt_target::bus::inproc::Corruption;
use rt_target::canopen::cia402::DriveState;
use rt_target::canopen::{BootError, CanopenMaster};

/// Joint torque per per-mille and counts per joint unit, written from the description's
/// definitions (not from the library's `Scaling`).
fn units(n: &NodeConfig) -> (f64, f64) {
    let k = match n.kind {
        JointKind::Revolute => n.gear_ratio,
        JointKind::Prismatic => std::f64::consts::TAU * n.gear_ratio,
    };
    (k * n.rated_torque / 1000.0, k * f64::from(n.counts_per_rev) / std::f64::consts::TAU)
}

/// Position from rest after `t` seconds of constant torque: `J q'' = tau - b q'`.
fn closed_form(q0: f64, j: f64, b: f64, tau: f64, t: f64) -> f64 {
    let v_inf = tau / b;
    q0 + v_inf * t - v_inf * (j / b) * (1.0 - (-b * t / j).exp())
}

#[test]
fn boot_and_1000_cycles_follow_the_commanded_torques() {
    let mut rig = SimRig::default_rig();
    rig.boot().expect("boot");
    let desc = rig.desc.clone();
    // Each axis gets its own torque: a tenth of its limit, alternating in sign.
    let torque = |b: usize, i: usize| {
        let n = &desc.buses[b].nodes[i];
        n.limits.torque_max * 0.1 * if (b + i).is_multiple_of(2) { 1.0 } else { -1.0 }
    };
    let dt = 1.0 / desc.cycle_hz;
    for c in 0..1000 {
        rig.cycle(|b, fb, cmd| {
            assert_eq!(fb.axes().len(), 3);
            for i in 0..3 {
                cmd.axes[i].torque = torque(b, i);
            }
        });
        if c == 0 {
            continue;
        }
        for (b, bus) in rig.buses.iter().enumerate() {
            for (i, a) in bus.feedback.axes().iter().enumerate() {
                let n = &desc.buses[b].nodes[i];
                let sim = n.sim.unwrap();
                let (per_mille, counts) = units(n);
                let tau_q = (torque(b, i) / per_mille).round() * per_mille;
                // The TPDO read in cycle c was sampled at the SYNC of cycle c-1, after c-1
                // periods of torque.
                let m = (c - 1) as f64;
                let q = closed_form(sim.initial_position, sim.inertia, sim.damping, tau_q, m * dt);
                assert!(
                    (a.position - q).abs() <= 0.5 / counts + 1e-12,
                    "cycle {c} node {}: {} vs {q}",
                    n.node_id,
                    a.position
                );
                assert_eq!(a.state, Some(DriveState::OperationEnabled));
                assert!(a.fresh);
                if c >= 2 {
                    let q_prev = closed_form(sim.initial_position, sim.inertia, sim.damping, tau_q, (m - 1.0) * dt);
                    assert!(
                        (a.velocity - (q - q_prev) / dt).abs() <= 1.0 / counts / dt + 1e-9,
                        "velocity node {}",
                        n.node_id
                    );
                }
            }
        }
    }
    for b in &rig.buses {
        let h = b.master.health(rig.now_us);
        assert!(h.ok(), "{h}");
        assert_eq!(h.unknown_frames, 0);
    }
    // The axes really moved (joint 1 of the master: +0.3 N·m on 0.02 kg·m² for a second).
    let q1 = rig.buses[0].feedback.joint(Arm::Master, 1).unwrap().position;
    assert!(q1 > 0.5, "{q1}");
}

#[test]
fn csp_rig_slaves_follow_position_targets_with_the_torque_as_feed_forward() {
    let desc = BusDescription::from_json(include_str!("../data/bus-csp.json")).unwrap();
    let mut rig = SimRig::new(desc.clone());
    rig.boot().expect("boot");
    let dt = 1.0 / desc.cycle_hz;
    let slave = [2usize, 3, 4];
    let target = |bus: usize, i: usize, c: usize| {
        let n = &desc.buses[bus].nodes[i];
        let mid = 0.5 * (n.limits.position_min + n.limits.position_max);
        mid + 0.2 * (std::f64::consts::TAU * 0.5 * c as f64 * dt).sin() * (1.0 - (-(c as f64) * dt / 0.1).exp())
    };
    let mut worst: f64 = 0.0;
    for c in 0..1500 {
        rig.cycle(|b, _, cmd| {
            if slave.contains(&b) {
                for i in 0..2 {
                    cmd.axes[i].position = target(b, i, c);
                }
            }
        });
        for &b in &slave {
            for (i, a) in rig.buses[b].feedback.axes().iter().enumerate() {
                if c > 500 {
                    // Feedback of cycle c is the position at SYNC c-1, after the target of
                    // cycle c-2 was in force for one period.
                    worst = worst.max((a.position - target(b, i, c - 2)).abs());
                }
            }
        }
    }
    assert!(worst < 0.05, "tracking error {worst} rad");
    // The master arm, commanded zero torque, stayed where it was.
    for a in rig.buses[0].feedback.axes() {
        let n = desc.buses[0].nodes.iter().find(|n| n.node_id == a.node_id).unwrap();
        assert!((a.position - n.sim.unwrap().initial_position).abs() < 1e-3);
    }

    // The torque goes to the drive as feed-forward (torque offset 0x60B2): held at a target
    // with a feed-forward tau and nothing else acting, the drive's position loop settles where
    // k_p (q_t - q) + tau = 0, tau / k_p beyond the target (a drive that got it in the target
    // torque, which CSP ignores, would settle on the target).
    let n = desc.buses[2].nodes[0].clone();
    let (q_t, tau) = (0.1, 5.0);
    for _ in 0..3000 {
        rig.cycle(|b, _, cmd| {
            if b == 2 {
                cmd.axes[0].position = q_t;
                cmd.axes[0].torque = tau;
            }
        });
    }
    let q = rig.buses[2].feedback.axes()[0].position;
    let expected = q_t + tau / n.sim.unwrap().position_gain;
    assert!((q - expected).abs() < 1e-3, "settled at {q}, expected {expected}");
}

fn booted() -> SimRig {
    let mut rig = SimRig::default_rig();
    rig.boot().expect("boot");
    for _ in 0..20 {
        rig.cycle(|_, _, _| {});
    }
    rig
}

#[test]
fn a_silenced_node_is_reported_within_its_heartbeat_timeout() {
    let mut rig = booted();
    let node = rig.desc.buses[2].nodes[1].clone();
    assert_eq!((node.node_id, node.arm, node.joint), (12, Arm::Slave, 2));
    let cycle_ms = 1000.0 / rig.desc.cycle_hz;
    let timeout_cycles = (f64::from(node.heartbeat_timeout_ms) / cycle_ms) as u64;
    let period_cycles = (f64::from(node.heartbeat_ms) / cycle_ms) as u64;
    rig.buses[2].bus.silence_node(12, true);
    let (mut stale_at, mut silent_at) = (None, None);
    for c in 1..=300u64 {
        rig.cycle(|_, _, _| {});
        let h = rig.buses[2].master.health(rig.now_us);
        if h.stale().contains(12) && stale_at.is_none() {
            stale_at = Some(c);
        }
        if h.silent().contains(12) && silent_at.is_none() {
            silent_at = Some(c);
            let text = h.to_string();
            assert!(text.contains("node 12 (Slave joint 2): silent for"), "{text}");
            assert_eq!(h.silent().len(), 1, "only node 12");
        }
    }
    let pdo_cycles = u64::from(rig.desc.timeouts.pdo_cycles);
    let stale_at = stale_at.expect("stale reported");
    assert!(stale_at > pdo_cycles && stale_at <= pdo_cycles + 2, "stale after {stale_at} cycles");
    // The last heartbeat came at most one period before the silence: the report comes after
    // timeout - period and at most one cycle after the timeout.
    let silent_at = silent_at.expect("silence reported");
    assert!(
        silent_at > timeout_cycles - period_cycles && silent_at <= timeout_cycles + 1,
        "silent after {silent_at} cycles"
    );
    // The other buses noticed nothing.
    assert!(rig.buses[0].master.health(rig.now_us).ok());
    // Back on the bus: reported healthy again.
    rig.buses[2].bus.silence_node(12, false);
    for _ in 0..60 {
        rig.cycle(|_, _, _| {});
    }
    let h = rig.buses[2].master.health(rig.now_us);
    assert!(h.ok(), "{h}");
}

#[test]
fn corrupted_frames_are_counted_not_obeyed() {
    let mut rig = booted();
    let b = &mut rig.buses[0];
    // A TPDO of node 2 cut to 2 bytes, one whose statusword 0x0237 becomes 0x0235 (no CiA 402
    // state), and an RPDO of node 1
    // cut to one byte (the drive answers with EMCY 0x8210, "PDO not processed, length error").
    b.bus.corrupt_next(0x182, 1, Corruption::Length(2));
    rig.cycle(|_, _, _| {});
    rig.cycle(|_, _, _| {});
    rig.buses[0].bus.corrupt_next(0x182, 1, Corruption::FlipBits { byte: 0, mask: 0x02 });
    rig.cycle(|_, _, _| {});
    rig.cycle(|_, _, _| {});
    rig.buses[0].bus.corrupt_next(0x201, 1, Corruption::Length(1));
    let mut emcy = None;
    for _ in 0..3 {
        rig.cycle(|_, _, _| {});
        emcy = emcy.or(rig.buses[0].feedback.axes()[0].emcy);
    }
    assert_eq!(rig.buses[0].bus.corrupted(), 3);
    let h = rig.buses[0].master.health(rig.now_us);
    let n2 = h.nodes[1].unwrap();
    assert_eq!(n2.malformed_pdos, 2);
    assert_eq!(h.nodes[0].unwrap().malformed_pdos, 0);
    let e = emcy.expect("EMCY from node 1");
    assert_eq!(e.code, 0x8210);
    assert_eq!(e.name(), "PDO not processed due to length error");
    // Nothing was disabled by the damage.
    assert!(h.ok(), "{h}");
    assert!(rig.buses[0].feedback.axes().iter().all(|a| a.state == Some(DriveState::OperationEnabled)));
}

#[test]
fn a_drive_fault_is_reported_and_a_fault_reset_brings_it_back() {
    let mut rig = booted();
    rig.buses[2].rack.drive_mut(13).unwrap().inject_fault(0x2310, [0xAA, 0, 0, 0, 0x55]);
    let mut emcy = None;
    for _ in 0..3 {
        rig.cycle(|_, _, _| {});
        emcy = emcy.or(rig.buses[2].feedback.axes()[2].emcy);
    }
    let e = emcy.expect("EMCY decoded");
    assert_eq!((e.code, e.manufacturer), (0x2310, [0xAA, 0, 0, 0, 0x55]));
    assert_eq!(e.register & 0x03, 0x03, "generic + current bits of the error register");
    let h = rig.buses[2].master.health(rig.now_us);
    assert_eq!(h.faulted().iter().collect::<Vec<_>>(), vec![13]);
    assert!(h.to_string().contains("node 13 (Slave joint 3): FAULT (EMCY 2310 (continuous over-current)"), "{h}");
    // Without a reset it stays faulted; the master does not reset faults by itself.
    for _ in 0..50 {
        rig.cycle(|_, _, _| {});
    }
    assert_eq!(rig.buses[2].feedback.axes()[2].state, Some(DriveState::Fault));
    assert!(rig.buses[2].master.fault_reset(13));
    assert!(!rig.buses[2].master.fault_reset(99));
    // Out of the fault, the drive stays without power: the master brings back no drive that
    // left operation enabled on its own.
    let mut cleared = false;
    for _ in 0..30 {
        rig.cycle(|_, _, _| {});
        cleared |= rig.buses[2].feedback.axes()[2].emcy.is_some_and(|e| e.code == 0x0000);
    }
    assert_eq!(rig.buses[2].feedback.axes()[2].state, Some(DriveState::SwitchOnDisabled));
    rig.buses[2].master.enable();
    let mut back_after = None;
    for c in 1..=20 {
        rig.cycle(|_, _, _| {});
        let a = rig.buses[2].feedback.axes()[2];
        cleared |= a.emcy.is_some_and(|e| e.code == 0x0000);
        if a.state == Some(DriveState::OperationEnabled) && back_after.is_none() {
            back_after = Some(c);
        }
    }
    assert!(cleared, "EMCY 0000 (error reset) after the reset");
    // Told to enable: shutdown, switch on, enable operation, one cycle each, plus the
    // SYNC-to-feedback delay.
    assert!(back_after.is_some_and(|c| c <= 7), "{back_after:?}");
    assert!(rig.buses[2].master.health(rig.now_us).ok());
}

#[test]
fn quick_stop_brakes_every_axis_then_disable_and_re_enable() {
    let mut rig = booted();
    // Spin everything up.
    for _ in 0..300 {
        rig.cycle(|b, _, cmd| {
            for i in 0..3 {
                cmd.axes[i].torque = 0.05 * if b.is_multiple_of(2) { 1.0 } else { -1.0 };
            }
        });
    }
    let moving = rig
        .buses
        .iter()
        .flat_map(|b| b.rack.drives().iter().map(|d| rt_target::emulator::Axis::velocity(d.axis()).abs()))
        .fold(f64::MAX, f64::min);
    assert!(moving > 0.01, "{moving}");
    for b in &mut rig.buses {
        b.master.quick_stop();
    }
    for _ in 0..400 {
        // Commands still asking for torque are ignored during a quick stop.
        rig.cycle(|_, _, cmd| {
            for i in 0..3 {
                cmd.axes[i].torque = 1.0;
            }
        });
    }
    for b in &rig.buses {
        for a in b.feedback.axes() {
            // Option code 6: stays in quick stop active, holding.
            assert_eq!(a.state, Some(DriveState::QuickStopActive), "node {}", a.node_id);
            assert!(a.velocity.abs() < 1e-2, "node {} still at {}", a.node_id, a.velocity);
        }
        for d in b.rack.drives() {
            assert!(rt_target::emulator::Axis::velocity(d.axis()).abs() < 1e-3);
        }
    }
    for b in &mut rig.buses {
        b.master.disable();
    }
    rig.cycle(|_, _, _| {});
    rig.cycle(|_, _, _| {});
    assert!(rig.buses.iter().all(|b| b.feedback.axes().iter().all(|a| a.state == Some(DriveState::SwitchOnDisabled))));
    for b in &mut rig.buses {
        b.master.enable();
    }
    for _ in 0..6 {
        rig.cycle(|_, _, _| {});
    }
    assert!(rig.buses.iter().all(|b| b.master.health(rig.now_us).ok()));
}

#[test]
fn boot_fails_clearly_for_a_missing_node_and_a_wrong_drive() {
    // A node that never answers the NMT reset.
    let mut rig = SimRig::default_rig();
    rig.buses[1].bus.silence_node(5, true);
    rig.buses.swap(0, 1);
    let err = rig.boot().expect_err("node 5 missing");
    assert_eq!(
        err,
        BootError::NoBootUp({
            let mut s = rt_target::canopen::NodeSet::EMPTY;
            s.insert(5);
            s
        })
    );
    assert_eq!(err.to_string(), "no boot-up message from node(s) 5 after NMT reset");

    // A drive whose rated torque is not the one described.
    let mut desc = BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap();
    let emulated = desc.clone();
    desc.buses[0].nodes[1].rated_torque *= 2.0;
    let mut rig = SimRig::new(emulated.clone());
    rig.buses[0].master = CanopenMaster::new(&desc, 0).unwrap();
    match rig.boot() {
        Err(BootError::Unusable { node: 2, index: 0x6076, found, .. }) => {
            assert_eq!(f64::from(found), (emulated.buses[0].nodes[1].rated_torque * 1000.0).round())
        }
        other => panic!("{other:?}"),
    }
    // One 1 % off (a datasheet's rounding): boots.
    let mut desc = emulated.clone();
    desc.buses[0].nodes[1].rated_torque *= 1.01;
    let mut rig = SimRig::new(emulated.clone());
    rig.buses[0].master = CanopenMaster::new(&desc, 0).unwrap();
    rig.boot().expect("within the tolerance");

    // A CSP drive described with its torque in the target torque, which CSP ignores: refused
    // before anything touches a bus.
    let csp = include_str!("../data/bus-csp.json");
    let wrong = csp.replacen("\"torque_offset\"", "\"target_torque\"", 1);
    assert_ne!(wrong, csp, "the edit applies");
    let e = BusDescription::from_json(&wrong).unwrap_err().to_string();
    assert!(e.contains("TargetTorque is mapped, but CSP ignores the target torque (0x6071)"), "{e}");
}
