//! Bus-load numbers: the worst-case frame lengths against the literature and against a
//! bit-level model of a CAN frame (real CRC-15, real stuffing rule); the 70 % acceptance of
//! the shipped descriptions; three axes per 1 Mbit/s bus accepted, four refused.

use rt_target::bus::description::BusDescription;
use rt_target::bus::load::{bus_load, check_load, classic_frame_bits, fd_frame_bits};

/// CAN CRC-15 (x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1) over a bit sequence.
fn crc15(bits: &[u8]) -> u16 {
    let mut crc: u16 = 0;
    for &b in bits {
        let next = (b ^ (crc >> 14) as u8) & 1;
        crc = (crc << 1) & 0x7FFF;
        if next == 1 {
            crc ^= 0x4599;
        }
    }
    crc
}

fn push(bits: &mut Vec<u8>, value: u64, n: usize) {
    for i in (0..n).rev() {
        bits.push((value >> i & 1) as u8);
    }
}

/// Bits on the wire of a classic base-format data frame, stuffing done by the rule "after five
/// equal bits insert the complement, which counts in the next run", plus the 13 unstuffed bits.
fn wire_bits(id: u16, data: &[u8]) -> usize {
    let mut bits = vec![0u8]; // SOF
    push(&mut bits, u64::from(id), 11);
    push(&mut bits, 0, 3); // RTR, IDE, r0
    push(&mut bits, data.len() as u64, 4);
    for &b in data {
        push(&mut bits, u64::from(b), 8);
    }
    let crc = crc15(&bits);
    push(&mut bits, u64::from(crc), 15);
    let (mut stuffed, mut run, mut last) = (0, 0, 2u8);
    for &b in &bits {
        if b == last {
            run += 1;
        } else {
            (last, run) = (b, 1);
        }
        if run == 5 {
            stuffed += 1;
            (last, run) = (1 - b, 1);
        }
    }
    bits.len() + stuffed + 1 + 2 + 7 + 3
}

#[test]
fn classic_worst_case_lengths_match_the_literature() {
    // Davis et al. 2007: 135 bits for 8 bytes with an 11-bit identifier, 160 with 29 bits.
    assert_eq!(classic_frame_bits(8, false), 135);
    assert_eq!(classic_frame_bits(8, true), 160);
    assert_eq!(classic_frame_bits(0, false), 55);
}

#[test]
fn no_real_frame_exceeds_the_worst_case_bound_and_some_come_close() {
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let mut closest = [u32::MAX; 9];
    for _ in 0..20_000 {
        let n = (rnd() % 9) as usize;
        let id = (rnd() % 0x800) as u16;
        let data: Vec<u8> = (0..n).map(|_| rnd() as u8).collect();
        let bits = wire_bits(id, &data) as u32;
        let bound = classic_frame_bits(n, false);
        assert!(bits <= bound, "{id:03X} {data:02X?}: {bits} > {bound}");
        closest[n] = closest[n].min(bound - bits);
    }
    // A hill climb over identifier and data bits finds frames that stuff nearly as much as
    // the bound allows (the fixed-zero control bits and the CRC keep most lengths from
    // reaching it exactly: the bound is safe, and within 10 bits of the longest frames found).
    for n in 0..=8 {
        let (mut id, mut data): (u16, Vec<u8>) = (0, vec![0x0F; n]);
        let mut best = wire_bits(id, &data);
        for _ in 0..4000 {
            let bit = (rnd() % (11 + 8 * n as u64)) as usize;
            let (mut id2, mut data2) = (id, data.clone());
            if bit < 11 {
                id2 ^= 1 << bit;
            } else {
                data2[(bit - 11) / 8] ^= 1 << ((bit - 11) % 8);
            }
            let b = wire_bits(id2, &data2);
            if b >= best {
                (id, data, best) = (id2, data2, b);
            }
        }
        assert!(best as u32 <= classic_frame_bits(n, false));
        closest[n] = closest[n].min(classic_frame_bits(n, false) - best as u32);
    }
    eprintln!("bound - longest frame found, per payload length: {closest:?}");
    assert!(closest.iter().all(|&c| c <= 10), "{closest:?}");
}

#[test]
fn fd_frame_bits_follow_the_iso_fields() {
    // Nominal phase: SOF, 11-bit id, RRS, IDE, FDF, res, BRS = 17 bits, at most 4 stuff bits;
    // CRC delimiter, ACK slot and delimiter, EOF 7, intermission 3.
    let nominal = 17 + (17 - 1) / 4 + 1 + 2 + 7 + 3;
    for n in [0usize, 4, 8, 12, 16, 20, 32, 64] {
        let crc = if n <= 16 { 17 } else { 21 };
        // Fixed stuff bits: one before the stuff count, then one after every 4 bits of
        // stuff count + CRC.
        let fixed = 1 + (4 + crc - 1) / 4;
        let dynamic = (22 + 8 * n - 1) / 4 - (17 - 1) / 4;
        let data = 1 + 4 + 8 * n + dynamic + 4 + crc + fixed;
        assert_eq!(fd_frame_bits(n), Some((nominal as u32, data as u32)), "n = {n}");
    }
    // 10 bytes travel as 12.
    assert_eq!(fd_frame_bits(10), fd_frame_bits(12));
    assert_eq!(fd_frame_bits(65), None);
    // Without bit-rate switch an FD frame is longer than the classic one (longer CRC, more
    // control bits); with it, it is shorter.
    let (nom, data) = fd_frame_bits(8).unwrap();
    assert!(nom + data > classic_frame_bits(8, false));
    assert!(f64::from(nom) / 1e6 + f64::from(data) / 5e6 < f64::from(classic_frame_bits(8, false)) / 1e6);
}

fn default_desc() -> BusDescription {
    BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap()
}

#[test]
fn the_shipped_descriptions_are_accepted_at_1khz() {
    let classic = default_desc();
    let loads = check_load(&classic).expect("default rig under the limit");
    assert_eq!(loads.len(), 4);
    // Per bus: SYNC 55 + 3 x (RPDO 4 bytes 95 + TPDO 6 bytes 115) + 3 heartbeats of 65 bits
    // every 50 ms + the master's every 10 ms, in bits per 1 ms at 1 Mbit/s.
    let expected = (55.0 + 3.0 * (95.0 + 115.0) + 3.0 * 65.0 / 50.0 + 65.0 / 10.0) / 1000.0;
    for l in &loads {
        assert!((l.load - expected).abs() < 1e-9, "{l}");
    }
    // The CSP rig: the master's two buses as above; the slave's three, two axes each with an
    // 8-byte RPDO and an 8-byte TPDO (135 bits each).
    let csp = BusDescription::from_json(include_str!("../data/bus-csp.json")).unwrap();
    let loads = check_load(&csp).expect("CSP rig under the limit");
    let slave = (55.0 + 2.0 * (135.0 + 135.0) + 2.0 * 65.0 / 50.0 + 65.0 / 10.0) / 1000.0;
    assert_eq!(loads.len(), 5);
    for l in &loads[2..] {
        assert!((l.load - slave).abs() < 1e-9, "{l}");
    }
}

#[test]
fn a_classic_1mbit_bus_carries_three_axes_at_1khz_not_four() {
    let mut d = default_desc();
    d.buses.truncate(1);
    let three = bus_load(&d, 0);
    assert_eq!((three.rpdo_frames, three.tpdo_frames), (3, 3));
    assert!(three.load < 0.70, "{three}");
    assert!(check_load(&d).is_ok());
    // A fourth axis (one more RPDO and TPDO, one more heartbeat).
    let mut fourth = d.buses[0].nodes[2].clone();
    fourth.node_id = 4;
    fourth.joint = 4;
    d.buses[0].nodes.push(fourth);
    let err = check_load(&d).expect_err("four axes refused");
    let four = &err.loads[0];
    assert!((four.load - (55.0 + 4.0 * 210.0 + 4.0 * 65.0 / 50.0 + 65.0 / 10.0) / 1000.0).abs() < 1e-9);
    let text = err.to_string();
    assert!(text.contains("OVER") && text.contains("90.7 %") && text.contains("4 RPDO + 4 TPDO"), "{text}");
    // The master refuses it too.
    assert!(rt_target::canopen::CanopenMaster::new(&d, 0).is_err());
}

#[test]
fn a_can_fd_bus_is_refused_with_the_reason() {
    // No standard device follows a CiA 301 configuration over FD (CiA 1301 has USDO instead).
    let json = rt_target::DEFAULT_BUS_JSON.replacen(
        "\"bitrate\": 1000000,",
        "\"bitrate\": 1000000, \"fd\": {\"data_bitrate\": 8000000},",
        1,
    );
    assert_ne!(json, rt_target::DEFAULT_BUS_JSON, "the edit applies");
    let e = BusDescription::from_json(&json).unwrap_err().to_string();
    assert!(e.contains("CAN FD is not offered") && e.contains("CiA 1301") && e.contains("USDO"), "{e}");
}
