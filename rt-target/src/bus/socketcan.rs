//! SocketCAN (Linux) implementation of [`CanBus`]: classic or FD raw socket, non-blocking,
//! with a large receive buffer and error frames decoded into [`BusStatus`].
//!
//! vcan has no flow control: a reader that is late finds its socket buffer overflowed, so the
//! receive buffer is raised with `SO_RCVBUFFORCE` (needs CAP_NET_ADMIN; falls back to
//! `SO_RCVBUF`, capped by `net.core.rmem_max`).

use std::io;

use socketcan::frame::{can_frame_default, canfd_frame_default};
use socketcan::{CanAddr, CanFdFrame, CanFdSocket, CanFrame, CanRawFrame, CanSocket, Socket, SocketOptions};

use super::{BusError, BusStatus, CanBus, Frame};

/// Receive buffer asked for, bytes (several thousand frames of `struct canfd_frame`).
const RECEIVE_BUFFER: i32 = 4 << 20;

// linux/can/error.h: error class bits in the id of an error frame, and data[1] controller bits.
const ERR_CRTL: u32 = 0x0004;
const ERR_BUSOFF: u32 = 0x0040;
const ERR_RESTARTED: u32 = 0x0100;
const ERR_CNT: u32 = 0x0200;
const CRTL_RX_OVERFLOW: u8 = 0x01;
const CRTL_RX_PASSIVE: u8 = 0x10;
const CRTL_TX_PASSIVE: u8 = 0x20;
const CRTL_ACTIVE: u8 = 0x40;

enum Sock {
    Classic(CanSocket),
    Fd(CanFdSocket),
}

/// A SocketCAN interface as a [`CanBus`].
pub struct SocketCanBus {
    sock: Sock,
    interface: String,
    status: BusStatus,
    receive_buffer_forced: bool,
}

/// Why an interface could not be opened, with what to do about it.
#[derive(Debug)]
pub struct OpenError {
    /// The interface asked for.
    pub interface: String,
    /// The step that failed.
    pub step: &'static str,
    /// The operating system's error.
    pub source: io::Error,
}

impl core::fmt::Display for OpenError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "cannot open CAN interface `{}`: {}: {}", self.interface, self.step, self.source)?;
        match self.source.raw_os_error() {
            Some(libc::ENODEV) | Some(libc::ENXIO) => write!(
                f,
                " (no such interface; for a virtual bus: `ip link add dev {0} type vcan && ip link set up {0}`)",
                self.interface
            ),
            Some(libc::EAFNOSUPPORT) | Some(libc::EPROTONOSUPPORT) => {
                write!(f, " (this kernel has no SocketCAN: `modprobe can_raw vcan`)")
            }
            Some(libc::ENETDOWN) => write!(f, " (interface is down: `ip link set up {}`)", self.interface),
            _ => Ok(()),
        }
    }
}

impl std::error::Error for OpenError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

fn os_error(e: &io::Error) -> BusError {
    match e.raw_os_error() {
        Some(libc::EAGAIN) | Some(libc::ENOBUFS) => BusError::TxFull,
        Some(libc::EINVAL) => BusError::Unsupported,
        Some(n) => BusError::Os(n),
        None => BusError::Os(libc::EIO),
    }
}

impl SocketCanBus {
    /// Opens `interface` (e.g. `vcan0`, `can0`) for classic frames, or for classic and FD
    /// frames when `fd`. Non-blocking, error frames enabled, large receive buffer.
    pub fn open(interface: &str, fd: bool) -> Result<SocketCanBus, OpenError> {
        let fail = |step, source| OpenError { interface: interface.to_string(), step, source };
        let addr = CanAddr::from_iface(interface).map_err(|e| fail("looking up the interface", e))?;
        let sock = if fd {
            Sock::Fd(CanFdSocket::open_addr(&addr).map_err(|e| fail("opening an FD raw socket", e))?)
        } else {
            Sock::Classic(CanSocket::open_addr(&addr).map_err(|e| fail("opening a raw socket", e))?)
        };
        let (nb, err_filter, forced) = match &sock {
            Sock::Classic(s) => (s.set_nonblocking(true), s.set_error_filter_accept_all(), force_rcvbuf(s)),
            Sock::Fd(s) => (s.set_nonblocking(true), s.set_error_filter_accept_all(), force_rcvbuf(s)),
        };
        nb.map_err(|e| fail("setting non-blocking mode", e))?;
        err_filter.map_err(|e| fail("enabling error frames", e))?;
        Ok(SocketCanBus {
            sock,
            interface: interface.to_string(),
            status: BusStatus::default(),
            receive_buffer_forced: forced,
        })
    }

    /// The interface name.
    pub fn interface(&self) -> &str {
        &self.interface
    }

    /// True when `SO_RCVBUFFORCE` succeeded (else the buffer is capped by `rmem_max`).
    pub fn receive_buffer_forced(&self) -> bool {
        self.receive_buffer_forced
    }
}

/// Applies an error frame (class bits `id`, as `linux/can/error.h` defines them) to `status`.
fn on_error_frame(status: &mut BusStatus, id: u32, data: &[u8]) {
    status.error_frames += 1;
    if id & ERR_BUSOFF != 0 {
        status.bus_off = true;
    }
    if id & ERR_RESTARTED != 0 {
        status.bus_off = false;
    }
    if id & ERR_CRTL != 0 {
        let c = data.get(1).copied().unwrap_or(0);
        if c & (CRTL_RX_PASSIVE | CRTL_TX_PASSIVE) != 0 {
            status.error_passive = true;
        }
        if c & CRTL_ACTIVE != 0 {
            status.error_passive = false;
        }
        if c & CRTL_RX_OVERFLOW != 0 {
            status.rx_lost += 1;
        }
    }
    if id & ERR_CNT != 0 && data.len() >= 8 {
        status.tx_error_counter = data[6];
        status.rx_error_counter = data[7];
    }
}

/// Turns a frame as the kernel hands it over (flags in the bits of `can_id`) into ours; `None`
/// for error frames (which update `status`), remote frames and frames no CAN bus carries
/// (counted as errors). Public so that it can be tested and fuzzed without an interface.
pub fn decode_raw(status: &mut BusStatus, can_id: u32, fd: bool, brs: bool, data: &[u8]) -> Option<Frame> {
    if can_id & libc::CAN_ERR_FLAG != 0 {
        on_error_frame(status, can_id & libc::CAN_ERR_MASK, data);
        return None;
    }
    if can_id & libc::CAN_RTR_FLAG != 0 {
        return None;
    }
    let extended = can_id & libc::CAN_EFF_FLAG != 0;
    let id = if extended { can_id & libc::CAN_EFF_MASK } else { can_id & libc::CAN_SFF_MASK };
    let f = Frame::from_parts(id, extended, fd, brs, data);
    if f.is_none() {
        status.error_frames += 1;
    }
    f
}

fn force_rcvbuf<S: SocketOptions>(s: &S) -> bool {
    if s.set_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUFFORCE, RECEIVE_BUFFER).is_ok() {
        return true;
    }
    // Without CAP_NET_ADMIN: as much as rmem_max allows. Failure leaves the default, which still
    // works at low rates, so it is not an error.
    let _ = s.set_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUF, RECEIVE_BUFFER);
    false
}

fn would_block(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted)
}

impl CanBus for SocketCanBus {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        if self.status.bus_off {
            self.status.tx_failed += 1;
            return Err(BusError::BusOff);
        }
        let mut id = frame.id();
        if frame.is_extended() {
            id |= libc::CAN_EFF_FLAG;
        }
        let result = match (&self.sock, frame.is_fd()) {
            (Sock::Classic(_), true) => Err(io::Error::from_raw_os_error(libc::EINVAL)),
            (_, false) => {
                let mut raw = can_frame_default();
                raw.can_id = id;
                raw.can_dlc = frame.len() as u8;
                raw.data[..frame.len()].copy_from_slice(frame.data());
                let f = CanFrame::from(raw);
                match &self.sock {
                    Sock::Classic(s) => s.write_frame(&f),
                    Sock::Fd(s) => s.write_frame(&f),
                }
            }
            (Sock::Fd(s), true) => {
                let mut raw = canfd_frame_default();
                raw.can_id = id;
                raw.len = frame.len() as u8;
                raw.flags = if frame.is_brs() { libc::CANFD_BRS as u8 } else { 0 };
                raw.data[..frame.len()].copy_from_slice(frame.data());
                s.write_frame(&CanFdFrame::from(raw))
            }
        };
        match result {
            Ok(()) => {
                self.status.tx_frames += 1;
                Ok(())
            }
            Err(e) => {
                self.status.tx_failed += 1;
                Err(os_error(&e))
            }
        }
    }

    fn recv(&mut self) -> Result<Option<Frame>, BusError> {
        loop {
            let read = match &self.sock {
                Sock::Classic(s) => s.read_raw_frame().map(CanRawFrame::Classic),
                Sock::Fd(s) => s.read_raw_frame(),
            };
            let accepted = match read {
                Ok(CanRawFrame::Classic(f)) => {
                    let n = usize::from(f.can_dlc).min(8);
                    decode_raw(&mut self.status, f.can_id, false, false, &f.data[..n])
                }
                Ok(CanRawFrame::Fd(f)) => {
                    let n = usize::from(f.len).min(64);
                    decode_raw(&mut self.status, f.can_id, true, f.flags & libc::CANFD_BRS as u8 != 0, &f.data[..n])
                }
                Err(e) if would_block(&e) => return Ok(None),
                Err(e) => return Err(os_error(&e)),
            };
            if let Some(f) = accepted {
                self.status.rx_frames += 1;
                return Ok(Some(f));
            }
        }
    }

    fn status(&self) -> BusStatus {
        self.status
    }
}
