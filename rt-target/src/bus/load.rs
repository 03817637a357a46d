//! Worst-case bus load of a description at its cycle rate.
//!
//! # Classic CAN (ISO 11898-1, CAN 2.0A, 11-bit identifier)
//!
//! A data frame with `n` payload bytes has `34 + 8n` bits that bit stuffing applies to (SOF 1,
//! identifier 11, RTR 1, IDE 1, r0 1, DLC 4, data 8n, CRC 15) and 13 that it does not (CRC
//! delimiter 1, ACK slot and delimiter 2, EOF 7, plus the 3-bit intermission that separates
//! frames on a busy bus). A stuff bit follows every 5 equal bits; it counts itself in the next
//! run, so in the worst case one more comes every 4 bits after the first 5, which gives at most
//! `floor((34 + 8n - 1) / 4)` stuff bits. Hence
//!
//! `bits(n) = 8n + 47 + floor((34 + 8n - 1) / 4)`        (8 bytes: 135 bits)
//!
//! (Davis, Burns, Bril, Lukkien, "Controller Area Network schedulability analysis", 2007). The
//! frame overhead without the intermission is 44 bits; 47 includes it, as every frame on a
//! loaded bus pays it. With a 29-bit identifier: `8n + 67 + floor((54 + 8n - 1) / 4)`.
//!
//! # CAN FD (ISO 11898-1:2015, base format)
//!
//! Arbitration phase, at the nominal rate: SOF 1, identifier 11, RRS 1, IDE 1, FDF 1, res 1,
//! BRS 1 = 17 stuffable bits with at most `floor((17 - 1) / 4) = 4` stuff bits; and after the
//! data phase CRC delimiter 1, ACK 2, EOF 7, intermission 3. Nominal bits: `17 + 4 + 13 = 34`.
//!
//! Data phase, at the data rate: ESI 1, DLC 4, data 8n, then the dynamic stuff bits of the whole
//! stuffed region (`22 + 8n` bits, at most `floor((22 + 8n - 1) / 4)`) less the 4 counted in the
//! arbitration phase; then the CRC field, which has no dynamic stuffing but fixed stuff bits:
//! stuff count 4 + CRC 17 (n ≤ 16) or 21 (n > 16), with a fixed stuff bit before the stuff
//! count and after every 4 bits — 6 for CRC-17, 7 for CRC-21. Data bits:
//!
//! `5 + 8n + floor((21 + 8n) / 4) - 4 + 4 + {17 + 6 | 21 + 7}`
//!
//! and the frame lasts `34 / f_nominal + data_bits / f_data`. `n` is the padded FD length
//! (0..8, 12, 16, 20, 24, 32, 48, 64). The boundary stuff bit after BRS is charged to the slower
//! nominal phase, so this is an upper bound.
//!
//! # Per cycle
//!
//! One SYNC (classic, no counter), every RPDO and every TPDO of every node, the wrist sensor's
//! included (FD frames on an FD bus), and each node's heartbeat (classic, 1 byte) once per
//! heartbeat period, pro rata, the master's own heartbeat included on a bus with drives. SDO, NMT and EMCY are acyclic and not counted.

use super::description::{BusConfig, BusDescription};
use super::frame::fd_padded_len;

/// Worst-case length in bits of a classic data frame with `n` bytes, intermission included.
pub fn classic_frame_bits(n: usize, extended_id: bool) -> u32 {
    let n = n as u32;
    if extended_id {
        8 * n + 67 + (54 + 8 * n - 1) / 4
    } else {
        8 * n + 47 + (34 + 8 * n - 1) / 4
    }
}

/// Worst-case bits of a CAN FD base-format frame with `n` payload bytes (padded to a valid FD
/// length): `(nominal-rate bits, data-rate bits)`. `None` above 64 bytes.
pub fn fd_frame_bits(n: usize) -> Option<(u32, u32)> {
    let n = fd_padded_len(n)? as u32;
    let arbitration_stuff = (17 - 1) / 4;
    let nominal = 17 + arbitration_stuff + 13;
    let dynamic_stuff = (22 + 8 * n - 1) / 4 - arbitration_stuff;
    let crc = if n <= 16 { 17 + 6 } else { 21 + 7 };
    Some((nominal, 5 + 8 * n + dynamic_stuff + 4 + crc))
}

/// Worst-case duration in seconds of one frame of `n` bytes on `bus` (FD frames on an FD bus).
pub fn frame_time(bus: &BusConfig, n: usize, fd_frame: bool) -> f64 {
    match bus.fd {
        Some(fd) if fd_frame => {
            let (nom, data) = fd_frame_bits(n).expect("PDO sizes are validated");
            let data_rate = if bus.brs() { fd.data_bitrate } else { bus.bitrate };
            f64::from(nom) / f64::from(bus.bitrate) + f64::from(data) / f64::from(data_rate)
        }
        _ => f64::from(classic_frame_bits(n, false)) / f64::from(bus.bitrate),
    }
}

/// The load of one bus, with what it counted.
#[derive(Clone, Debug, PartialEq)]
pub struct BusLoad {
    /// Bus name.
    pub bus: String,
    /// Nominal bit rate, bit/s.
    pub bitrate: u32,
    /// Data bit rate for FD, bit/s.
    pub data_bitrate: Option<u32>,
    /// RPDO frames per cycle.
    pub rpdo_frames: usize,
    /// TPDO frames per cycle.
    pub tpdo_frames: usize,
    /// Heartbeat frames per second (all nodes).
    pub heartbeats_per_s: f64,
    /// Bus time per cycle of the SYNC, µs.
    pub sync_us: f64,
    /// Bus time per cycle of all PDOs, µs.
    pub pdo_us: f64,
    /// Bus time per cycle of the heartbeats (pro rata), µs.
    pub heartbeat_us: f64,
    /// Cycle period, µs.
    pub cycle_us: f64,
    /// Worst-case load, fraction of the cycle.
    pub load: f64,
}

impl core::fmt::Display for BusLoad {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "bus `{}` at {} kbit/s", self.bus, self.bitrate / 1000)?;
        if let Some(d) = self.data_bitrate {
            write!(f, " / {} kbit/s data", d / 1000)?;
        }
        write!(
            f,
            ": {:.1} % ({:.1} µs of {:.0} µs: SYNC {:.1} µs, {} RPDO + {} TPDO {:.1} µs, heartbeats {:.2}/s {:.2} µs)",
            100.0 * self.load,
            self.sync_us + self.pdo_us + self.heartbeat_us,
            self.cycle_us,
            self.sync_us,
            self.rpdo_frames,
            self.tpdo_frames,
            self.pdo_us,
            self.heartbeats_per_s,
            self.heartbeat_us
        )
    }
}

/// Worst-case load of bus `bus` of `desc`.
pub fn bus_load(desc: &BusDescription, bus: usize) -> BusLoad {
    let cycle = 1.0 / desc.cycle_hz;
    let bus = &desc.buses[bus];
    let fd = bus.is_fd();
    let bytes = |objs: &Vec<crate::canopen::od::PdoObject>| objs.iter().map(|o| usize::from(o.bits()) / 8).sum();
    let (mut rpdo, mut tpdo, mut pdo_s) = (0, 0, 0.0);
    // The master's heartbeat goes on the buses with drives, which watch it.
    let mut hb_per_s = if bus.nodes.is_empty() { 0.0 } else { 1000.0 / f64::from(desc.master.heartbeat_ms) };
    for node in &bus.nodes {
        for objs in &node.rpdo {
            rpdo += 1;
            pdo_s += frame_time(bus, bytes(objs), fd);
        }
        for objs in &node.tpdo {
            tpdo += 1;
            pdo_s += frame_time(bus, bytes(objs), fd);
        }
        hb_per_s += 1000.0 / f64::from(node.heartbeat_ms);
    }
    if let Some(s) = &bus.ft_sensor {
        for objs in crate::canopen::profile::ft_sensor::TPDOS {
            tpdo += 1;
            pdo_s += frame_time(bus, objs.iter().map(|o| usize::from(o.bits()) / 8).sum(), fd);
        }
        hb_per_s += 1000.0 / f64::from(s.heartbeat_ms);
    }
    let sync_s = frame_time(bus, 0, false);
    let hb_s = hb_per_s * cycle * frame_time(bus, 1, false);
    BusLoad {
        bus: bus.name.clone(),
        bitrate: bus.bitrate,
        data_bitrate: bus.fd.map(|f| f.data_bitrate),
        rpdo_frames: rpdo,
        tpdo_frames: tpdo,
        heartbeats_per_s: hb_per_s,
        sync_us: sync_s * 1e6,
        pdo_us: pdo_s * 1e6,
        heartbeat_us: hb_s * 1e6,
        cycle_us: cycle * 1e6,
        load: (sync_s + pdo_s + hb_s) / cycle,
    }
}

/// A description refused because some bus is above the limit; holds every bus's numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadError {
    /// The limit, fraction.
    pub limit: f64,
    /// All buses (the offenders and the rest).
    pub loads: Vec<BusLoad>,
}

impl core::fmt::Display for LoadError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "bus load above the {:.0} % limit:", 100.0 * self.limit)?;
        for l in &self.loads {
            let mark = if l.load > self.limit { "OVER" } else { "ok" };
            write!(f, "\n  [{mark}] {l}")?;
        }
        Ok(())
    }
}

impl std::error::Error for LoadError {}

/// The load of every bus, or the refusal when one is above `desc.load_limit`.
pub fn check_load(desc: &BusDescription) -> Result<Vec<BusLoad>, LoadError> {
    let loads: Vec<BusLoad> = (0..desc.buses.len()).map(|b| bus_load(desc, b)).collect();
    if loads.iter().any(|l| l.load > desc.load_limit) {
        return Err(LoadError { limit: desc.load_limit, loads });
    }
    Ok(loads)
}
