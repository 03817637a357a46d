//! The SDO client against servers that answer as real stacks may: a segmented upload of a
//! small object, responses shorter than 8 bytes. The bytes are written out here from CiA 301
//! §7.2.4.3 (upload initiate: `010 0 nn e s`; upload segment request: `011 t 0000`; upload
//! segment response: `000 t nnn c`), not from the code.

use rt_target::bus::inproc::{InprocBus, InprocEndpoint};
use rt_target::bus::{CanBus, Frame};
use rt_target::canopen::sdo::{AbortCode, SdoClient, SdoError, SdoRequest, SdoResponse};

const NODE: u8 = 7;

fn reply(bytes: &[u8]) -> Frame {
    Frame::classic(0x580 + u16::from(NODE), bytes)
}

/// A client with an upload of 0x6061:00 started, and the server's end of the bus.
fn upload() -> (SdoClient, InprocEndpoint, InprocEndpoint) {
    let bus = InprocBus::new(64);
    let (mut client, mut server) = (bus.endpoint(), bus.endpoint());
    let mut c = SdoClient::new(NODE, 100_000);
    c.start(&mut client, SdoRequest::Upload { index: 0x6061, sub: 0 }, 0).unwrap();
    assert_eq!(server.recv().unwrap().unwrap().data(), &[0x40, 0x61, 0x60, 0, 0, 0, 0, 0]);
    (c, client, server)
}

fn next_sent(server: &mut InprocEndpoint) -> Vec<u8> {
    server.recv().unwrap().expect("the client sent a frame").data().to_vec()
}

#[test]
fn a_segmented_upload_of_a_small_object_is_taken() {
    let (mut c, mut client, mut server) = upload();
    // Initiate, size indicated (s = 1): 2 bytes.
    assert_eq!(c.on_frame(&reply(&[0x41, 0x61, 0x60, 0x00, 2, 0, 0, 0])), None);
    assert!(c.busy());
    assert_eq!(c.poll_timeout(&mut client, 10), None);
    assert_eq!(next_sent(&mut server), [0x60, 0, 0, 0, 0, 0, 0, 0], "segment request, toggle 0");
    // One segment, toggle 0, n = 5 bytes without data, c = 1.
    let done = c.on_frame(&reply(&[0x0B, 0x08, 0x00, 0, 0, 0, 0, 0]));
    assert_eq!(done, Some(Ok(SdoResponse::Uploaded { index: 0x6061, sub: 0, value: 8, len: 2 })));
    assert!(!c.busy());

    // Size not indicated, in two segments (3 bytes, toggle 0; then 1 byte, toggle 1, last).
    let (mut c, mut client, mut server) = upload();
    assert_eq!(c.on_frame(&reply(&[0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0])), None);
    c.poll_timeout(&mut client, 10);
    assert_eq!(next_sent(&mut server)[0], 0x60);
    assert_eq!(c.on_frame(&reply(&[0x08, 0x11, 0x22, 0x33, 0, 0, 0, 0])), None);
    c.poll_timeout(&mut client, 20);
    assert_eq!(next_sent(&mut server)[0], 0x70, "segment request, toggle 1");
    let done = c.on_frame(&reply(&[0x1D, 0x44, 0, 0, 0, 0, 0, 0]));
    assert_eq!(done, Some(Ok(SdoResponse::Uploaded { index: 0x6061, sub: 0, value: 0x4433_2211, len: 4 })));
}

#[test]
fn a_segmented_upload_out_of_turn_or_too_long_is_an_error_and_an_abort() {
    // The toggle bit not alternated: abort 0x05030000.
    let (mut c, mut client, mut server) = upload();
    c.on_frame(&reply(&[0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0]));
    c.poll_timeout(&mut client, 10);
    next_sent(&mut server);
    c.on_frame(&reply(&[0x08, 1, 2, 3, 0, 0, 0, 0]));
    c.poll_timeout(&mut client, 20);
    next_sent(&mut server);
    assert_eq!(c.on_frame(&reply(&[0x0D, 4, 0, 0, 0, 0, 0, 0])), Some(Err(SdoError::Unexpected(0x0D))));
    c.poll_timeout(&mut client, 30);
    assert_eq!(next_sent(&mut server), [0x80, 0x61, 0x60, 0x00, 0x00, 0x00, 0x03, 0x05]);
    assert!(!c.busy());
    // An object announced longer than 4 bytes: abort "length does not match" at once.
    let (mut c, mut client, mut server) = upload();
    assert_eq!(c.on_frame(&reply(&[0x41, 0x61, 0x60, 0x00, 9, 0, 0, 0])), Some(Err(SdoError::TooLong)));
    c.poll_timeout(&mut client, 10);
    assert_eq!(next_sent(&mut server), [0x80, 0x61, 0x60, 0x00, 0x10, 0x00, 0x07, 0x06]);
    // More data than announced none of: 3 + 3 bytes.
    let (mut c, mut client, mut server) = upload();
    c.on_frame(&reply(&[0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0]));
    c.poll_timeout(&mut client, 10);
    next_sent(&mut server);
    c.on_frame(&reply(&[0x08, 1, 2, 3, 0, 0, 0, 0]));
    assert_eq!(c.on_frame(&reply(&[0x19, 4, 5, 6, 0, 0, 0, 0])), Some(Err(SdoError::TooLong)));
    // The server aborts in the middle.
    let (mut c, mut client, mut server) = upload();
    c.on_frame(&reply(&[0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0]));
    c.poll_timeout(&mut client, 10);
    next_sent(&mut server);
    let abort = SdoResponse::Abort { index: 0x6061, sub: 0, code: AbortCode::GENERAL }.frame(NODE);
    assert_eq!(c.on_frame(&abort), Some(Err(SdoError::Abort(AbortCode::GENERAL))));
    // No segment ever comes: the timeout runs from the last request, and aborts.
    let (mut c, mut client, mut server) = upload();
    c.on_frame(&reply(&[0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0]));
    c.poll_timeout(&mut client, 50_000);
    next_sent(&mut server);
    assert_eq!(c.poll_timeout(&mut client, 149_999), None);
    assert_eq!(c.poll_timeout(&mut client, 150_000), Some(SdoError::Timeout));
    assert_eq!(next_sent(&mut server)[..4], [0x80, 0x61, 0x60, 0x00]);
}

#[test]
fn responses_shorter_than_8_bytes_are_zero_padded() {
    // An expedited upload of one byte in a 5-byte frame: 0x4F (n = 3, e = 1, s = 1).
    let (mut c, _client, _server) = upload();
    let done = c.on_frame(&reply(&[0x4F, 0x61, 0x60, 0x00, 0x0A]));
    assert_eq!(done, Some(Ok(SdoResponse::Uploaded { index: 0x6061, sub: 0, value: 10, len: 1 })));
    // A download confirmation in 4 bytes.
    let bus = InprocBus::new(8);
    let mut ep = bus.endpoint();
    let mut c = SdoClient::new(NODE, 100_000);
    c.start(&mut ep, SdoRequest::Download { index: 0x6060, sub: 0, value: 8, len: 1 }, 0).unwrap();
    assert_eq!(
        c.on_frame(&reply(&[0x60, 0x60, 0x60, 0x00])),
        Some(Ok(SdoResponse::Downloaded { index: 0x6060, sub: 0 }))
    );
    // Three bytes carry no object: refused.
    c.start(&mut ep, SdoRequest::Download { index: 0x6060, sub: 0, value: 8, len: 1 }, 0).unwrap();
    assert_eq!(c.on_frame(&reply(&[0x60, 0x60, 0x60])), Some(Err(SdoError::Unexpected(0))));
}
