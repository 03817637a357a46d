//! The emulated wrist force/torque sensor: NMT slave, SDO server, heartbeat producer, and on
//! every SYNC the two TPDOs of [`crate::canopen::profile::ft_sensor`] (its layout and objects).
//!
//! What it measures is the wrench it is given ([`FtSensorEmulator::set_load`]: in the
//! virtual rig the slave plant's wrist wrench, payload and contact), plus an external load a
//! test may add ([`FtSensorEmulator::set_external`]), through the plant model's sensor
//! (`plant_fmus::models::ft_sensor`: low-pass, bias, noise, range, resolution; the numbers of
//! `ft_sensor` in `chula3_dynamics.json`, the bias replaced by the description's `sim.bias`
//! when given). Its scale objects hold the model's resolution as counts per N and per N·m.
//! A test may make it go silent ([`FtSensorEmulator::set_silent`]: no frame at all, as a cut
//! cable). Its communication objects (SYNC, cycle, heartbeat, PDO parameters) are the drive
//! emulator's [`Dictionary`]; nothing here allocates after construction.

use plant_fmus::models::ft_sensor::{FtSensor, FtSensorData};

use super::dictionary::Dictionary;
use super::heartbeat::Heartbeat;
use crate::bus::description::{BusConfig, FtSensorConfig};
use crate::bus::{CanBus, Frame};
use crate::canopen::cob::Cob;
use crate::canopen::nmt::{self, NmtCommand, NmtState};
use crate::canopen::od::{self, PdoObject};
use crate::canopen::pdo::MAX_PDOS;
use crate::canopen::profile::ft_sensor::{DEVICE_PROFILE, SATURATED};
use crate::canopen::sdo::{AbortCode, SdoRequest, SdoResponse};

/// Device type 0x1000: profile 404 (measuring devices).
pub const DEVICE_TYPE_FT: u32 = DEVICE_PROFILE;

/// An emulated wrist sensor.
pub struct FtSensorEmulator {
    node: u8,
    fd: bool,
    brs: bool,
    od: Dictionary,
    defaults: Dictionary,
    nmt: NmtState,
    heartbeat: Heartbeat,
    model: FtSensor,
    /// Counts per N and per N·m (0x2100:1, :2).
    counts_per_unit: [u32; 2],
    /// Counts at the range of each group.
    range_counts: [i32; 2],
    load: [f64; 6],
    external: [f64; 6],
    counts: [i16; 6],
    status: [u8; 2],
    silent: bool,
    sync_count: u32,
    /// When the last SYNC came.
    last_sync_us: Option<u64>,
    sent_failed: u64,
}

impl FtSensorEmulator {
    /// The sensor of `s` on `bus`, the plant model's sensor with the description's changes.
    pub fn new(s: &FtSensorConfig, bus: &BusConfig) -> FtSensorEmulator {
        let mut data: FtSensorData = plant_fmus::models::defaults::chula3().ft_sensor;
        if let Some(bias) = s.sim.and_then(|sim| sim.bias) {
            data.bias = bias;
        }
        let counts_per_unit = data.resolution.map(|r| (1.0 / r).round() as u32);
        let range_counts = [0, 1].map(|g| (data.range[g] * f64::from(counts_per_unit[g])).round() as i32);
        let od = Dictionary::new(s.node_id, 0, 0, if bus.is_fd() { 64 } else { 8 });
        FtSensorEmulator {
            node: s.node_id,
            fd: bus.is_fd(),
            brs: bus.brs(),
            defaults: od.clone(),
            od,
            nmt: NmtState::BootUp,
            heartbeat: Heartbeat::new(),
            model: FtSensor::new(data, u64::from(s.node_id)),
            counts_per_unit,
            range_counts,
            load: [0.0; 6],
            external: [0.0; 6],
            counts: [0; 6],
            status: [0; 2],
            silent: false,
            sync_count: 0,
            last_sync_us: None,
            sent_failed: 0,
        }
    }

    /// The sensor `bus` describes, if any; refused without `sim` parameters to emulate it.
    pub fn emulating(bus: &BusConfig) -> Result<Option<FtSensorEmulator>, String> {
        match &bus.ft_sensor {
            Some(s) if s.sim.is_none() => {
                Err(format!("bus `{}`, ft_sensor {}: no `sim` parameters to emulate it", bus.name, s.node_id))
            }
            Some(s) => Ok(Some(FtSensorEmulator::new(s, bus))),
            None => Ok(None),
        }
    }

    /// Node id.
    pub fn node(&self) -> u8 {
        self.node
    }
    /// NMT state.
    pub fn nmt_state(&self) -> NmtState {
        self.nmt
    }
    /// The model's data in force (range, resolution, bias...).
    pub fn data(&self) -> &FtSensorData {
        self.model.data()
    }
    /// The wrench the sensor's structure carries, sensor frame, N and N·m.
    pub fn set_load(&mut self, wrench: [f64; 6]) {
        self.load = wrench;
    }
    /// A wrench added to the load (a push on the tool), sensor frame.
    pub fn set_external(&mut self, wrench: [f64; 6]) {
        self.external = wrench;
    }
    /// Silent: it sends nothing and answers nothing until told otherwise.
    pub fn set_silent(&mut self, silent: bool) {
        self.silent = silent;
    }
    /// What its last TPDOs carried: counts `[Fx..Mz]` and the status of forces and moments.
    pub fn sent(&self) -> ([i16; 6], [u8; 2]) {
        (self.counts, self.status)
    }
    /// Counts per N and per N·m.
    pub fn counts_per_unit(&self) -> [u32; 2] {
        self.counts_per_unit
    }
    /// Frames the bus refused to send.
    pub fn send_failures(&self) -> u64 {
        self.sent_failed
    }

    fn send<B: CanBus + ?Sized>(&mut self, bus: &mut B, f: &Frame) {
        if !self.silent && bus.send(f).is_err() {
            self.sent_failed += 1;
        }
    }

    /// Time-driven duties: boot-up message, heartbeat.
    pub fn poll<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) {
        if let Some(f) = self.heartbeat.poll(self.node, &mut self.nmt, self.od.heartbeat_ms, now_us) {
            self.send(bus, &f);
        }
    }

    /// Handles one received frame.
    pub fn handle<B: CanBus + ?Sized>(&mut self, frame: &Frame, bus: &mut B, now_us: u64) {
        if self.silent {
            return;
        }
        if frame.id() == self.od.sync_cob_id & 0x7FF && frame.id() != 0 {
            if self.nmt == NmtState::Operational {
                // It samples on every SYNC: its filter steps by the time since the last one
                // (the master leaves 0x1006 at 0, so the period is measured, not told).
                let dt_us = self.last_sync_us.map_or(u64::from(self.od.cycle_period_us), |t| now_us.saturating_sub(t));
                self.last_sync_us = Some(now_us);
                self.on_sync(bus, dt_us as f64 * 1e-6);
            }
            return;
        }
        match Cob::classify(frame.id()) {
            Cob::Nmt => match nmt::decode_nmt(frame, self.node) {
                Some(NmtCommand::Start) if self.nmt != NmtState::BootUp => self.nmt = NmtState::Operational,
                Some(NmtCommand::Stop) => self.nmt = NmtState::Stopped,
                Some(NmtCommand::PreOperational) => self.nmt = NmtState::PreOperational,
                Some(NmtCommand::ResetNode | NmtCommand::ResetCommunication) => {
                    // Its application has nothing to keep: both resets restore the defaults.
                    self.od = self.defaults.clone();
                    self.nmt = NmtState::BootUp;
                    self.last_sync_us = None;
                    self.heartbeat.restart(now_us);
                }
                _ => {}
            },
            Cob::SdoRx(n) if n == self.node && self.nmt != NmtState::Stopped && !self.heartbeat.booting() => {
                let response = match SdoRequest::decode(frame) {
                    Ok(SdoRequest::Upload { index, sub }) => match self.read(index, sub) {
                        Ok((value, len)) => SdoResponse::Uploaded { index, sub, value, len },
                        Err(code) => SdoResponse::Abort { index, sub, code },
                    },
                    Ok(SdoRequest::Download { index, sub, value, len }) => match self.write(index, sub, value, len) {
                        Ok(()) => SdoResponse::Downloaded { index, sub },
                        Err(code) => SdoResponse::Abort { index, sub, code },
                    },
                    Err((index, sub, code)) => SdoResponse::Abort { index, sub, code },
                };
                self.send(bus, &response.frame(self.node));
            }
            _ => {}
        }
    }

    /// SDO upload: its own objects, else the communication area.
    fn read(&self, index: u16, sub: u8) -> Result<(u32, u8), AbortCode> {
        let channel = |n: u8| if (1..=n).contains(&sub) { Ok(usize::from(sub - 1)) } else { Err(AbortCode::NO_SUB) };
        match index {
            od::DEVICE_TYPE if sub == 0 => Ok((DEVICE_TYPE_FT, 4)),
            od::FT_SCALE if sub == 0 => Ok((2, 1)),
            od::FT_SCALE => Ok((self.counts_per_unit[channel(2)?], 4)),
            od::FT_VALUE if sub == 0 => Ok((6, 1)),
            od::FT_VALUE => Ok((self.counts[channel(6)?] as u16 as u32, 2)),
            od::FT_STATUS if sub == 0 => Ok((2, 1)),
            od::FT_STATUS => Ok((u32::from(self.status[channel(2)?]), 1)),
            0x1000..=0x1FFF => self.od.read(index, sub),
            _ => Err(AbortCode::NO_OBJECT),
        }
    }

    /// SDO download: its own objects are read-only, the communication area as a drive's.
    fn write(&mut self, index: u16, sub: u8, value: u32, len: u8) -> Result<(), AbortCode> {
        match index {
            od::DEVICE_TYPE | od::FT_SCALE | od::FT_VALUE | od::FT_STATUS => {
                self.read(index, sub)?;
                Err(AbortCode::READ_ONLY)
            }
            0x1000..=0x1FFF => self.od.write(index, sub, value, len),
            _ => Err(AbortCode::NO_OBJECT),
        }
    }

    fn on_sync<B: CanBus + ?Sized>(&mut self, bus: &mut B, dt: f64) {
        self.sync_count = self.sync_count.wrapping_add(1);
        let truth: [f64; 6] = core::array::from_fn(|i| self.load[i] + self.external[i]);
        let reading = self.model.sample(&truth, dt);
        for i in 0..6 {
            let c = (reading.wrench[i] * f64::from(self.counts_per_unit[i / 3])).round();
            self.counts[i] = c.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
        }
        for g in 0..2 {
            let clipped = self.counts[3 * g..3 * g + 3].iter().any(|&c| i32::from(c).abs() >= self.range_counts[g]);
            self.status[g] = if clipped { SATURATED } else { 0 };
        }
        for i in 0..MAX_PDOS {
            let p = self.od.tpdo[i];
            if !p.active() || !self.sync_count.is_multiple_of(u32::from(p.transmission)) {
                continue;
            }
            let mut buf = [0u8; 64];
            let n = p.layout.len();
            let (counts, status) = (&self.counts, &self.status);
            p.layout.pack(&mut buf[..n], |o| match o {
                PdoObject::ForceStatus => i64::from(status[0]),
                PdoObject::MomentStatus => i64::from(status[1]),
                _ => PdoObject::WRENCH.iter().position(|&w| w == o).map_or(0, |a| i64::from(counts[a])),
            });
            let id = (p.cob_id & 0x7FF) as u16;
            let f = if self.fd { Frame::fd(id, &buf[..n], self.brs) } else { Frame::classic(id, &buf[..n]) };
            self.send(bus, &f);
        }
    }
}
