//! Timing statistics of the loop: histograms of wake-up latency, period and work time, worst
//! cases, missed deadlines. Fixed-size (allocated once), so recording is allocation-free.

/// A histogram of durations with 1 µs buckets up to `buckets` µs and one overflow bucket.
#[derive(Clone, Debug)]
pub struct Histogram {
    counts: Box<[u64]>,
    overflow: u64,
    total: u64,
    max_ns: u64,
    sum_ns: u128,
}

/// The most buckets a [`Histogram`] takes: 1 s in 1 µs buckets (8 MB); settings are checked
/// against it.
pub const MAX_BUCKETS: usize = 1_000_000;

impl Histogram {
    /// A histogram of `buckets` 1-µs buckets.
    ///
    /// # Panics
    /// When `buckets` exceeds [`MAX_BUCKETS`] (a caller's bug: settings are checked against it).
    pub fn new(buckets: usize) -> Histogram {
        assert!(buckets <= MAX_BUCKETS, "histogram of {buckets} buckets above {MAX_BUCKETS}");
        Histogram { counts: vec![0; buckets.max(1)].into_boxed_slice(), overflow: 0, total: 0, max_ns: 0, sum_ns: 0 }
    }

    /// Adds one duration.
    pub fn record(&mut self, ns: u64) {
        let us = (ns / 1000) as usize;
        match self.counts.get_mut(us) {
            Some(c) => *c += 1,
            None => self.overflow += 1,
        }
        self.total += 1;
        self.max_ns = self.max_ns.max(ns);
        self.sum_ns += u128::from(ns);
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.counts.iter_mut().for_each(|c| *c = 0);
        (self.overflow, self.total, self.max_ns, self.sum_ns) = (0, 0, 0, 0);
    }

    /// Number of durations recorded.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// The largest duration, ns.
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// The mean, ns (0 when empty).
    pub fn mean_ns(&self) -> f64 {
        if self.total == 0 {
            0.0
        } else {
            self.sum_ns as f64 / self.total as f64
        }
    }

    /// The `p`-quantile (0..=1) in µs, as the upper edge of its bucket (so an upper bound, to
    /// 1 µs); the maximum when it falls in the overflow bucket; 0 when empty.
    pub fn quantile_us(&self, p: f64) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        let rank = ((p.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (us, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return ((us + 1) as f64).min(self.max_ns as f64 / 1000.0).max(us as f64);
            }
        }
        self.max_ns as f64 / 1000.0
    }
}

/// Everything the loop measures about itself.
#[derive(Clone, Debug)]
pub struct TimingStats {
    /// Wake-up time minus deadline.
    pub latency: Histogram,
    /// Wake-up to wake-up.
    pub period: Histogram,
    /// Wake-up to end of the cycle's work.
    pub work: Histogram,
    /// Deadlines missed: cycles that ended after the next deadline, counting each deadline
    /// passed.
    pub misses: u64,
    /// Longest run of consecutive missed deadlines.
    pub max_consecutive: u32,
    /// Cycles run.
    pub cycles: u64,
}

impl TimingStats {
    /// Histograms up to `max_us` µs.
    pub fn new(max_us: usize) -> TimingStats {
        TimingStats {
            latency: Histogram::new(max_us),
            period: Histogram::new(max_us),
            work: Histogram::new(max_us),
            misses: 0,
            max_consecutive: 0,
            cycles: 0,
        }
    }

    /// One line: percentiles of latency and period, worst cases, misses.
    pub fn summary(&self) -> String {
        let h = |name: &str, h: &Histogram| {
            format!(
                "{name} p50 {:.0} p99 {:.0} p99.9 {:.0} max {:.1} µs",
                h.quantile_us(0.5),
                h.quantile_us(0.99),
                h.quantile_us(0.999),
                h.max_ns() as f64 / 1000.0
            )
        };
        format!(
            "{} cycles; {}; {}; {}; {} missed deadlines, at most {} in a row",
            self.cycles,
            h("wake-up latency", &self.latency),
            h("period", &self.period),
            h("work", &self.work),
            self.misses,
            self.max_consecutive
        )
    }
}
