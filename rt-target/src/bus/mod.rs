//! The CAN bus seen by the CANopen layer: a non-blocking frame pipe with counters, its
//! description (JSON), its worst-case load, and two implementations (in-process and SocketCAN).

pub mod description;
pub mod frame;
pub mod inproc;
pub mod load;
pub mod socketcan;

pub use frame::Frame;

/// Why a bus operation failed. `Copy` and allocation-free, so the cyclic path can return it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BusError {
    /// The transmit queue is full; the frame was not sent.
    TxFull,
    /// The controller is bus-off; nothing is sent until it recovers.
    BusOff,
    /// A frame kind the bus cannot carry (an FD frame on a classic interface).
    Unsupported,
    /// An operating-system error (`errno`).
    Os(i32),
}

impl core::fmt::Display for BusError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            BusError::TxFull => write!(f, "transmit queue full"),
            BusError::BusOff => write!(f, "bus-off"),
            BusError::Unsupported => write!(f, "frame kind not supported by this interface"),
            BusError::Os(e) => write!(f, "{}", std::io::Error::from_raw_os_error(*e)),
        }
    }
}

impl std::error::Error for BusError {}

/// Counters and error state of one bus endpoint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusStatus {
    /// Frames sent.
    pub tx_frames: u64,
    /// Frames received.
    pub rx_frames: u64,
    /// Frames not sent (queue full, bus-off).
    pub tx_failed: u64,
    /// Frames lost before we read them (receive queue overrun).
    pub rx_lost: u64,
    /// Error frames / error events reported by the controller.
    pub error_frames: u64,
    /// Error passive (an error counter above 127).
    pub error_passive: bool,
    /// Bus-off (transmit error counter above 255).
    pub bus_off: bool,
    /// Last transmit error counter reported by the controller (0 if unknown).
    pub tx_error_counter: u8,
    /// Last receive error counter reported by the controller (0 if unknown).
    pub rx_error_counter: u8,
}

/// A CAN interface as the CANopen layer uses it. Both calls return at once (never block) and do
/// not allocate, so they may be called from the cyclic path. Everything that takes a bus takes
/// `&mut B` with `B: ?Sized`, so `&mut dyn CanBus` works where the kind is chosen at run time.
pub trait CanBus {
    /// Queues one frame for transmission.
    fn send(&mut self, frame: &Frame) -> Result<(), BusError>;
    /// Takes the next received frame, `Ok(None)` when there is none now.
    fn recv(&mut self) -> Result<Option<Frame>, BusError>;
    /// Counters and error state.
    fn status(&self) -> BusStatus;
}
