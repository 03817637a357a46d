//! The master's behaviour as a whole, pinned: every frame it sends and everything it reports
//! (feedback, health, boot progress) over boot, commands inside and outside the limits, NaN,
//! a quick stop, disable and re-enable, a drive fault with its EMCY, a fault reset and the
//! enable that brings the drive back, on the classic and the CSP rig. The fingerprints were taken from the master before it was split by
//! job, so a change to the frames on the wire or to what the master reports shows here.

use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::{InprocBus, InprocEndpoint};
use rt_target::bus::{BusError, BusStatus, CanBus, Frame};
use rt_target::canopen::{CanopenMaster, Commands, Feedback};
use rt_target::emulator::DriveRack;

/// FNV-1a, 64 bit: a fingerprint that any changed byte changes.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 = (self.0 ^ u64::from(x)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn text(&mut self, t: &str) {
        self.bytes(t.as_bytes());
        self.bytes(&[0xFF]);
    }
}

/// The master's endpoint, fingerprinting every frame it sends (id, kind, payload).
struct Recording {
    ep: InprocEndpoint,
    sent: Fnv,
    frames: u64,
}

impl CanBus for Recording {
    fn send(&mut self, f: &Frame) -> Result<(), BusError> {
        self.sent.bytes(&f.id().to_le_bytes());
        self.sent.bytes(&[u8::from(f.is_fd()), u8::from(f.is_brs()), f.len() as u8]);
        self.sent.bytes(f.data());
        self.frames += 1;
        self.ep.send(f)
    }
    fn recv(&mut self) -> Result<Option<Frame>, BusError> {
        self.ep.recv()
    }
    fn status(&self) -> BusStatus {
        self.ep.status()
    }
}

/// Runs the scenario on bus `b` of `json`: (frames sent, fingerprint of the frames, fingerprint
/// of the reports).
fn run(json: &str, b: usize) -> (u64, u64, u64) {
    let desc = BusDescription::from_json(json).unwrap();
    let bus = InprocBus::new(4096);
    let mut wire = Recording { ep: bus.endpoint(), sent: Fnv::new(), frames: 0 };
    let mut rack_ep = bus.endpoint();
    let mut rack = DriveRack::simulated(&desc.buses[b]).unwrap();
    let mut master = CanopenMaster::new(&desc, b).unwrap();
    let mut reports = Fnv::new();
    let cycle_us = desc.cycle_us();
    let mut now = 0;
    loop {
        rack.poll(&mut rack_ep, now);
        now += cycle_us;
        let progress = master.poll_boot(&mut wire, now).expect("boot");
        reports.text(&format!("{progress:?}"));
        if progress == rt_target::canopen::BootProgress::Ready {
            break;
        }
        assert!(now < 10_000_000, "boot ends");
    }
    let nodes: Vec<_> = desc.buses[b].nodes.clone();
    let mut feedback = Feedback::default();
    let mut commands = Commands::default();
    for c in 0..400u64 {
        master.read(&mut wire, now, &mut feedback);
        reports.text(&format!("{feedback:?}"));
        reports.text(&format!("{:?}", master.health(now)));
        for (i, n) in nodes.iter().enumerate() {
            let l = n.limits;
            let s = (c as f64 * 0.05 + i as f64).sin();
            // Inside the limits, then beyond them, then not a number.
            let k = match c % 50 {
                0..=39 => 0.3,
                40..=47 => 3.0,
                _ => f64::NAN,
            };
            commands.axes[i].torque = k * l.torque_max * s;
            let mid = 0.5 * (l.position_min + l.position_max);
            commands.axes[i].position = mid + k * 0.5 * (l.position_max - l.position_min) * s;
        }
        match c {
            100 => master.quick_stop(),
            150 => master.disable(),
            170 => master.enable(),
            250 => rack.drives_mut()[0].inject_fault(0x4310, [1, 2, 3, 4, 5]),
            280 => {
                assert!(master.health(now).faulted().contains(nodes[0].node_id), "the injected fault is seen");
                assert!(master.fault_reset(nodes[0].node_id));
            }
            // Out of the fault the drive stays disabled until told to enable again.
            320 => {
                let h = master.health(now);
                assert!(!h.ok(), "not back by itself: {h}");
                master.enable();
            }
            _ => {}
        }
        master.write(&mut wire, &commands).expect("write");
        rack.poll(&mut rack_ep, now);
        now += cycle_us;
    }
    assert!(master.health(now).ok(), "back after the fault reset: {}", master.health(now));
    (wire.frames, wire.sent.0, reports.0)
}

#[test]
fn classic_rig_frames_and_reports_unchanged() {
    let got = [run(rt_target::DEFAULT_BUS_JSON, 0), run(rt_target::DEFAULT_BUS_JSON, 2)];
    assert_eq!(got, EXPECTED_CLASSIC);
}

#[test]
fn csp_rig_frames_and_reports_unchanged() {
    let json = include_str!("../data/bus-csp.json");
    let got = [run(json, 0), run(json, 2)];
    assert_eq!(got, EXPECTED_CSP);
}

const EXPECTED_CLASSIC: [(u64, u64, u64); 2] =
    [(1782, 0xa8fc5395f2c599d7, 0x8f1a93d532e2922a), (1782, 0x4380da6ebf2411a, 0xe895aced573006ee)];
const EXPECTED_CSP: [(u64, u64, u64); 2] =
    [(1782, 0xa8fc5395f2c599d7, 0x8f1a93d532e2922a), (1342, 0x2215e4614845d4f9, 0xabbdbc149ae40478)];
