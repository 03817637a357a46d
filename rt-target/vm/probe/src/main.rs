//! Probe of the VM harness: exercises real SocketCAN on the VM's vcan interfaces and prints
//! `PROBE-OK` when every check passed (exit status 0), `PROBE-FAIL: <why>` otherwise (1).
//!
//! ```text
//! vm-probe [selftest] [IFACE OTHER_IFACE COUNT]   all checks on one process (vcan0 vcan1 1000)
//! vm-probe recv IFACE COUNT READY_FILE            receive COUNT pattern frames; touch READY_FILE once bound
//! vm-probe send IFACE COUNT                       send COUNT pattern frames
//! ```
//! `recv` and `send` run as two processes to check that traffic crosses process boundaries.

mod bus;
mod pattern;

use socketcan::{CanAnyFrame, CanFdSocket, CanFrame, Socket};
use std::time::Duration;

/// How long a receiver waits for a frame that must come. vcan delivers during the sender's
/// write, so this only bounds a failure, it measures nothing.
const MUST_ARRIVE: Duration = Duration::from_secs(10);

/// How long a receiver waits to conclude that a frame will not come (delivery on vcan is
/// synchronous with the write, so any frame would already be queued).
const MUST_NOT_ARRIVE: Duration = Duration::from_millis(300);

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let words: Vec<&str> = args.iter().map(String::as_str).collect();
    let outcome = match words.as_slice() {
        [] | ["selftest"] => selftest("vcan0", "vcan1", 1000),
        ["selftest", iface, other, count] => parse_count(count).and_then(|n| selftest(iface, other, n)),
        ["recv", iface, count, ready] => parse_count(count).and_then(|n| receive_process(iface, n, ready)),
        ["send", iface, count] => parse_count(count).and_then(|n| send_process(iface, n)),
        _ => Err(format!("usage: vm-probe [selftest [IFACE OTHER COUNT]] | recv IFACE COUNT READY_FILE | send IFACE COUNT; got {args:?}")),
    };
    match outcome {
        Ok(()) => println!("PROBE-OK"),
        Err(why) => {
            println!("PROBE-FAIL: {why}");
            std::process::exit(1);
        }
    }
}

fn parse_count(text: &str) -> Result<u32, String> {
    text.parse().map_err(|e| format!("count {text:?}: {e}"))
}

/// Sends frames `0..count` of the pattern.
fn send_pattern<S: Socket>(tx: &S, count: u32) -> Result<(), String>
where
    CanFrame: Into<S::FrameType>,
{
    for seq in 0..count {
        tx.write_frame_insist(&pattern::classic_frame(seq)).map_err(|e| format!("write frame {seq}: {e}"))?;
    }
    Ok(())
}

/// Receives frames `0..count` of the pattern, in order, and nothing else.
fn expect_pattern(rx: &CanFdSocket, count: u32) -> Result<(), String> {
    for seq in 0..count {
        let frame = rx.read_frame_timeout(MUST_ARRIVE).map_err(|e| format!("read frame {seq} of {count}: {e}"))?;
        pattern::check_classic(seq, &frame)?;
    }
    expect_silence(rx, "after the pattern")
}

fn expect_silence(rx: &CanFdSocket, when: &str) -> Result<(), String> {
    match rx.read_frame_timeout(MUST_NOT_ARRIVE) {
        Ok(frame) => Err(format!("unexpected frame {when}: {frame:?}")),
        Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(()),
        Err(e) => Err(format!("read {when}: {e}")),
    }
}

/// Counts how many of `count` frames sent in one burst survive the default receive buffer.
/// Informational: it shows why receivers on vcan must enlarge their buffer.
fn frames_kept_by_default_buffer(iface: &str, count: u32) -> Result<(i32, u32), String> {
    let rx = bus::open_fd(iface)?;
    let size = bus::recv_buffer(&rx)?;
    send_pattern(&bus::open_classic(iface)?, count)?;
    let mut kept = 0;
    while rx.read_frame_timeout(MUST_NOT_ARRIVE).is_ok() {
        kept += 1;
    }
    Ok((size, kept))
}

fn selftest(iface: &str, other_iface: &str, count: u32) -> Result<(), String> {
    let (default_size, kept) = frames_kept_by_default_buffer(iface, count)?;
    println!("probe: default receive buffer {default_size} B kept {kept} of {count} frames of one burst");

    // Two sockets on the same interface: the classic sender's frames reach the receiver.
    let rx = bus::open_fd(iface)?;
    let granted = bus::force_recv_buffer(&rx, bus::RECV_BUFFER_BYTES)?;
    let tx = bus::open_classic(iface)?;
    send_pattern(&tx, count)?;
    expect_pattern(&rx, count)?;
    println!("probe: {count} classic frames on {iface} received in order (receive buffer {granted} B)");

    // Interfaces are separate buses: traffic on the other one does not show up here.
    send_pattern(&bus::open_classic(other_iface)?, 1)?;
    expect_silence(&rx, &format!("on {iface} after sending on {other_iface}"))?;
    println!("probe: {other_iface} is isolated from {iface}");

    let mtu = bus::mtu(iface)?;
    if mtu == libc::CANFD_MTU {
        fd_round_trip(iface, &rx)?;
    } else {
        println!("probe: {iface} has mtu {mtu}: CAN FD not checked");
    }
    Ok(())
}

/// An FD frame reaches the FD receiver whole, and a classic-only socket never sees it.
fn fd_round_trip(iface: &str, rx: &CanFdSocket) -> Result<(), String> {
    let classic_rx = bus::open_classic(iface)?;
    let tx = bus::open_fd(iface)?;
    let fd = pattern::fd_frame();
    tx.write_frame(&fd).map_err(|e| format!("write CAN FD frame: {e}"))?;
    let trailer = pattern::classic_frame(0);
    tx.write_frame(&trailer).map_err(|e| format!("write trailer frame: {e}"))?;

    let got = rx.read_frame_timeout(MUST_ARRIVE).map_err(|e| format!("read CAN FD frame: {e}"))?;
    pattern::check_fd(&got)?;
    pattern::check_classic(0, &rx.read_frame_timeout(MUST_ARRIVE).map_err(|e| format!("read trailer: {e}"))?)?;

    let first_classic = classic_rx.read_frame_timeout(MUST_ARRIVE).map_err(|e| format!("classic socket read: {e}"))?;
    pattern::check_classic(0, &CanAnyFrame::from(first_classic))
        .map_err(|e| format!("a classic-only socket must skip the FD frame: {e}"))?;
    println!("probe: CAN FD frame (64 bytes, BRS) on {iface} received whole; classic socket skipped it");
    Ok(())
}

fn receive_process(iface: &str, count: u32, ready_file: &str) -> Result<(), String> {
    let rx = bus::open_fd(iface)?;
    bus::force_recv_buffer(&rx, bus::RECV_BUFFER_BYTES)?;
    std::fs::write(ready_file, b"").map_err(|e| format!("{ready_file}: {e}"))?;
    expect_pattern(&rx, count)?;
    println!("probe: received {count} frames from another process on {iface}");
    Ok(())
}

fn send_process(iface: &str, count: u32) -> Result<(), String> {
    send_pattern(&bus::open_classic(iface)?, count)?;
    println!("probe: sent {count} frames on {iface}");
    Ok(())
}
