//! A PID for one joint, as a drive's position loop does it:
//! `u = kp e + ki ∫e + kd (w_ff r' - y'_f) + u_ff`, with
//! - the derivative on the *measurement* (a setpoint step does not kick the output), low-pass
//!   filtered with time constant `tf`, plus an optional setpoint-rate term weighted by `w_ff`
//!   (2-DOF PID: `w_ff = 0` is pure derivative on measurement, `1` is derivative on error);
//! - anti-windup by conditional integration (the integral stops growing while the output is
//!   saturated in the direction the error pushes) and a clamp on the integral's contribution;
//! - output limits;
//! - bumpless enable: [`Pid::reset`] starts with an empty integral and the filter at the
//!   measured rate, so the first output has no derivative kick.

use serde::Deserialize;

/// Gains and limits of one PID.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    /// Proportional gain, N·m/rad.
    pub kp: f64,
    /// Integral gain, N·m/(rad·s).
    pub ki: f64,
    /// Derivative gain, N·m·s/rad.
    pub kd: f64,
    /// Derivative filter time constant, s (0: no filter).
    pub tf: f64,
    /// Weight of the setpoint rate in the derivative term (0..1).
    pub setpoint_rate_weight: f64,
    /// Largest magnitude of the integral term, N·m.
    pub integral_limit: f64,
    /// Largest magnitude of the output, N·m.
    pub output_limit: f64,
}

/// One PID's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pid {
    /// Gains and limits.
    pub gains: PidGains,
    integral: f64,
    rate_filtered: f64,
}

/// What a PID carries from sample to sample (for saved states).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidMemory {
    /// The integral term, N·m.
    pub integral: f64,
    /// The filtered measured rate, rad/s.
    pub rate_filtered: f64,
}

/// What one update produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidOutput {
    /// The (limited) output.
    pub u: f64,
    /// True when the output limit cut it.
    pub saturated: bool,
}

impl Pid {
    /// A PID at rest.
    pub fn new(gains: PidGains) -> Self {
        Pid { gains, integral: 0.0, rate_filtered: 0.0 }
    }

    /// Bumpless (re)start at the measured rate.
    pub fn reset(&mut self, measured_rate: f64) {
        self.integral = 0.0;
        self.rate_filtered = measured_rate;
    }

    /// The memory of the PID.
    pub fn memory(&self) -> PidMemory {
        PidMemory { integral: self.integral, rate_filtered: self.rate_filtered }
    }

    /// Restores what [`Pid::memory`] returned.
    pub fn set_memory(&mut self, memory: PidMemory) {
        self.integral = memory.integral;
        self.rate_filtered = memory.rate_filtered;
    }

    /// The integral term now, N·m.
    pub fn integral_term(&self) -> f64 {
        self.integral
    }

    /// One sample of period `dt`: setpoint `r` and its rate, measurement `y` and its rate,
    /// feed-forward `u_ff`.
    pub fn update(&mut self, r: f64, r_rate: f64, y: f64, y_rate: f64, u_ff: f64, dt: f64) -> PidOutput {
        let g = &self.gains;
        let e = r - y;
        let alpha = if g.tf > 0.0 { dt / (g.tf + dt) } else { 1.0 };
        self.rate_filtered += alpha * (y_rate - self.rate_filtered);
        let d = g.kd * (g.setpoint_rate_weight * r_rate - self.rate_filtered);
        let p = g.kp * e;

        let candidate = (self.integral + g.ki * e * dt).clamp(-g.integral_limit, g.integral_limit);
        let unsat = p + candidate + d + u_ff;
        let limit = g.output_limit;
        let saturated = unsat > limit || unsat < -limit;
        // Integrate only while that does not drive the output further into its limit.
        let winding_up = (unsat > limit && e > 0.0) || (unsat < -limit && e < 0.0);
        if !winding_up {
            self.integral = candidate;
        }
        let u = (p + self.integral + d + u_ff).clamp(-limit, limit);
        PidOutput { u, saturated }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains() -> PidGains {
        PidGains {
            kp: 10.0,
            ki: 5.0,
            kd: 1.0,
            tf: 0.0,
            setpoint_rate_weight: 0.0,
            integral_limit: 100.0,
            output_limit: 50.0,
        }
    }

    #[test]
    fn proportional_integral_derivative_terms_add_up() {
        let mut pid = Pid::new(gains());
        pid.reset(0.0);
        // e = 0.5, y' = 2: u = 10*0.5 + 5*0.5*0.01 - 1*2 = 3.025
        let out = pid.update(1.0, 0.0, 0.5, 2.0, 0.0, 0.01);
        assert!((out.u - 3.025).abs() < 1e-12, "{}", out.u);
        assert!(!out.saturated);
    }

    #[test]
    fn setpoint_step_does_not_kick_the_derivative() {
        let mut pid = Pid::new(PidGains { ki: 0.0, ..gains() });
        pid.reset(0.0);
        let out = pid.update(1.0, 0.0, 0.0, 0.0, 0.0, 0.001);
        assert!((out.u - 10.0).abs() < 1e-12);
    }

    #[test]
    fn integral_does_not_wind_up_while_saturated() {
        let mut pid = Pid::new(PidGains { kd: 0.0, ..gains() });
        pid.reset(0.0);
        for _ in 0..10_000 {
            let out = pid.update(100.0, 0.0, 0.0, 0.0, 0.0, 0.001);
            assert!(out.saturated && out.u == 50.0);
        }
        // Output saturated from the first sample (kp*e = 1000): the integral never grew.
        assert_eq!(pid.integral_term(), 0.0);
        // The error reverses: the output leaves the limit at once.
        let out = pid.update(-1.0, 0.0, 0.0, 0.0, 0.0, 0.001);
        assert!(out.u < 0.0 && out.u > -11.0);
    }

    #[test]
    fn integral_is_clamped() {
        let mut pid = Pid::new(PidGains { kp: 0.0, kd: 0.0, integral_limit: 2.0, output_limit: 1e9, ..gains() });
        pid.reset(0.0);
        for _ in 0..10_000 {
            pid.update(1.0, 0.0, 0.0, 0.0, 0.0, 0.01);
        }
        assert_eq!(pid.integral_term(), 2.0);
    }

    #[test]
    fn derivative_filter_is_first_order() {
        let tf = 0.01;
        let dt = 0.001;
        let mut pid = Pid::new(PidGains { kp: 0.0, ki: 0.0, kd: 1.0, tf, ..gains() });
        pid.reset(0.0);
        let mut u = 0.0;
        let n = 100; // 0.1 s = 10 time constants
        for _ in 0..n {
            u = pid.update(0.0, 0.0, 0.0, 1.0, 0.0, dt).u;
        }
        // Discrete first-order lag: 1 - (tf/(tf+dt))^n.
        let expected = -(1.0 - (tf / (tf + dt)).powi(n));
        assert!((u - expected).abs() < 1e-12);
    }
}
