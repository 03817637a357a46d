//! The slave's wrist force/torque sensor as the master reads it: a CANopen node with no RPDO
//! that sends its wrench as two synchronous TPDOs on every SYNC, the way small 6-axis CAN
//! sensors do.
//!
//! | PDO | COB-ID | bytes | content |
//! | --- | --- | --- | --- |
//! | TPDO1 | 0x180 + node | 7 | Fx, Fy, Fz (i16 counts, 0x7130:1-3), force status (u8, 0x6150:1) |
//! | TPDO2 | 0x280 + node | 7 | Mx, My, Mz (i16 counts, 0x7130:4-6), moment status (u8, 0x6150:2) |
//!
//! Status bit 0 ([`SATURATED`]): an axis of that group is at its range, so the reading is
//! clipped. The scale is in the manufacturer object 0x2100 (sub 1 counts per N, sub 2 counts
//! per N·m, u32, read-only); the device type (0x1000) names profile 404 (CiA 404, measuring
//! devices). Forces and moments are in the sensor frame, the moments about its origin.
//!
//! The layout, the objects and the scale are this rig's assumption, not a vendor's manual:
//! the numbers of the plant model's sensor (`ft_sensor` in
//! `plant-fmus/data/chula3_dynamics.json`, an ATI Mini45: 1/16 N and 1/752 N·m per count,
//! ±145 N, ±5 N·m) fit i16 counts with room to spare (±2320 and ±3760 counts).
//!
//! The master configures the sensor as it does the drives (the CiA 301 part of
//! [`crate::canopen::configure`]: SYNC, cycle period, the two TPDOs mapped and made
//! synchronous, every RPDO invalid, the heartbeat). The profile adds the identity check and
//! the scale: checked against the bus description when it gives one, else read and used. A
//! reading is complete when both TPDOs of one SYNC came ([`WrenchReading::complete`]).

use super::{CommandCounters, DriveFeedback, DriveProfile, Intent, ObjectValues, ProfileSteps};
use crate::bus::description::FtSensorConfig;
use crate::canopen::cia402::DriveState;
use crate::canopen::configure::Step;
use crate::canopen::master::AxisCommand;
use crate::canopen::od::{self, PdoObject};
use crate::canopen::pdo::PdoLayout;

/// The CiA 404 device profile number, the low 16 bits of the sensor's device type (0x1000).
pub const DEVICE_PROFILE: u32 = 404;

/// Status bit: an axis of the group is at its range (the reading is clipped).
pub const SATURATED: u8 = 0x01;

/// The objects of TPDO1 (forces) and TPDO2 (moments), in order.
pub const TPDOS: [&[PdoObject]; 2] = [
    &[PdoObject::ForceX, PdoObject::ForceY, PdoObject::ForceZ, PdoObject::ForceStatus],
    &[PdoObject::MomentX, PdoObject::MomentY, PdoObject::MomentZ, PdoObject::MomentStatus],
];

/// The sub-indices of 0x2100 holding counts per N and per N·m.
const SCALE_SUBS: [u8; 2] = [1, 2];

/// The sensor's reading in SI.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WrenchReading {
    /// `[Fx, Fy, Fz, Mx, My, Mz]`, sensor frame, N and N·m.
    pub wrench: [f64; 6],
    /// Some axis is at its range: the reading is clipped.
    pub saturated: bool,
    /// Forces and moments came from the same SYNC.
    pub complete: bool,
}

/// The sensor: its scale and what its TPDOs last said.
pub struct FtSensorProfile {
    /// Counts per N and per N·m: the description's, or read at boot.
    counts_per_unit: [Option<u32>; 2],
    /// Whether the description gave them (then checked, not read).
    given: [bool; 2],
    counts: [i16; 6],
    status: [u8; 2],
    /// The master's SYNC count when each group last came.
    received: [Option<u64>; 2],
}

impl FtSensorProfile {
    /// The sensor of `s`.
    pub fn new(s: &FtSensorConfig) -> FtSensorProfile {
        let scale = [s.counts_per_newton, s.counts_per_newton_metre];
        FtSensorProfile {
            counts_per_unit: scale,
            given: scale.map(|c| c.is_some()),
            counts: [0; 6],
            status: [0; 2],
            received: [None; 2],
        }
    }
}

impl DriveProfile for FtSensorProfile {
    fn required_objects(&self) -> (&'static [PdoObject], &'static [PdoObject]) {
        // Its layout is fixed here, not in the description: nothing to check there.
        (&[], &[])
    }

    fn configuration(&mut self, _bus: &super::BusContext) -> ProfileSteps {
        let mut identity = vec![Step::Check {
            index: od::DEVICE_TYPE,
            sub: 0,
            mask: 0xFFFF,
            expect: DEVICE_PROFILE,
            what: "device profile",
        }];
        let whats = ["counts per N", "counts per N·m"];
        for g in 0..2 {
            let (index, sub, what) = (od::FT_SCALE, SCALE_SUBS[g], whats[g]);
            identity.push(match self.counts_per_unit[g].filter(|_| self.given[g]) {
                Some(expect) => Step::Check { index, sub, mask: u32::MAX, expect, what },
                None => Step::Read { index, sub, what },
            });
        }
        ProfileSteps { identity, parameters: Vec::new(), verification: Vec::new() }
    }

    fn on_upload(&mut self, index: u16, sub: u8, value: u32) -> bool {
        match SCALE_SUBS.iter().position(|&s| s == sub) {
            Some(g) if index == od::FT_SCALE && value > 0 && !self.given[g] => {
                self.counts_per_unit[g] = Some(value);
                true
            }
            _ => false,
        }
    }

    fn reset(&mut self) {
        self.received = [None; 2];
        self.status = [0; 2];
    }

    fn receive_tpdo(&mut self, layout: &PdoLayout, data: &[u8], cycle: u64) -> bool {
        let Some(group) = TPDOS.iter().position(|objs| *objs == layout.objects()) else { return false };
        let (counts, status) = (&mut self.counts, &mut self.status);
        layout.unpack(data, |o, v| match PdoObject::WRENCH.iter().position(|&w| w == o) {
            Some(axis) => counts[axis] = v as i16,
            None => status[group] = v as u8,
        });
        self.received[group] = Some(cycle);
        true
    }

    fn feedback(&self, _cycle_s: f64) -> DriveFeedback {
        DriveFeedback { position: 0.0, velocity: 0.0, torque: 0.0, statusword: 0, state: self.state() }
    }

    fn state(&self) -> Option<DriveState> {
        // No power stage: the sensor is "operation enabled" once it streams.
        self.received.iter().any(Option::is_some).then_some(DriveState::OperationEnabled)
    }

    fn command(&mut self, _intent: Intent, _command: &AxisCommand, _counters: &mut CommandCounters) -> ObjectValues {
        ObjectValues::default()
    }

    fn request_fault_reset(&mut self) {}

    fn wrench(&self) -> Option<WrenchReading> {
        let [per_n, per_nm] = self.counts_per_unit;
        let per = [f64::from(per_n?), f64::from(per_nm?)];
        Some(WrenchReading {
            wrench: core::array::from_fn(|i| f64::from(self.counts[i]) / per[i / 3]),
            saturated: self.status.iter().any(|s| s & SATURATED != 0),
            complete: self.received[0].is_some() && self.received[0] == self.received[1],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensor(scale: Option<u32>) -> FtSensorConfig {
        FtSensorConfig {
            node_id: 20,
            counts_per_newton: scale,
            counts_per_newton_metre: scale.map(|s| s * 47),
            timeout_cycles: 3,
            heartbeat_ms: 50,
            heartbeat_timeout_ms: 125,
            sim: None,
        }
    }

    #[test]
    fn a_scale_the_description_gives_is_checked_and_one_it_does_not_is_read() {
        let given = FtSensorProfile::new(&sensor(Some(16))).configuration(&super::super::testing_context()).identity;
        assert!(matches!(given[1], Step::Check { index: 0x2100, sub: 1, expect: 16, .. }), "{:?}", given[1]);
        let mut p = FtSensorProfile::new(&sensor(None));
        let read = p.configuration(&super::super::testing_context()).identity;
        assert!(matches!(
            read[..],
            [Step::Check { expect: 404, .. }, Step::Read { sub: 1, .. }, Step::Read { sub: 2, .. }]
        ));
        assert!(p.wrench().is_none(), "no scale yet");
        assert!(!p.on_upload(0x2100, 1, 0), "a zero scale is refused");
        assert!(p.on_upload(0x2100, 1, 16) && p.on_upload(0x2100, 2, 752));
        assert!(p.wrench().is_some());
    }

    #[test]
    fn both_tpdos_of_one_sync_make_a_complete_reading_in_si() {
        let mut p = FtSensorProfile::new(&sensor(Some(16)));
        let layouts = TPDOS.map(|o| PdoLayout::from_objects(o, 8).unwrap());
        let mut buf = [0u8; 7];
        layouts[0].pack(&mut buf, |o| match o {
            PdoObject::ForceX => -160,
            PdoObject::ForceZ => 32,
            _ => 0,
        });
        assert!(p.receive_tpdo(&layouts[0], &buf, 5));
        assert_eq!(p.state(), Some(DriveState::OperationEnabled));
        assert!(!p.wrench().unwrap().complete, "moments missing");
        layouts[1].pack(&mut buf, |o| if o == PdoObject::MomentStatus { i64::from(SATURATED) } else { 752 });
        assert!(p.receive_tpdo(&layouts[1], &buf, 5));
        let r = p.wrench().unwrap();
        assert!(r.complete && r.saturated);
        assert_eq!(r.wrench, [-10.0, 0.0, 2.0, 1.0, 1.0, 1.0]);
    }
}
