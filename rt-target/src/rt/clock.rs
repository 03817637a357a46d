//! Clocks for the loop: the real one (`CLOCK_MONOTONIC`, absolute-deadline sleeps) and a
//! simulated one whose time moves only when the loop sleeps or a test says a cycle took long.

/// What the loop needs of a clock. Times are ns on one monotonic time line.
pub trait Clock {
    /// The current time.
    fn now_ns(&mut self) -> u64;
    /// Sleeps until the absolute time `deadline_ns` (returns at once if it has passed).
    fn sleep_until(&mut self, deadline_ns: u64);
    /// The time when the cycle's work is done; a simulated clock adds the cycle's cost here.
    fn work_done_ns(&mut self) -> u64 {
        self.now_ns()
    }
}

/// `CLOCK_MONOTONIC` with `clock_nanosleep(TIMER_ABSTIME)`: the deadline is absolute, so the
/// period does not drift by the time the cycle took or by late wake-ups.
#[derive(Clone, Copy, Debug, Default)]
pub struct MonotonicClock;

fn timespec_ns(t: &libc::timespec) -> u64 {
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

impl Clock for MonotonicClock {
    fn now_ns(&mut self) -> u64 {
        let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: a valid out pointer; CLOCK_MONOTONIC always exists on Linux.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
        timespec_ns(&t)
    }

    fn sleep_until(&mut self, deadline_ns: u64) {
        let t = libc::timespec {
            tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: valid pointers; the remainder is not used with TIMER_ABSTIME.
            let r =
                unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &t, std::ptr::null_mut()) };
            // A signal (Ctrl-C) interrupts the sleep: sleep again to the same absolute deadline.
            if r != libc::EINTR {
                break;
            }
        }
    }
}

/// A simulated clock: sleeping jumps to the deadline (plus a fixed wake-up latency), and each
/// cycle costs what `cost(cycle)` says, so tests of timing and overruns are deterministic.
pub struct SimClock {
    now: u64,
    cycle: u64,
    wake_latency_ns: u64,
    cost: Box<dyn FnMut(u64) -> u64 + Send>,
}

impl SimClock {
    /// Starts at 0; cycle `k` (from 0) takes `cost(k)` ns of work.
    pub fn new(wake_latency_ns: u64, cost: impl FnMut(u64) -> u64 + Send + 'static) -> SimClock {
        SimClock { now: 0, cycle: 0, wake_latency_ns, cost: Box::new(cost) }
    }

    /// A clock whose cycles take no time and whose wake-ups are exact.
    pub fn ideal() -> SimClock {
        SimClock::new(0, |_| 0)
    }
}

impl Clock for SimClock {
    fn now_ns(&mut self) -> u64 {
        self.now
    }
    fn sleep_until(&mut self, deadline_ns: u64) {
        self.now = self.now.max(deadline_ns) + self.wake_latency_ns;
    }
    fn work_done_ns(&mut self) -> u64 {
        self.now += (self.cost)(self.cycle);
        self.cycle += 1;
        self.now
    }
}
