//! The emulated drive's SDO server: access rights, sizes and the CiA 301 PDO mapping procedure,
//! exercised over the bus with the SDO client.

use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::InprocBus;
use rt_target::bus::CanBus;
use rt_target::canopen::sdo::{AbortCode, SdoClient, SdoError, SdoRequest, SdoResponse};
use rt_target::emulator::DriveRack;

fn transfer(request: SdoRequest) -> Vec<Result<SdoResponse, SdoError>> {
    transfers(&[request])
}

fn transfers(requests: &[SdoRequest]) -> Vec<Result<SdoResponse, SdoError>> {
    let desc = BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap();
    let mut rack = DriveRack::simulated(&desc.buses[0]).unwrap();
    let bus = InprocBus::new(256);
    let (mut client_ep, mut drive_ep) = (bus.endpoint(), bus.endpoint());
    rack.poll(&mut drive_ep, 0); // boot-up
    let mut client = SdoClient::new(1, 10_000);
    let mut out = Vec::new();
    for &r in requests {
        client.start(&mut client_ep, r, 0).unwrap();
        rack.poll(&mut drive_ep, 0);
        let mut outcome = None;
        while let Some(f) = client_ep.recv().unwrap() {
            outcome = outcome.or(client.on_frame(&f));
        }
        out.push(outcome.expect("an answer"));
    }
    out
}

fn abort(code: AbortCode) -> Result<SdoResponse, SdoError> {
    Err(SdoError::Abort(code))
}

#[test]
fn reads_and_access_rights() {
    assert_eq!(
        transfer(SdoRequest::Upload { index: 0x1000, sub: 0 })[0],
        Ok(SdoResponse::Uploaded { index: 0x1000, sub: 0, value: 0x0002_0192, len: 4 })
    );
    assert_eq!(transfer(SdoRequest::Upload { index: 0x2000, sub: 0 })[0], abort(AbortCode::NO_OBJECT));
    assert_eq!(transfer(SdoRequest::Upload { index: 0x6041, sub: 1 })[0], abort(AbortCode::NO_SUB));
    assert_eq!(
        transfer(SdoRequest::Download { index: 0x6041, sub: 0, value: 0, len: 2 })[0],
        abort(AbortCode::READ_ONLY)
    );
    // 0x1017 is UNSIGNED16: a 4-byte write is a length mismatch.
    assert_eq!(
        transfer(SdoRequest::Download { index: 0x1017, sub: 0, value: 50, len: 4 })[0],
        abort(AbortCode::LENGTH)
    );
    // Mode 3 (profile velocity) is not emulated.
    assert_eq!(
        transfer(SdoRequest::Download { index: 0x6060, sub: 0, value: 3, len: 1 })[0],
        abort(AbortCode::INVALID_VALUE)
    );
}

#[test]
fn pdo_mapping_follows_the_cia301_procedure() {
    let d = |index, sub, value, len| SdoRequest::Download { index, sub, value, len };
    let r = transfers(&[
        d(0x1A00, 1, 0x6064_0020, 4), // mapping disabled (sub 0 = 0) at power-on: allowed
        d(0x1A00, 0, 1, 1),           // enable mapping with one entry
        d(0x1A00, 2, 0x6041_0010, 4), // change while enabled: refused
        d(0x1800, 1, 0x4000_0181, 4), // make the PDO valid (bit 30: no RTR)
        d(0x1A00, 0, 0, 1),           // mapping change while valid: refused
        d(0x1A01, 1, 0x6040_0010, 4), // controlword in a TPDO...
        d(0x1A01, 0, 1, 1),           // ...cannot be mapped
        d(0x1601, 1, 0x6064_0020, 4),
        d(0x1601, 2, 0x606C_0020, 4),
        d(0x1601, 3, 0x6041_0010, 4),
        d(0x1A02, 1, 0x6064_0020, 4),
        d(0x1A02, 2, 0x606C_0020, 4),
        d(0x1A02, 3, 0x6041_0010, 4),
        d(0x1A02, 0, 3, 1), // 10 bytes on a classic bus: too long
    ]);
    assert!(r[0].is_ok() && r[1].is_ok() && r[3].is_ok() && r[5].is_ok());
    assert_eq!(r[2], abort(AbortCode::DEVICE_STATE));
    assert_eq!(r[4], abort(AbortCode::DEVICE_STATE));
    assert_eq!(r[6], abort(AbortCode::NOT_MAPPABLE));
    assert_eq!(r[13], abort(AbortCode::PDO_TOO_LONG));
}

#[test]
fn a_tpdo_cob_id_must_say_no_rtr_and_an_rpdo_s_bit_30_is_reserved() {
    let d = |index, sub, value, len| SdoRequest::Download { index, sub, value, len };
    // CiA 301: TPDO COB-ID bit 30 = 1 "no RTR allowed", which a drive without remote frames
    // requires; an RPDO's bit 30 is reserved (either value).
    let r = transfers(&[
        d(0x1A00, 1, 0x6064_0020, 4),
        d(0x1A00, 0, 1, 1),
        d(0x1800, 1, 0x0000_0181, 4), // RTR allowed: refused
        d(0x1800, 1, 0x4000_0181, 4),
        d(0x1600, 1, 0x6040_0010, 4),
        d(0x1600, 0, 1, 1),
        d(0x1400, 1, 0x0000_0201, 4),
        d(0x1400, 1, 0x8000_0201, 4),
        d(0x1400, 1, 0x4000_0201, 4),
        d(0x1800, 1, 0x6000_0181, 4), // an extended (29-bit) id: refused
    ]);
    assert!(r[0].is_ok() && r[1].is_ok() && r[3].is_ok() && r[4].is_ok() && r[5].is_ok(), "{r:?}");
    assert_eq!(r[2], abort(AbortCode::INVALID_VALUE));
    assert!(r[6].is_ok() && r[7].is_ok() && r[8].is_ok(), "{r:?}");
    assert_eq!(r[9], abort(AbortCode::INVALID_VALUE));
}
