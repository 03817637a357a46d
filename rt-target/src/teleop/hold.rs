//! The slave's hold in a safe stop (`"slave_stop": "hold"`): its PIDs keep each actuator at the
//! last position that came from fresh, finite feedback of that joint's drive. Never a default,
//! never the controller's target (after a following error that is where the slave could not
//! go): with no such position, or once it is older than the feedback timeout, the hold gives
//! way to the quick stop. Its feed-forward is the controller's (gravity of the arm and payload at
//! the held target), as in the controller's own holds. Allocation-free.

use teleop_core::control::{Pid, PidGains};

/// The last trusted position of each slave actuator and its age.
#[derive(Clone, Copy, Debug)]
pub struct TrustedFeedback {
    position: [f64; 6],
    /// Cycles since `position` was read; `None`: never.
    age: [Option<u32>; 6],
}

impl Default for TrustedFeedback {
    fn default() -> Self {
        TrustedFeedback { position: [0.0; 6], age: [None; 6] }
    }
}

impl TrustedFeedback {
    /// One cycle's feedback: a fresh, finite position is trusted; otherwise what was trusted
    /// ages by one cycle.
    pub fn update(&mut self, q: &[f64; 6], fresh: &[bool; 6]) {
        for j in 0..6 {
            if fresh[j] && q[j].is_finite() {
                (self.position[j], self.age[j]) = (q[j], Some(0));
            } else {
                self.age[j] = self.age[j].map(|a| a.saturating_add(1));
            }
        }
    }

    /// Forgets everything (drives rebooted, configuration lost).
    pub fn clear(&mut self) {
        *self = TrustedFeedback::default();
    }

    /// The positions to hold, if every joint has one at most `max_age` cycles old; else the
    /// first joint (1..=6) without.
    pub fn target(&self, max_age: u32) -> Result<[f64; 6], u8> {
        match (0..6).find(|&j| self.age[j].is_none_or(|a| a > max_age)) {
            Some(j) => Err(j as u8 + 1),
            None => Ok(self.position),
        }
    }
}

/// A hold in force: the target and the PIDs that keep the slave there.
#[derive(Clone, Copy, Debug)]
pub struct Hold {
    target: [f64; 6],
    pids: [Pid; 6],
}

impl Hold {
    /// Holds at `target`, with PIDs of `gains` started bumplessly at the measured rates.
    pub fn new(target: [f64; 6], gains: &[PidGains; 6], rates: &[f64; 6]) -> Hold {
        let mut pids = gains.map(Pid::new);
        for (p, r) in pids.iter_mut().zip(rates) {
            p.reset(if r.is_finite() { *r } else { 0.0 });
        }
        Hold { target, pids }
    }

    /// The held positions.
    pub fn target(&self) -> &[f64; 6] {
        &self.target
    }

    /// The torques that hold the slave at the target, from its positions and rates `q`, `qd`,
    /// with feed-forward `ff` (the controller's gravity at the target, so the hold does not sag
    /// until the integrators catch up).
    pub fn torques(&mut self, q: &[f64; 6], qd: &[f64; 6], ff: &[f64; 6], dt: f64) -> [f64; 6] {
        let mut tau = [0.0; 6];
        for j in 0..6 {
            tau[j] = self.pids[j].update(self.target[j], 0.0, q[j], qd[j], ff[j], dt).u;
        }
        tau
    }
}
