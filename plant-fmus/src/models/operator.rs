//! The scripted operator: a hand that holds the master's stick as a translational and a
//! rotational spring-damper towards a reference pose that follows a script.
//!
//! Hand wrench on the stick (base frame): `F = K (x_ref - x) - B v` and
//! `M = K_rot log(R_ref R^T) - B_rot w`, where `log` is the SO(3) logarithm as a rotation
//! vector (the rotation that takes the stick's orientation to the reference).
//!
//! Scripts, for time `t` since the start and `w0 = 2 pi / period`, each starting at the
//! start pose `(x0, R0)` with no step in position, speed or acceleration (`s` is the quintic
//! fade-in `10 u^3 - 15 u^4 + 6 u^5`, `u = t / ramp` clamped to `[0, 1]`, and `S` its integral):
//! - [`Task::Hold`]: the start pose;
//! - [`Task::GeneralMotion`]: a Lissajous curve `x0 + s(t) A [sin w0 t, sin 2 w0 t, sin 3 w0 t]`
//!   with `R_ref = exp(s(t) A_rot [sin 2 w0 t, sin 3 w0 t, sin w0 t]) R0`;
//! - [`Task::Push`]: `x0 + d (A / period) S(t)` along the unit `direction` `d`: a steady push
//!   at `A / period` m/s, through any wall in the way;
//! - [`Task::Circle`]: a circle of radius `A` about `axis` through `x0`, one turn per period
//!   once faded in: phase `w0 S(t)`;
//! - [`Task::Orbit`]: a circle of radius `A` about `axis` through `x0` itself, the radius
//!   faded in: `x0 + s(t) A (u cos w0 S(t) + v sin w0 S(t))` (a hand tracing round a post);
//! - [`Task::Press`]: the start pose, but along `direction` the hand presses with the force
//!   `s(t) force` instead of its spring (a push of known force against a wall);
//! - [`Task::Trace`]: along `direction` at `A / period` m/s as the push, wandering across it by
//!   `s(t) wander (e1 sin 2 w0 t + e2 sin 3 w0 t)` (`e1`, `e2` perpendicular to `direction`): a
//!   hand that follows a path unsteadily;
//! - [`Task::Touch`]: along `direction` at `A / period` m/s as the push, stroking along `axis`
//!   (its part across `direction`) by `s(t) wander sin w0 t`, with the spring's force along
//!   `direction` capped at `force`: a hand that lowers the tool onto a surface and then
//!   presses it with `force` (and strokes along it).

use super::ModelError;
use serde::Deserialize;
use teleop_core::math::real::{cos, sin};
use teleop_core::math::{so3_exp, so3_log, Pose, Rot3, Vec3};

teleop_core::coded! {
    /// What the hand does (the `task` of operator.json and of the operator FMU).
    pub enum Task {
        Hold = 0, "hold", "hold the start pose";
        GeneralMotion = 1, "general_motion",
            "a smooth 3-D motion with orientation changes (Lissajous with rotations; the paper's Fig. 11 experiment)";
        Push = 2, "push", "push steadily along direction";
        Circle = 3, "circle", "follow a circle of radius amplitude about axis";
        Orbit = 4, "orbit", "circle at radius amplitude about axis through the start point";
        Press = 5, "press", "hold, pressing with force along direction";
        Trace = 6, "trace", "move along direction as the push, wandering across it by wander";
        Touch = 7, "touch",
            "move along direction as the push, pressing with at most force along it, stroking along axis by wander";
    }
}

/// The operator's script and hand (`plant-fmus/data/operator.json`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorData {
    /// Where the numbers come from.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// 0 hold, 1 general motion, 2 push, 3 circle.
    pub task: i32,
    /// Motion amplitude (task 1), push distance per period (task 2), radius (task 3), m.
    pub amplitude: f64,
    /// Rotation amplitude about each axis (task 1), rad.
    pub amplitude_rot: f64,
    /// Period of the script, s.
    pub period: f64,
    /// Fade-in time, s.
    pub ramp: f64,
    /// Push direction (task 2), base frame; normalized on use.
    pub direction: [f64; 3],
    /// Circle axis (task 3), base frame; normalized on use.
    pub axis: [f64; 3],
    /// Translational stiffness of the hand, N/m.
    pub k: f64,
    /// Translational damping, N·s/m.
    pub b: f64,
    /// Rotational stiffness, N·m/rad.
    pub k_rot: f64,
    /// Rotational damping, N·m·s/rad.
    pub b_rot: f64,
    /// Pressing force (task 5), N.
    #[serde(default)]
    pub force: f64,
    /// How far the hand wanders across its path (task 6), m.
    #[serde(default)]
    pub wander: f64,
}

/// The stick as the hand feels it (the master arm's outputs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StickState {
    /// Position, m.
    pub x: Vec3,
    /// Velocity, m/s.
    pub v: Vec3,
    /// Orientation.
    pub r: Rot3,
    /// Angular velocity, rad/s.
    pub w: Vec3,
}

/// The hand's wrench on the stick, base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandWrench {
    /// Force, N.
    pub force: Vec3,
    /// Moment about the stick point, N·m.
    pub moment: Vec3,
}

/// The scripted hand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Operator {
    data: OperatorData,
    task: Task,
    direction: Vec3,
    /// Two unit vectors spanning the circle's plane.
    plane: (Vec3, Vec3),
    /// Two unit vectors across `direction` (the trace's wander).
    across: (Vec3, Vec3),
    /// The touch's stroke direction: `axis` across `direction` (zero if along it).
    stroke: Vec3,
    start: Pose,
}

fn unit(what: &str, v: &[f64; 3]) -> Result<Vec3, ModelError> {
    let v = Vec3::from(*v);
    let n = v.norm();
    if n.is_finite() && n > 1e-9 {
        Ok(v / n)
    } else {
        Err(ModelError::Data(format!("{what} must be a finite non-zero vector, got {v:?}")))
    }
}

fn non_negative(what: &str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::Data(format!("{what} must be finite and >= 0, got {v}")))
    }
}

/// The quintic fade-in `s(u)` and its integral over time, `S(t) = ramp * int_0^u s`.
fn fade(t: f64, ramp: f64) -> (f64, f64) {
    if ramp <= 0.0 {
        return (1.0, t.max(0.0));
    }
    let u = (t / ramp).clamp(0.0, 1.0);
    let s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
    let integral = if t < ramp { ramp * (u * u) * (u * u) * (2.5 + u * (-3.0 + u)) } else { 0.5 * ramp + (t - ramp) };
    (s, integral)
}

impl Operator {
    /// A hand following `data`'s script from `start`.
    pub fn new(data: OperatorData, start: Pose) -> Result<Self, ModelError> {
        let task = Task::from_code(data.task).ok_or_else(|| {
            ModelError::Data(format!(
                "task must be one of {}, got {}",
                teleop_core::codes::CodeList::<Task>::new(),
                data.task
            ))
        })?;
        for (what, v) in [
            ("amplitude", data.amplitude),
            ("amplitude_rot", data.amplitude_rot),
            ("ramp", data.ramp),
            ("K", data.k),
            ("B", data.b),
            ("K_rot", data.k_rot),
            ("B_rot", data.b_rot),
            ("force", data.force),
            ("wander", data.wander),
        ] {
            non_negative(what, v)?;
        }
        super::positive("period", data.period)?;
        let direction = unit("direction", &data.direction)?;
        let axis = unit("axis", &data.axis)?;
        // Any unit vector off the axis makes the plane; take the base axis least aligned.
        let helper = if axis.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
        let u = axis.cross(&helper).normalize();
        let plane = (u, axis.cross(&u));
        let helper = if direction.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
        let e1 = direction.cross(&helper).normalize();
        let across = (e1, direction.cross(&e1));
        let stroke = axis - direction * direction.dot(&axis);
        let stroke = if stroke.norm() > 1e-9 { stroke.normalize() } else { Vec3::zeros() };
        Ok(Operator { data, task, direction, plane, across, stroke, start })
    }

    /// The script and gains in force.
    pub fn data(&self) -> &OperatorData {
        &self.data
    }

    /// The task.
    pub fn task(&self) -> Task {
        self.task
    }

    /// The pose the script starts from.
    pub fn start(&self) -> &Pose {
        &self.start
    }

    /// Restarts the script from `pose`.
    pub fn set_start(&mut self, pose: Pose) {
        self.start = pose;
    }

    /// Replaces the hand's gains `K`, `B`, `K_rot`, `B_rot` (each finite and >= 0).
    pub fn set_gains(&mut self, k: f64, b: f64, k_rot: f64, b_rot: f64) -> Result<(), ModelError> {
        for (what, v) in [("K", k), ("B", b), ("K_rot", k_rot), ("B_rot", b_rot)] {
            non_negative(what, v)?;
        }
        (self.data.k, self.data.b, self.data.k_rot, self.data.b_rot) = (k, b, k_rot, b_rot);
        Ok(())
    }

    /// The reference pose `t` seconds after the start.
    pub fn reference(&self, t: f64) -> Pose {
        let d = &self.data;
        let w0 = core::f64::consts::TAU / d.period;
        let (s, integral) = fade(t, d.ramp);
        let x0 = self.start.p;
        match self.task {
            Task::Hold => self.start,
            Task::GeneralMotion => {
                let (s1, s2, s3) = (sin(w0 * t), sin(2.0 * w0 * t), sin(3.0 * w0 * t));
                let p = x0 + Vec3::new(s1, s2, s3) * (s * d.amplitude);
                let phi = Vec3::new(s2, s3, s1) * (s * d.amplitude_rot);
                Pose { p, r: so3_exp(&phi) * self.start.r }
            }
            Task::Push => Pose { p: x0 + self.direction * (d.amplitude / d.period * integral), r: self.start.r },
            Task::Circle => {
                let phase = w0 * integral;
                let (u, v) = self.plane;
                let p = x0 + (u * (cos(phase) - 1.0) + v * sin(phase)) * d.amplitude;
                Pose { p, r: self.start.r }
            }
            Task::Orbit => {
                let phase = w0 * integral;
                let (u, v) = self.plane;
                Pose { p: x0 + (u * cos(phase) + v * sin(phase)) * (s * d.amplitude), r: self.start.r }
            }
            Task::Press => self.start,
            Task::Touch => {
                let stroke = self.stroke * (sin(w0 * t) * s * d.wander);
                Pose { p: x0 + self.direction * (d.amplitude / d.period * integral) + stroke, r: self.start.r }
            }
            Task::Trace => {
                let (e1, e2) = self.across;
                let wander = (e1 * sin(2.0 * w0 * t) + e2 * sin(3.0 * w0 * t)) * (s * d.wander);
                Pose { p: x0 + self.direction * (d.amplitude / d.period * integral) + wander, r: self.start.r }
            }
        }
    }

    /// The hand's wrench on the stick `t` seconds after the start, for `reference` (that of
    /// [`Operator::reference`] at `t`) and the stick's state.
    pub fn wrench(&self, t: f64, reference: &Pose, stick: &StickState) -> HandWrench {
        let d = &self.data;
        let rotation = so3_log(&(reference.r * stick.r.inverse()));
        let mut spring = (reference.p - stick.x) * d.k;
        if self.task == Task::Press {
            // Along the direction a known force, not the spring: the wall alone must hold it.
            spring += self.direction * (fade(t, d.ramp).0 * d.force - self.direction.dot(&spring));
        }
        if self.task == Task::Touch {
            // Blocked by a surface the spring stretches: the hand presses no harder than force.
            let along = self.direction.dot(&spring);
            if along > d.force {
                spring -= self.direction * (along - d.force);
            }
        }
        HandWrench { force: spring - stick.v * d.b, moment: rotation * d.k_rot - stick.w * d.b_rot }
    }
}

#[cfg(test)]
mod tests {
    use super::fade;

    #[test]
    fn fade_in_is_smooth_and_its_integral_matches_quadrature() {
        let ramp = 0.8;
        assert_eq!(fade(0.0, ramp), (0.0, 0.0));
        assert_eq!(fade(ramp, ramp).0, 1.0);
        // Trapezoidal quadrature of s over [0, t] against the closed-form integral.
        for t in [0.3, 0.8, 1.7] {
            let n = 20_000;
            let dt = t / n as f64;
            let sum: f64 =
                (0..n).map(|k| 0.5 * (fade(k as f64 * dt, ramp).0 + fade((k + 1) as f64 * dt, ramp).0) * dt).sum();
            assert!((sum - fade(t, ramp).1).abs() < 1e-9, "t = {t}: {sum} vs {}", fade(t, ramp).1);
        }
    }
}
