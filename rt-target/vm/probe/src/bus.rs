//! Opening the probe's CAN sockets.

use socketcan::{CanFdSocket, CanSocket, Socket, SocketOptions};

/// Receive buffer the probe forces on its receivers. vcan has no flow control: a burst that does
/// not fit the receiver's socket buffer is dropped silently, and each frame costs about 1 KiB of
/// buffer (skb overhead), so the default (about 208 KiB) holds only a couple of hundred frames.
pub const RECV_BUFFER_BYTES: i32 = 4 << 20;

/// Opens a CAN FD capable socket on `iface`, which receives classic and FD frames.
pub fn open_fd(iface: &str) -> Result<CanFdSocket, String> {
    CanFdSocket::open(iface).map_err(|e| format!("open CAN FD socket on {iface}: {e}"))
}

/// Opens a classic CAN socket on `iface`.
pub fn open_classic(iface: &str) -> Result<CanSocket, String> {
    CanSocket::open(iface).map_err(|e| format!("open CAN socket on {iface}: {e}"))
}

/// The socket's receive buffer size as the kernel reports it.
pub fn recv_buffer<S: SocketOptions>(socket: &S) -> Result<i32, String> {
    socket.get_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUF).map_err(|e| format!("SO_RCVBUF: {e}"))
}

/// Sets the receive buffer past `net.core.rmem_max` (SO_RCVBUFFORCE, needs CAP_NET_ADMIN) and
/// returns the size the kernel granted (it doubles the request for its bookkeeping).
pub fn force_recv_buffer<S: SocketOptions>(socket: &S, bytes: i32) -> Result<i32, String> {
    socket
        .set_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUFFORCE, bytes)
        .map_err(|e| format!("SO_RCVBUFFORCE: {e}"))?;
    let granted = recv_buffer(socket)?;
    if granted < bytes {
        return Err(format!("SO_RCVBUFFORCE asked for {bytes} bytes, the kernel granted {granted}"));
    }
    Ok(granted)
}

/// The interface's MTU: 72 when it carries CAN FD frames, 16 for classic CAN only.
pub fn mtu(iface: &str) -> Result<usize, String> {
    let path = format!("/sys/class/net/{iface}/mtu");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    text.trim().parse().map_err(|e| format!("{path}: {e}"))
}
