//! The fixed-rate loop and what it needs: clocks (real and simulated), absolute-deadline
//! sleeping, real-time process setup, timing statistics, and the lock-free rings that connect
//! the loop to the threads that may block.

pub mod clock;
pub mod looper;
pub mod ring;
pub mod sched;
pub mod timing;

pub use clock::{Clock, MonotonicClock, SimClock};
pub use looper::{run, run_until, Control, CycleTask, LoopTiming};
pub use ring::{ring, Consumer, Producer};
pub use timing::{Histogram, TimingStats};
