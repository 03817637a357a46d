//! Random CAN frames to every decoder of the CANopen layer, to the master while it boots and
//! runs, and to the emulated drives. Nothing may panic; what decodes must encode back to the
//! same frame (a second reading of the layouts: the encoder); the master's feedback stays finite
//! whatever arrives.

use proptest::collection::vec;
use proptest::prelude::*;

use fuzz_tests::run;
use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::{InprocBus, InprocEndpoint};
use rt_target::bus::{CanBus, Frame};
use rt_target::canopen::cob::Cob;
use rt_target::canopen::emcy::Emcy;
use rt_target::canopen::nmt;
use rt_target::canopen::pdo::PdoLayout;
use rt_target::canopen::sdo::{SdoRequest, SdoResponse};
use rt_target::canopen::{CanopenMaster, Commands, Feedback};
use rt_target::emulator::DriveRack;

const REGRESSIONS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/can_frames.txt");

/// A frame as a bus could deliver it: mostly on the identifiers the rig uses (NMT, SYNC, EMCY,
/// PDOs, SDOs, heartbeats of nodes 1..16), some anywhere; classic or FD lengths.
fn frame() -> impl Strategy<Value = Frame> {
    let cob = prop_oneof![
        Just(0x000u32),
        Just(0x080),
        Just(0x180),
        Just(0x200),
        Just(0x280),
        Just(0x300),
        Just(0x380),
        Just(0x480),
        Just(0x580),
        Just(0x600),
        Just(0x700)
    ];
    let id = prop_oneof![
        6 => (cob, 0u32..17).prop_map(|(c, n)| c + n),
        1 => 0u32..0x800,
        1 => 0u32..0x2000_0000,
    ];
    let data = prop_oneof![4 => vec(any::<u8>(), 0..=8), 1 => vec(any::<u8>(), 0..=64)];
    (id, any::<bool>(), any::<bool>(), any::<bool>(), data).prop_filter_map(
        "a frame the bus can carry",
        |(id, ext, fd, brs, data)| {
            Frame::from_parts(id, ext && id > 0x7FF, fd, brs && fd, &data)
                .or_else(|| Frame::from_parts(id & 0x7FF, false, false, false, &data[..data.len().min(8)]))
        },
    )
}

#[test]
fn decoders_never_panic_and_what_decodes_encodes_back() {
    run(
        "can_frames decoders",
        8.0,
        REGRESSIONS,
        (frame(), 1u8..=127, vec(any::<u32>(), 0..9), vec(any::<u8>(), 0..65)),
        |(f, node, mapping, bytes)| {
            let _ = Cob::classify(f.id());
            if let Ok(r) = SdoRequest::decode(&f) {
                let again = SdoRequest::decode(&r.frame(node));
                if again != Ok(r) {
                    return Err(format!("SDO request {r:?} re-encodes to {again:?}"));
                }
            }
            if let Ok(r) = SdoResponse::decode(&f) {
                let again = SdoResponse::decode(&r.frame(node));
                if again != Ok(r) {
                    return Err(format!("SDO response {r:?} re-encodes to {again:?}"));
                }
            }
            if let Some(e) = Emcy::decode(&f) {
                if Emcy::decode(&e.frame(node)) != Some(e) {
                    return Err(format!("EMCY {e:?} does not re-encode"));
                }
            }
            if let Some(s) = nmt::decode_heartbeat(&f) {
                if nmt::decode_heartbeat(&nmt::heartbeat_frame(node, s)) != Some(s) {
                    return Err(format!("heartbeat {s:?} does not re-encode"));
                }
            }
            if let Some(c) = nmt::decode_nmt(&f, node) {
                if nmt::decode_nmt(&nmt::nmt_frame(c, node), node) != Some(c) {
                    return Err(format!("NMT {c:?} does not re-encode"));
                }
            }
            for max in [8, 64] {
                if let Ok(layout) = PdoLayout::from_mapping(&mapping, max) {
                    if layout.len() > max {
                        return Err(format!("a {}-byte layout accepted for a {max}-byte PDO", layout.len()));
                    }
                    let _ = layout.unpack(&bytes, |_, _| {});
                    let _ = layout.unpack(f.data(), |_, _| {});
                }
            }
            Ok(())
        },
    );
}

struct Bus {
    bus: InprocBus,
    master_ep: InprocEndpoint,
    rack_ep: InprocEndpoint,
    noise_ep: InprocEndpoint,
    master: CanopenMaster,
    rack: DriveRack<rt_target::emulator::InertiaAxis>,
}

fn bus_of(desc: &BusDescription, b: usize) -> Bus {
    let bus = InprocBus::new(1024);
    Bus {
        master_ep: bus.endpoint(),
        rack_ep: bus.endpoint(),
        noise_ep: bus.endpoint(),
        bus,
        master: CanopenMaster::new(desc, b).expect("shipped description"),
        rack: DriveRack::simulated(&desc.buses[b]).expect("shipped description"),
    }
}

fn finite(fb: &Feedback) -> Result<(), String> {
    for a in fb.axes() {
        if !(a.position.is_finite() && a.velocity.is_finite() && a.torque.is_finite()) {
            return Err(format!("node {}: non-finite feedback {a:?}", a.node_id));
        }
    }
    Ok(())
}

#[test]
fn the_master_and_the_drives_take_any_frames_while_booting_and_running() {
    let descs: Vec<BusDescription> =
        [rt_target::DEFAULT_BUS_JSON, include_str!("../../../rt-target/data/bus-csp.json")]
            .iter()
            .map(|t| BusDescription::from_json(t).unwrap())
            .collect();
    // Noise per cycle: which cycles get frames, and the frames.
    let noise = vec((0u16..600, vec(frame(), 1..4)), 1..30);
    run("can_frames master+drives", 12.0, REGRESSIONS, (0usize..2, noise), |(d, noise)| {
        let desc = &descs[d];
        let mut b = bus_of(desc, 0);
        let cycle_us = desc.cycle_us();
        let mut now = 0u64;
        let mut cycle = 0u16;
        let inject = |ep: &mut InprocEndpoint, cycle: u16| {
            for (at, frames) in &noise {
                if *at == cycle {
                    for f in frames {
                        let _ = ep.send(f);
                    }
                }
            }
        };
        {
            let (rack, rack_ep, noise_ep) = (&mut b.rack, &mut b.rack_ep, &mut b.noise_ep);
            let booted = b.master.boot(&mut b.master_ep, || {
                inject(noise_ep, cycle);
                cycle = cycle.saturating_add(1);
                rack.poll(rack_ep, now);
                now += cycle_us;
                now
            });
            if booted.is_err() {
                return Ok(()); // refused with a reason: fine
            }
        }
        let mut fb = Feedback::default();
        let commands = Commands::default();
        for _ in 0..300 {
            inject(&mut b.noise_ep, cycle);
            cycle = cycle.saturating_add(1);
            b.master.read(&mut b.master_ep, now, &mut fb);
            finite(&fb)?;
            let _ = b.master.write(&mut b.master_ep, &commands);
            b.rack.poll(&mut b.rack_ep, now);
            // The noise endpoint's own queue is drained (it hears everything).
            while let Ok(Some(_)) = b.noise_ep.recv() {}
            now += cycle_us;
        }
        let _ = b.master.health(now);
        let _ = &b.bus;
        Ok(())
    });
}

/// `linux/can.h` flags in the identifier of a raw frame.
const CAN_EFF_FLAG: u32 = 0x8000_0000;
const CAN_RTR_FLAG: u32 = 0x4000_0000;
const CAN_ERR_FLAG: u32 = 0x2000_0000;

#[test]
fn raw_frames_from_the_kernel_decode_or_count_as_errors() {
    use rt_target::bus::socketcan::decode_raw;
    use rt_target::bus::BusStatus;
    let flags = prop_oneof![
        Just(0u32),
        Just(CAN_EFF_FLAG),
        Just(CAN_RTR_FLAG),
        Just(CAN_ERR_FLAG),
        any::<u32>().prop_map(|f| f & 0xE000_0000)
    ];
    let raw = (flags, any::<u32>(), any::<bool>(), any::<bool>(), vec(any::<u8>(), 0..=64));
    run("can_frames raw", 4.0, REGRESSIONS, vec(raw, 1..20), |frames| {
        let mut status = BusStatus::default();
        for (flags, bits, fd, brs, data) in frames {
            let can_id = flags | (bits & 0x1FFF_FFFF);
            let errors = status.error_frames;
            match decode_raw(&mut status, can_id, fd, brs, &data) {
                Some(f) => {
                    let want = if can_id & CAN_EFF_FLAG != 0 { can_id & 0x1FFF_FFFF } else { can_id & 0x7FF };
                    if can_id & (CAN_ERR_FLAG | CAN_RTR_FLAG) != 0 || f.id() != want || f.data() != &data[..] {
                        return Err(format!("raw {can_id:#x} {data:?} decoded as {f:?}"));
                    }
                }
                None if can_id & CAN_ERR_FLAG != 0 && status.error_frames != errors + 1 => {
                    return Err(format!("error frame {can_id:#x} not counted"));
                }
                None => {}
            }
        }
        Ok(())
    });
}

#[test]
fn error_frames_set_the_bus_state_as_linux_can_error_h_defines_it() {
    use rt_target::bus::socketcan::decode_raw;
    use rt_target::bus::BusStatus;
    // CAN_ERR_BUSOFF 0x40, CAN_ERR_RESTARTED 0x100, CAN_ERR_CRTL 0x04 with data[1]
    // CAN_ERR_CRTL_RX_PASSIVE 0x10 / CAN_ERR_CRTL_ACTIVE 0x40 / CAN_ERR_CRTL_RX_OVERFLOW 0x01,
    // CAN_ERR_CNT 0x200 with the counters in data[6] (tx) and data[7] (rx).
    let mut s = BusStatus::default();
    assert!(decode_raw(&mut s, CAN_ERR_FLAG | 0x40, false, false, &[0; 8]).is_none());
    assert!(s.bus_off);
    decode_raw(&mut s, CAN_ERR_FLAG | 0x100, false, false, &[0; 8]);
    assert!(!s.bus_off);
    decode_raw(&mut s, CAN_ERR_FLAG | 0x04, false, false, &[0, 0x10, 0, 0, 0, 0, 0, 0]);
    assert!(s.error_passive);
    decode_raw(&mut s, CAN_ERR_FLAG | 0x04 | 0x200, false, false, &[0, 0x41, 0, 0, 0, 0, 97, 128]);
    assert!(!s.error_passive);
    assert_eq!((s.rx_lost, s.tx_error_counter, s.rx_error_counter, s.error_frames), (1, 97, 128, 4));
    // A remote frame is no data; a 9-byte classic frame is carried by no bus.
    assert!(decode_raw(&mut s, CAN_RTR_FLAG | 0x181, false, false, &[]).is_none());
    assert!(decode_raw(&mut s, 0x181, false, false, &[0; 9]).is_none());
    assert_eq!(s.error_frames, 5);
    assert_eq!(
        decode_raw(&mut s, CAN_EFF_FLAG | 0x1234_5678, false, false, &[1, 2]).map(|f| f.id()),
        Some(0x1234_5678)
    );
}
