//! A fixed-step classical Runge–Kutta integrator (RK4) over any `Copy` state, for the plant
//! models' internal steps (0.1–0.25 ms inside a 1 ms communication step). Nothing allocates:
//! states and stage rates live on the stack.

use teleop_core::dynamics::JointState;

/// A state that can be advanced along a rate of the same shape: `x + h * rate`.
pub trait Integrable: Copy {
    /// `self + h * rate`.
    fn add_scaled(&self, h: f64, rate: &Self) -> Self;
}

impl<const S: usize> Integrable for [f64; S] {
    fn add_scaled(&self, h: f64, rate: &Self) -> Self {
        core::array::from_fn(|i| self[i] + h * rate[i])
    }
}

impl<const N: usize> Integrable for JointState<N> {
    fn add_scaled(&self, h: f64, rate: &Self) -> Self {
        JointState { q: self.q.add_scaled(h, &rate.q), qd: self.qd.add_scaled(h, &rate.qd) }
    }
}

/// One RK4 step of length `h` from `(t, x)` for `dx/dt = rate(t, x)`; returns `x(t + h)`.
/// The local error is `O(h^5)`, the global error `O(h^4)`.
pub fn rk4_step<X, F>(mut rate: F, t: f64, x: &X, h: f64) -> X
where
    X: Integrable,
    F: FnMut(f64, &X) -> X,
{
    let half = 0.5 * h;
    let k1 = rate(t, x);
    let k2 = rate(t + half, &x.add_scaled(half, &k1));
    let k3 = rate(t + half, &x.add_scaled(half, &k2));
    let k4 = rate(t + h, &x.add_scaled(h, &k3));
    let sixth = h / 6.0;
    x.add_scaled(sixth, &k1).add_scaled(2.0 * sixth, &k2).add_scaled(2.0 * sixth, &k3).add_scaled(sixth, &k4)
}

/// Advances `x` from `t` over `duration` in equal RK4 steps no longer than `max_step`: how a
/// plant FMU's `doStep` covers a communication step with its internal step. A `duration` that is
/// zero, negative or not finite leaves `x` unchanged.
pub fn rk4_advance<X, F>(mut rate: F, t: f64, x: &X, duration: f64, max_step: f64) -> X
where
    X: Integrable,
    F: FnMut(f64, &X) -> X,
{
    let Some((steps, h)) = equal_steps(duration, max_step) else {
        return *x;
    };
    let mut state = *x;
    for k in 0..steps {
        state = rk4_step(&mut rate, t + k as f64 * h, &state, h);
    }
    state
}

/// How a fixed-step integrator covers `duration` in equal steps no longer than `max_step`:
/// `(count, length)`, or `None` when there is nothing to cover (zero, negative or non-finite).
pub(crate) fn equal_steps(duration: f64, max_step: f64) -> Option<(usize, f64)> {
    if !(duration.is_finite() && duration > 0.0 && max_step > 0.0) {
        return None;
    }
    // The tiny slack keeps 1 ms / 0.25 ms at 4 steps despite rounding in the division.
    let steps = ((duration / max_step) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
    Some((steps, duration / steps as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `x'' = -w^2 x`, integrated over one period from (1, 0): the error against the closed form
    /// `(cos wt, -w sin wt)` must shrink 16-fold when the step halves (fourth order).
    #[test]
    fn harmonic_oscillator_converges_at_fourth_order() {
        let w = 2.0 * core::f64::consts::PI;
        let rate = |_t: f64, x: &[f64; 2]| [x[1], -w * w * x[0]];
        let error = |h: f64| {
            let end = rk4_advance(rate, 0.0, &[1.0, 0.0], 1.0, h);
            ((end[0] - 1.0).powi(2) + (end[1] / w).powi(2)).sqrt()
        };
        let (coarse, fine) = (error(1.0 / 50.0), error(1.0 / 100.0));
        let order = (coarse / fine).log2();
        assert!((order - 4.0).abs() < 0.1, "observed order {order}");
        assert!(fine < 1e-5, "error {fine}");
    }

    #[test]
    fn time_dependent_rate_is_exact_for_cubics() {
        // x' = 3 t^2 integrates to t^3, which RK4 (Simpson's rule here) gets exactly.
        let end = rk4_advance(|t: f64, _x: &[f64; 1]| [3.0 * t * t], 1.0, &[1.0], 1.0, 0.5);
        assert!((end[0] - 8.0).abs() < 1e-14);
    }

    #[test]
    fn advance_splits_the_duration_into_equal_steps() {
        let mut calls = 0;
        let mut rate = |_t: f64, _x: &[f64; 1]| {
            calls += 1;
            [1.0]
        };
        let end = rk4_advance(&mut rate, 0.0, &[0.0], 1e-3, 0.25e-3);
        assert_eq!(rk4_advance(&mut rate, 0.0, &[5.0], f64::NAN, 1e-3), [5.0]);
        assert!((end[0] - 1e-3).abs() < 1e-18);
        assert_eq!(calls, 16, "4 steps of 4 stages, none for the NaN duration");
    }
}
