//! Frame encodings against the byte layouts of CiA 301 (written out here from the spec, not
//! from the code), and SDO abort decoding.

use rt_target::bus::Frame;
use rt_target::canopen::emcy::{code_name, Emcy};
use rt_target::canopen::nmt::{self, NmtCommand, NmtState};
use rt_target::canopen::od::PdoObject;
use rt_target::canopen::pdo::PdoLayout;
use rt_target::canopen::sdo::{AbortCode, SdoClient, SdoError, SdoRequest, SdoResponse};

#[test]
fn nmt_frames_are_cob_0_with_command_and_node() {
    // CiA 301 §7.2.8.3.1: COB-ID 0, byte 0 command specifier, byte 1 node id (0 = all).
    let cases = [
        (NmtCommand::Start, 0x01),
        (NmtCommand::Stop, 0x02),
        (NmtCommand::PreOperational, 0x80),
        (NmtCommand::ResetNode, 0x81),
        (NmtCommand::ResetCommunication, 0x82),
    ];
    for (cmd, cs) in cases {
        let f = nmt::nmt_frame(cmd, 0x23);
        assert_eq!((f.id(), f.data()), (0x000, &[cs, 0x23][..]));
        assert_eq!(nmt::decode_nmt(&f, 0x23), Some(cmd));
        assert_eq!(nmt::decode_nmt(&f, 0x24), None, "addressed to another node");
        assert_eq!(nmt::decode_nmt(&nmt::nmt_frame(cmd, 0), 0x24), Some(cmd), "broadcast");
    }
}

#[test]
fn sync_and_heartbeat_layouts() {
    let s = nmt::sync_frame(0x80);
    assert_eq!((s.id(), s.len()), (0x080, 0));
    // Heartbeat: COB-ID 0x700 + node, one byte: 0 boot-up, 4 stopped, 5 operational, 127 pre-op.
    for (state, byte) in [
        (NmtState::BootUp, 0x00),
        (NmtState::Stopped, 0x04),
        (NmtState::Operational, 0x05),
        (NmtState::PreOperational, 0x7F),
    ] {
        let f = nmt::heartbeat_frame(0x0B, state);
        assert_eq!((f.id(), f.data()), (0x70B, &[byte][..]));
        assert_eq!(nmt::decode_heartbeat(&f), Some(state));
    }
    // Bit 7 is the node-guarding toggle bit and does not change the state.
    assert_eq!(nmt::decode_heartbeat(&Frame::classic(0x70B, &[0x85])), Some(NmtState::Operational));
    assert_eq!(nmt::decode_heartbeat(&Frame::classic(0x70B, &[0x33])), None);
}

#[test]
fn sdo_expedited_download_and_upload_layouts() {
    // CiA 301 §7.2.4.3.3: initiate download, ccs = 1 (bits 7-5 = 001), n = unused bytes (bits
    // 3-2), e = 1, s = 1; index little-endian, sub-index, data little-endian.
    let r = SdoRequest::Download { index: 0x1017, sub: 0, value: 0x0032, len: 2 };
    let f = r.frame(5);
    assert_eq!(f.id(), 0x605);
    assert_eq!(f.data(), &[0b0010_1011, 0x17, 0x10, 0x00, 0x32, 0x00, 0x00, 0x00]);
    let four = SdoRequest::Download { index: 0x1400, sub: 1, value: 0x8000_0205, len: 4 }.frame(5);
    assert_eq!(four.data(), &[0x23, 0x00, 0x14, 0x01, 0x05, 0x02, 0x00, 0x80]);
    let one = SdoRequest::Download { index: 0x6060, sub: 0, value: 10, len: 1 }.frame(5);
    assert_eq!(one.data()[0], 0x2F);
    // Upload initiate: ccs = 2.
    let up = SdoRequest::Upload { index: 0x6041, sub: 0 }.frame(5);
    assert_eq!(up.data(), &[0x40, 0x41, 0x60, 0, 0, 0, 0, 0]);
    // Responses: download confirm scs = 3 (0x60); expedited upload scs = 2 with n, e, s.
    let ok = SdoResponse::Downloaded { index: 0x1017, sub: 0 }.frame(5);
    assert_eq!((ok.id(), ok.data()), (0x585, &[0x60, 0x17, 0x10, 0, 0, 0, 0, 0][..]));
    let data = SdoResponse::Uploaded { index: 0x6041, sub: 0, value: 0x0237, len: 2 }.frame(5);
    assert_eq!(data.data(), &[0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0, 0]);
    // Round trips through the decoders.
    for r in [r, SdoRequest::Upload { index: 0x6041, sub: 0 }] {
        assert_eq!(SdoRequest::decode(&r.frame(5)), Ok(r));
    }
    assert_eq!(SdoResponse::decode(&data), Ok(SdoResponse::Uploaded { index: 0x6041, sub: 0, value: 0x0237, len: 2 }));
    // A segmented download initiate (e = 0) is refused with "command specifier not valid".
    let seg = Frame::classic(0x605, &[0x21, 0x00, 0x20, 0x00, 0x10, 0, 0, 0]);
    assert_eq!(SdoRequest::decode(&seg), Err((0x2000, 0, AbortCode(0x0504_0001))));
}

#[test]
fn sdo_abort_codes_decode_to_their_cia301_meaning() {
    // Abort transfer: cs = 0x80, bytes 4-7 the abort code, little-endian.
    let f = Frame::classic(0x585, &[0x80, 0x41, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06]);
    let r = SdoResponse::decode(&f).unwrap();
    assert_eq!(r, SdoResponse::Abort { index: 0x6041, sub: 0, code: AbortCode(0x0601_0002) });
    let table = [
        (0x0504_0000, "SDO protocol timed out"),
        (0x0601_0002, "attempt to write a read only object"),
        (0x0602_0000, "object does not exist in the object dictionary"),
        (0x0604_0041, "object cannot be mapped to the PDO"),
        (0x0604_0042, "the number and length of the objects to be mapped would exceed PDO length"),
        (0x0607_0010, "data type does not match, length of service parameter does not match"),
        (0x0609_0011, "sub-index does not exist"),
        (0x0609_0030, "invalid value for parameter"),
        (0x0800_0022, "data cannot be transferred or stored to the application because of the present device state"),
        (0x1234_5678, "unknown abort code"),
    ];
    for (code, text) in table {
        assert_eq!(AbortCode(code).name(), text);
    }
    assert!(AbortCode(0x0602_0000).to_string().starts_with("06020000"));
}

#[test]
fn sdo_client_completes_aborts_and_times_out() {
    use rt_target::bus::inproc::InprocBus;
    use rt_target::bus::CanBus;
    let bus = InprocBus::new(256);
    let (mut client_ep, mut server_ep) = (bus.endpoint(), bus.endpoint());
    let mut c = SdoClient::new(7, 100_000);
    c.start(&mut client_ep, SdoRequest::Upload { index: 0x6041, sub: 0 }, 0).unwrap();
    let sent = server_ep.recv().unwrap().unwrap();
    assert_eq!(sent.id(), 0x607);
    // A response of another node is not ours.
    assert_eq!(c.on_frame(&SdoResponse::Uploaded { index: 0x6041, sub: 0, value: 1, len: 2 }.frame(8)), None);
    let answer = SdoResponse::Uploaded { index: 0x6041, sub: 0, value: 0x27, len: 2 }.frame(7);
    assert_eq!(c.on_frame(&answer), Some(Ok(SdoResponse::Uploaded { index: 0x6041, sub: 0, value: 0x27, len: 2 })));
    assert!(!c.busy());
    // An abort.
    c.start(&mut client_ep, SdoRequest::Download { index: 0x6041, sub: 0, value: 1, len: 2 }, 0).unwrap();
    let abort = SdoResponse::Abort { index: 0x6041, sub: 0, code: AbortCode::READ_ONLY }.frame(7);
    assert_eq!(c.on_frame(&abort), Some(Err(SdoError::Abort(AbortCode(0x0601_0002)))));
    // A timeout, which also sends the abort "SDO protocol timed out" to the server.
    while server_ep.recv().unwrap().is_some() {}
    c.start(&mut client_ep, SdoRequest::Upload { index: 0x1000, sub: 0 }, 1_000).unwrap();
    assert_eq!(c.poll_timeout(&mut client_ep, 100_999), None);
    assert_eq!(c.poll_timeout(&mut client_ep, 101_000), Some(SdoError::Timeout));
    let _request = server_ep.recv().unwrap().unwrap();
    let abort = server_ep.recv().unwrap().unwrap();
    assert_eq!(abort.data(), &[0x80, 0x00, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05]);
}

#[test]
fn pdo_mapping_entries_and_payload_layout() {
    // Mapping entry: index (16 bit) | sub-index (8) | length in bits (8).
    assert_eq!(PdoObject::Controlword.mapping_entry(), 0x6040_0010);
    assert_eq!(PdoObject::TargetTorque.mapping_entry(), 0x6071_0010);
    assert_eq!(PdoObject::PositionActual.mapping_entry(), 0x6064_0020);
    assert_eq!(PdoObject::VelocityActual.mapping_entry(), 0x606C_0020);
    assert_eq!(PdoObject::ModesDisplay.mapping_entry(), 0x6061_0008);
    // Objects follow each other in mapping order, least significant byte first.
    let l = PdoLayout::from_objects(&[PdoObject::Statusword, PdoObject::PositionActual, PdoObject::TorqueActual], 8)
        .unwrap();
    assert_eq!(l.len(), 8);
    let mut buf = [0u8; 8];
    l.pack(&mut buf, |o| match o {
        PdoObject::Statusword => 0x1237,
        PdoObject::PositionActual => -2,
        PdoObject::TorqueActual => -300,
        _ => unreachable!(),
    });
    assert_eq!(buf, [0x37, 0x12, 0xFE, 0xFF, 0xFF, 0xFF, 0xD4, 0xFE]);
    let mut got = Vec::new();
    assert!(l.unpack(&buf, |o, v| got.push((o, v))));
    assert_eq!(
        got,
        vec![(PdoObject::Statusword, 0x1237), (PdoObject::PositionActual, -2), (PdoObject::TorqueActual, -300)]
    );
    // Too short: not processed (CiA 301).
    assert!(!l.unpack(&buf[..7], |_, _| panic!("must not be called")));
    // Too long for a classic PDO, and unknown objects.
    assert!(PdoLayout::from_objects(&[PdoObject::PositionActual, PdoObject::VelocityActual, PdoObject::Statusword], 8)
        .is_none());
    assert_eq!(PdoLayout::from_mapping(&[0x2000_0010], 8), Err(AbortCode(0x0604_0041)));
}

#[test]
fn emcy_layout_and_names() {
    // EMCY: COB-ID 0x80 + node; bytes 0-1 error code (LE), byte 2 error register, 3-7 vendor.
    let e = Emcy { code: 0x2310, register: 0x03, manufacturer: [1, 2, 3, 4, 5] };
    let f = e.frame(0x0C);
    assert_eq!((f.id(), f.data()), (0x08C, &[0x10, 0x23, 0x03, 1, 2, 3, 4, 5][..]));
    assert_eq!(Emcy::decode(&f), Some(e));
    assert_eq!(Emcy::decode(&Frame::classic(0x08C, &[0x10, 0x23])), None);
    for (code, name) in [
        (0x0000, "error reset or no error"),
        (0x2310, "continuous over-current"),
        (0x3210, "DC link over-voltage"),
        (0x4310, "excess temperature drive"),
        (0x8130, "life guard error or heartbeat error"),
        (0x8210, "PDO not processed due to length error"),
        (0x8611, "following error"),
        // Not listed exactly: the class.
        (0x2399, "current, device output side"),
        (0x5123, "device hardware"),
        (0xFF42, "device specific"),
    ] {
        assert_eq!(code_name(code), name, "{code:04X}");
    }
}
