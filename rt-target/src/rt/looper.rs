//! The fixed-rate loop: sleep to an absolute deadline, run one cycle, account for lateness.
//!
//! A cycle that ends after the next deadline has missed it; the loop then skips the deadlines
//! already past (it does not run a burst of cycles to catch up, which would only pile up more
//! lateness) and counts each one skipped. The task sees the consecutive misses so far, so it can
//! stop safely after N in a row, as libfranka does after 20 missed 1 ms cycles.

use std::sync::atomic::{AtomicBool, Ordering};

use super::clock::Clock;
use super::timing::TimingStats;

/// The longest single sleep: however long the period (slow motion, a low rate), a stop request
/// is seen within this, not at the next deadline.
pub const STOP_POLL_NS: u64 = 10_000_000;

/// What the task is told each cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoopTiming {
    /// Cycle number, from 0.
    pub cycle: u64,
    /// This cycle's deadline (when it should have started), ns.
    pub deadline_ns: u64,
    /// When it woke, ns.
    pub wake_ns: u64,
    /// When the loop started, ns (time 0 of the run).
    pub start_ns: u64,
    /// `wake - deadline`, ns.
    pub latency_ns: u64,
    /// Deadlines missed in a row up to the previous cycle (0 when it finished in time).
    pub consecutive_misses: u32,
    /// Deadlines missed since the start.
    pub misses: u64,
}

impl LoopTiming {
    /// Time since the start of the loop, µs (the time base of the CANopen master).
    pub fn since_start_us(&self) -> u64 {
        (self.wake_ns - self.start_ns) / 1000
    }
}

/// Whether the loop goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Run another cycle.
    Continue,
    /// Stop after this cycle.
    Stop,
}

/// The work of one cycle. Called on the loop's thread: must not allocate, lock, block or log.
pub trait CycleTask {
    /// One cycle.
    fn cycle(&mut self, timing: &LoopTiming) -> Control;
    /// After each cycle: its wake-up latency, period (0 for the first), work time, and whether
    /// it missed the next deadline.
    fn finished(&mut self, _latency_ns: u64, _period_ns: u64, _work_ns: u64, _missed: bool) {}
}

/// Runs `task` every `period_ns` on `clock` until it returns [`Control::Stop`], recording into
/// `stats`. Allocation-free.
pub fn run<C: Clock + ?Sized, T: CycleTask + ?Sized>(
    clock: &mut C,
    period_ns: u64,
    task: &mut T,
    stats: &mut TimingStats,
) {
    run_until(clock, period_ns, task, stats, &AtomicBool::new(false));
}

/// Sleeps to `deadline` in slices of at most [`STOP_POLL_NS`]; returns early, once, when `wake`
/// is set (`woken` remembers that it did). True when it returned early.
fn sleep<C: Clock + ?Sized>(clock: &mut C, deadline: u64, wake: &AtomicBool, woken: &mut bool) -> bool {
    loop {
        if !*woken && wake.load(Ordering::Relaxed) {
            *woken = true;
            return true;
        }
        let now = clock.now_ns();
        if now >= deadline {
            return false;
        }
        clock.sleep_until(deadline.min(now.saturating_add(STOP_POLL_NS)));
    }
}

/// As [`run`], and when `wake` is set (a stop request: a signal, `quit`) the cycle after it
/// starts at once instead of at its deadline, the schedule continuing from there: the task
/// sees the request within [`STOP_POLL_NS`] whatever the period. The deadline arithmetic
/// saturates, so no period can make it wrap (the settings bound the period anyway).
pub fn run_until<C: Clock + ?Sized, T: CycleTask + ?Sized>(
    clock: &mut C,
    period_ns: u64,
    task: &mut T,
    stats: &mut TimingStats,
    wake: &AtomicBool,
) {
    let period_ns = period_ns.max(1);
    let start = clock.now_ns();
    let mut t = LoopTiming { start_ns: start, ..LoopTiming::default() };
    let mut deadline = start.saturating_add(period_ns);
    let mut previous_wake = None;
    let mut woken = false;
    loop {
        let early = sleep(clock, deadline, wake, &mut woken);
        let wake = clock.now_ns();
        if early {
            deadline = wake;
        }
        t.deadline_ns = deadline;
        t.wake_ns = wake;
        t.latency_ns = wake.saturating_sub(deadline);
        let control = task.cycle(&t);
        let end = clock.work_done_ns();
        stats.latency.record(t.latency_ns);
        let period = previous_wake.map_or(0, |p| wake.saturating_sub(p));
        if previous_wake.is_some() {
            stats.period.record(period);
        }
        stats.work.record(end.saturating_sub(wake));
        stats.cycles += 1;
        previous_wake = Some(wake);
        deadline = deadline.saturating_add(period_ns);
        if end > deadline {
            let missed = (end - deadline) / period_ns + 1;
            deadline = deadline.saturating_add(missed.saturating_mul(period_ns));
            t.misses += missed;
            t.consecutive_misses = t.consecutive_misses.saturating_add(u32::try_from(missed).unwrap_or(u32::MAX));
            stats.misses += missed;
            stats.max_consecutive = stats.max_consecutive.max(t.consecutive_misses);
            task.finished(t.latency_ns, period, end.saturating_sub(wake), true);
        } else {
            t.consecutive_misses = 0;
            task.finished(t.latency_ns, period, end.saturating_sub(wake), false);
        }
        t.cycle += 1;
        if control == Control::Stop {
            return;
        }
    }
}
