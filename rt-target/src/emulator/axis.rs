//! The motion side of an emulated drive, in joint SI units. A plant model plugs in here.

use crate::bus::description::SimAxis;

/// What an emulated drive drives. All values are at the joint, in SI (rad or m, N·m or N).
///
/// Per SYNC the drive samples `position`, `velocity` and `torque_actual` for its TPDOs, then
/// applies the new command (`apply_torque` or `apply_position_target`) and calls `advance`
/// with the SYNC period. An axis that is part of a coupled plant stepped elsewhere may make
/// `advance` a no-op and only exchange values.
pub trait Axis {
    /// Torque (force) to apply until the next command; already limited by the drive.
    fn apply_torque(&mut self, torque: f64);
    /// A set-point to servo to until the next command, with the torque the drive allows.
    fn apply_position_target(&mut self, setpoint: Setpoint, torque_limit: f64);
    /// The motor's holding brake until the next command: the axis stays where it is, whatever
    /// else acts on it (the brake is rated for the arm's load), and no motor torque.
    fn apply_brake(&mut self);
    /// Integrates the motion over `dt` seconds with the last command.
    fn advance(&mut self, dt: f64);
    /// Joint position.
    fn position(&self) -> f64;
    /// Joint velocity.
    fn velocity(&self) -> f64;
    /// Torque (force) actually applied.
    fn torque_actual(&self) -> f64;
    /// Whether the axis goes on with its last command when the SYNCs stop, as a real one does
    /// (the drive then advances it by the clock, and watches its master by the clock). An
    /// axis of a plant that steps in lockstep with the loop's SYNCs, in the loop's thread,
    /// says no: the plant and its drives pause with the loop.
    fn moves_without_sync(&self) -> bool {
        true
    }
}

/// A CSP set-point in joint SI units: the position target and the feed-forwards a CiA 402
/// drive adds in its position loop (velocity offset 0x60B1, torque offset 0x60B2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Setpoint {
    /// Position target (rad or m).
    pub position: f64,
    /// Velocity feed-forward (rad/s or m/s).
    pub velocity: f64,
    /// Torque (force) feed-forward.
    pub torque: f64,
}

impl Setpoint {
    /// The drive's position loop on the state `(q, qd)`: `k_p (q_t − q) + k_d (v_ff − q̇) + τ_ff`,
    /// limited to `±limit`.
    pub fn torque(&self, p: &SimAxis, q: f64, qd: f64, limit: f64) -> f64 {
        let t = p.position_gain * (self.position - q) + p.velocity_gain * (self.velocity - qd) + self.torque;
        t.clamp(-limit, limit)
    }
}

/// An inertia `J` with viscous friction `b`: `J q̈ = τ − b q̇`, integrated exactly for a
/// torque held constant over each step. In position mode the torque of each step is the
/// drive's position loop ([`Setpoint::torque`]) evaluated at the step start.
#[derive(Clone, Copy, Debug)]
pub struct InertiaAxis {
    params: SimAxis,
    q: f64,
    qd: f64,
    torque: f64,
    command: AxisCommand,
}

#[derive(Clone, Copy, Debug)]
enum AxisCommand {
    Torque(f64),
    Position { setpoint: Setpoint, limit: f64 },
    Brake,
}

impl InertiaAxis {
    /// An axis at rest at `params.initial_position`.
    pub fn new(params: SimAxis) -> InertiaAxis {
        InertiaAxis { params, q: params.initial_position, qd: 0.0, torque: 0.0, command: AxisCommand::Torque(0.0) }
    }

    /// State after holding torque `tau` for `dt` from `(q, qd)`, in closed form.
    pub fn step_exact(params: &SimAxis, q: f64, qd: f64, tau: f64, dt: f64) -> (f64, f64) {
        let (j, b) = (params.inertia, params.damping);
        if b.abs() < 1e-12 * j {
            return (q + qd * dt + 0.5 * tau / j * dt * dt, qd + tau / j * dt);
        }
        let a = b / j;
        let e = (-a * dt).exp();
        let v_inf = tau / b;
        (q + v_inf * dt + (qd - v_inf) * (1.0 - e) / a, v_inf + (qd - v_inf) * e)
    }
}

impl Axis for InertiaAxis {
    fn apply_torque(&mut self, torque: f64) {
        self.command = AxisCommand::Torque(torque);
    }
    fn apply_position_target(&mut self, setpoint: Setpoint, torque_limit: f64) {
        self.command = AxisCommand::Position { setpoint, limit: torque_limit };
    }
    fn apply_brake(&mut self) {
        self.command = AxisCommand::Brake;
    }
    fn advance(&mut self, dt: f64) {
        self.torque = match self.command {
            AxisCommand::Brake => {
                (self.qd, self.torque) = (0.0, 0.0);
                return;
            }
            AxisCommand::Torque(t) => t,
            AxisCommand::Position { setpoint, limit } => setpoint.torque(&self.params, self.q, self.qd, limit),
        };
        (self.q, self.qd) = InertiaAxis::step_exact(&self.params, self.q, self.qd, self.torque, dt);
    }
    fn position(&self) -> f64 {
        self.q
    }
    fn velocity(&self) -> f64 {
        self.qd
    }
    fn torque_actual(&self) -> f64 {
        self.torque
    }
}
